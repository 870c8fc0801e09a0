// A polyline in R^3 with arc-length queries, its parallel-transport
// (rotation-minimising) frame, and exact distances from points to a prefix
// [0, s_max] of it (method.md sections 3 and 7).
//
// Frames: constant along a segment; at a vertex with incoming tangent t_a and
// outgoing t_b they turn by the smallest rotation taking t_a to t_b (axis
// t_a x t_b, angle arccos(t_a . t_b)); a reversal (t_b = -t_a) is refused. The
// start frame has e1 = reference_normal projected orthogonal to the first
// tangent, or by default the left normal of the best-fit plane of the first
// vertices (below); for a path in a plane z = const, exactly the planar
// embedding e1 = (-t_y, t_x, 0), e2 = (0, 0, 1).
//
// Distances: a bounding-volume hierarchy (cpp/src/segment_hierarchy.hpp, the
// planar Polyline's method written for any dimension), short prefixes scanned.
// Dense prefixes (more than kScanSegments segments) are first tried with a
// tube certificate (centerline3.cpp): each segment k stores a clearance c_k
// such that a point whose foot lies on segment k at distance <= c_k from it is
// nearer to segment k than to any segment outside the window k-1..k+1; such a
// point costs a few projections and three segment distances. Where it does
// not hold (near sharp corners, far from the path) the hierarchy answers. The
// clearances are built lazily, once (std::call_once), on the first dense
// query; the distance mode "hierarchy" (set_distance_mode) switches the
// certificate off, as for the planar polyline.
// A polyline lying in one plane (any plane, within kPlaneTolerance of its
// extent) also holds the planar Polyline of its in-plane coordinates: at load,
// the rigid rotation R and origin c that take the plane to z = 0; a query point
// p becomes q = R (p - c) (9 multiply-adds), and its distance is
// sqrt(d2(q_x, q_y)^2 + q_z^2), d2 the planar polyline's (with its certified
// clearance index on dense paths). Distances are invariant under the rotation;
// the vertices' distance from the fitted plane, at most kPlaneTolerance times
// the extent, bounds the difference from the exact 3D value (see centerline3.cpp).
// A plane z = const is the exact case (R = identity, c = (0, 0, z)): runs of
// points in that plane get the planar values, to the bit, the same values as
// the hierarchy's (the segment distance arithmetic is the same with a zero
// added); points off it take the 3D way, as in any non-planar path.
#pragma once

#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <vector>

#include "catsim/centerline.hpp"
#include "catsim/types.hpp"

namespace catsim {

namespace detail {
template <int D>
class SegmentHierarchy;
}

class Polyline3 {
public:
    // vertices: (N, 3), N >= 2, finite, no zero-length segment, no reversal;
    // reference_normal, when given, finite and not parallel to the first
    // tangent. Otherwise std::invalid_argument naming the vertex.
    explicit Polyline3(Points3d vertices, std::optional<Vec3> reference_normal = std::nullopt);
    ~Polyline3();
    // Not movable: the hierarchy points into the polyline's arrays. Shared by pointer.
    Polyline3(const Polyline3&) = delete;
    Polyline3& operator=(const Polyline3&) = delete;

    Eigen::Index n_vertices() const { return vertices_.rows(); }
    Eigen::Index n_segments() const { return vertices_.rows() - 1; }
    double length() const { return arc_lengths_[n_vertices() - 1]; }
    const Points3d& vertices() const { return vertices_; }
    const Eigen::VectorXd& arc_lengths() const { return arc_lengths_; }
    // Whether every vertex has the same z (the exact planar embedding).
    bool is_planar_z() const { return static_cast<bool>(planar_) && plane_is_z_; }
    // Whether the polyline lies in one plane within kPlaneTolerance of its
    // extent, so that distances take the planar index.
    bool is_planar() const { return static_cast<bool>(planar_); }
    // The plane's rotation (rows: two in-plane axes, then the unit normal) and
    // origin: in-plane coordinates of p are (R (p - c)).head<2>(). Identity and
    // (0, 0, z) for a plane z = const; meaningful only when is_planar().
    const Mat3& plane_rotation() const { return plane_rotation_; }
    const Vec3& plane_origin() const { return plane_origin_; }
    // Largest distance of a vertex from that plane (0 for z = const).
    double plane_deviation() const { return plane_deviation_; }
    static constexpr double kPlaneTolerance = 1e-12;

    // Lumen radius per vertex, as Polyline::set_radii / radius_on / radius.
    void set_radii(Eigen::VectorXd radii);
    bool has_radii() const { return radii_.size() > 0; }
    const Eigen::VectorXd& radii() const { return radii_; }
    double radius_on(Eigen::Index k, double s) const;
    double radius(double s) const { return radius_on(segment_of(s), s); }
    // As Polyline::nearest_in_window (declared after Prefix below).

    // As Polyline: arc_lengths[k] < s <= arc_lengths[k+1], clamped to the end segments.
    Eigen::Index segment_of(double s) const;
    Vec3 point(double s) const;
    // As point(s), the segment searched from `near` (as Polyline::point(s, near)).
    Vec3 point(double s, Eigen::Index near) const;
    Vec3 tangent(double s) const;
    // Parallel-transport frame at s (the segment's; at a vertex the incoming one's).
    const Mat3& frame(double s) const { return frames_[static_cast<std::size_t>(segment_of(s))]; }
    const Mat3& segment_frame(Eigen::Index k) const { return frames_[static_cast<std::size_t>(k)]; }
    Pose3 pose(double s) const;

    NearestPoint nearest(const Vec3& p, double s_max, Eigen::Index hint = -1) const;

    struct Prefix {
        double s_max;
        Eigen::Index last_segment;
        double last_length;
        Polyline::Prefix planar;  // the planar polyline's prefix (planar paths only)
    };
    Prefix prepare(double s_max) const;
    // As nearest(p, s_max, hint) with prefix = prepare(s_max), computed once for
    // many queries on the same prefix.
    NearestPoint nearest(const Vec3& p, const Prefix& prefix, Eigen::Index hint) const;
    bool nearest_in_window(const Prefix& prefix, const Vec3& p, double distance, Eigen::Index hint,
                           NearestPoint* out) const;

    // Distances of runs of nearby points to the prefix (as Polyline::distances):
    // short prefixes scanned, longer ones searched in the hierarchy with each
    // point's answer as the next one's hint. `hint` as there; no value depends on it.
    struct Run {
        const double* xs;
        const double* ys;
        const double* zs;
        Eigen::Index count;
        double* out;
        Eigen::Index* hint;  // may be null
    };
    static constexpr int kMaxRuns = Polyline::kMaxRuns;
    void distances(const Prefix& prefix, const Run* runs, int n_runs) const;
    // A planar path in a plane other than z = const: callers that build their
    // points in the plane's coordinates q = R (p - c) (plane_rotation,
    // plane_origin) give them here and skip the rotation; the same values as
    // distances() of the points p, up to the rounding of the rotation.
    bool is_tilted_plane() const { return static_cast<bool>(planar_) && !plane_is_z_; }
    void plane_distances(const Prefix& prefix, const Run* runs, int n_runs) const;
    void distances(const double* xs, const double* ys, const double* zs, Eigen::Index count, double s_max,
                   double* out) const {
        const Run run{xs, ys, zs, count, out, nullptr};
        distances(prepare(s_max), &run, 1);
    }

    static constexpr Eigen::Index kScanSegments = Polyline::kScanSegments;

    // Diagnostics of the tube certificate, for tests (each builds the clearances
    // if they were not built yet). The certificate alone for one point: true and
    // the squared distance when it holds (searching from segment *hint, updated).
    bool certified_distance2(const Vec3& p, double s_max, Eigen::Index* hint, double* d2) const;
    // Segment k's clearance for every direction, and for the back half (see
    // centerline3.cpp; >= the first).
    double segment_clearance(Eigen::Index k) const { return clearances()[static_cast<std::size_t>(k)].all; }
    double segment_back_clearance(Eigen::Index k) const {
        return clearances()[static_cast<std::size_t>(k)].back;
    }

private:
    struct Clearance {
        double all = 0.0;             // for every direction
        double back = 0.0;            // for directions u with u . normal < 0
        Vec3 normal = Vec3::Zero();   // towards what limited `all`
    };
    bool certified(const Vec3& p, const Prefix& pre, Eigen::Index* hint, double* d2) const;
    const std::vector<Clearance>& clearances() const;
    void build_clearances() const;
    void build_frames(const std::optional<Vec3>& reference_normal);
    Mat3 default_start_frame() const;
    void scan(const Prefix& pre, const Run& run) const;

    Points3d vertices_;
    Points3d directions_;
    Eigen::VectorXd segment_lengths_;
    Eigen::VectorXd arc_lengths_;
    Eigen::VectorXd radii_;  // per vertex, empty when none
    std::vector<Mat3> frames_;  // per segment
    std::unique_ptr<detail::SegmentHierarchy<3>> hierarchy_;
    void build_plane();
    double planar_arc(Eigen::Index k, double usable) const;
    void planar_runs(const Prefix& pre, const Run* runs, int n_runs) const;  // rotate, plane_distances

    std::unique_ptr<Polyline> planar_;  // the in-plane polyline when the path is planar
    bool plane_is_z_ = false;           // the plane is z = const: in-plane coordinates (x, y), exactly
    Mat3 plane_rotation_ = Mat3::Identity();
    Vec3 plane_origin_ = Vec3::Zero();
    double plane_deviation_ = 0.0;
    double extent_ = 0.0;       // the diagonal of the vertices' bounding box
    double scan_margin_ = 0.0;  // scan(): safety margin of its segment bound (m)
    double window_slack_ = 0.0;  // nearest_in_window's tolerance on a tilted plane
    std::vector<std::int32_t> bucket_segment_;  // dense polylines: segment at each arc-length bucket
    double bucket_scale_ = 0.0;                 // buckets per metre
    mutable std::once_flag clearance_once_;
    mutable std::vector<Clearance> clearance_;  // per segment, rounded down
};

}  // namespace catsim
