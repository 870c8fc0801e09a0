// A planar polyline with arc-length parametrisation, and exact distances from
// points to a prefix [0, s_max] of it, method.md sections 2-3.
//
// Distance queries use a bounding-volume hierarchy over contiguous runs of
// segments. Contiguous runs fit polylines well (neighbouring segments are
// neighbours in space), and a prefix is then a simple index cut: a node whose
// first segment lies beyond the prefix is skipped whole. Queries are exact: a
// node is pruned only when its box is at least as far as the best segment found.
//
// Dense polylines (more than kScanSegments segments) also get a certified fast
// path for runs of nearby query points, through an internal clearance index
// (cpp/src/clearance_index.hpp, centerline_clearance.cpp): each segment and
// corner stores a clearance, the radius up to which a point that projects onto
// it cannot be nearer to any segment outside a window of one neighbour on each
// side. A query then costs a projection or two and one to three segment
// distances; when the certificate does not hold it falls back to the
// hierarchy. Both give the same numbers, to the bit.
//
// The index is built lazily, on the first dense distance query of a polyline
// (std::call_once, so concurrent first queries from several threads build it
// once): a polyline that never answers one, such as a centerline before its
// access segment is added, never pays for it.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "catsim/types.hpp"

namespace catsim {

// Nearest point of a polyline prefix to a query point.
struct NearestPoint {
    double distance = 0.0;
    double distance2 = 0.0;  // its square, as computed (distance = sqrt(distance2))
    double arc_length = 0.0;  // arc length of the nearest point on the path
    Eigen::Index segment = 0;
};

namespace detail {
class ClearanceIndex;  // cpp/src/clearance_index.hpp
struct LazyClearance;
}  // namespace detail

// How dense distance queries are answered, process-wide. Certified (the
// default): the clearance index, then the hierarchy where no certificate
// holds. Hierarchy: the hierarchy alone, and no index is ever built. Both give
// the same values, to the bit; the switch is a diagnostic for benchmarks and
// tests (catsim._core.set_distance_mode).
enum class DistanceMode { Certified, Hierarchy };
void set_distance_mode(DistanceMode mode);
DistanceMode distance_mode();

class Polyline {
public:
    // vertices: (N, 2), N >= 2, finite, no two consecutive vertices equal; every
    // squared segment length positive and finite, and the squared extent finite
    // (distances are compared squared). Otherwise std::invalid_argument.
    explicit Polyline(Points2d vertices);
    ~Polyline();
    Polyline(Polyline&&) noexcept;
    Polyline& operator=(Polyline&&) noexcept;
    Polyline(const Polyline&) = delete;
    Polyline& operator=(const Polyline&) = delete;

    Eigen::Index n_vertices() const { return vertices_.rows(); }
    Eigen::Index n_segments() const { return vertices_.rows() - 1; }
    double length() const { return arc_lengths_[n_vertices() - 1]; }
    const Points2d& vertices() const { return vertices_; }
    const Eigen::VectorXd& arc_lengths() const { return arc_lengths_; }

    // Lumen radius per vertex (method.md section 8), linear in arc length
    // between vertices; none (empty) unless set. set_radii: n_vertices values,
    // finite and >= 0, else std::invalid_argument. Set it before sharing the
    // polyline (it is read without locks by concurrent evaluations).
    void set_radii(Eigen::VectorXd radii);
    bool has_radii() const { return radii_.size() > 0; }
    const Eigen::VectorXd& radii() const { return radii_; }
    // Radius at arc length s of segment k (s clamped to it); at s, clamped to [0, length].
    double radius_on(Eigen::Index k, double s) const;
    double radius(double s) const { return radius_on(segment_of(s), s); }

    // Segment holding arc length s: arc_lengths[k] < s <= arc_lengths[k+1],
    // clamped to the first / last segment outside [0, length].
    Eigen::Index segment_of(double s) const;

    // Point and unit tangent at arc length s. Outside [0, length] the end
    // segments are extended as straight lines.
    Vec2 point(double s) const;
    // As point(s), the segment searched from `near` (a segment at or next to the
    // answer, e.g. the nearest point's): the same point, bit for bit, for any near.
    Vec2 point(double s, Eigen::Index near) const;
    Vec2 tangent(double s) const;
    double heading(double s) const;
    Pose pose(double s) const;  // point(s) and heading(s), with one segment lookup

    // Distance from p to the prefix [0, s_max] (s_max clamped to [0, length]).
    // `hint` is a segment index near the answer (for example the answer of the
    // previous, nearby query): it only speeds the search up, the result is the
    // same for any hint.
    NearestPoint nearest(const Vec2& p, double s_max, Eigen::Index hint = -1) const;
    double distance(const Vec2& p, double s_max, Eigen::Index* hint = nullptr) const;

    // A prefix [0, s_max] prepared for many distance queries: where it ends and,
    // for dense polylines, the clearance of its end point (which depends on s_max).
    struct Prefix {
        double s_max;                // clamped to [0, length]
        Eigen::Index last_segment;   // segments > last_segment are excluded
        double last_length;          // usable length of the last segment
        double end_clearance = 0.0;  // 0: points past the end take the hierarchy
    };
    Prefix prepare(double s_max) const;
    Prefix prefix(double s_max) const;  // as prepare(s_max), without the end clearance
    // As nearest(p, s_max, hint) with prefix = prefix(s_max), computed once for
    // many queries on the same prefix.
    NearestPoint nearest(const Vec2& p, const Prefix& prefix, Eigen::Index hint) const;
    // For the lumen clearance of runs of points: the nearest point of p on the
    // prefix when a segment among hint - 1, hint, hint + 1 (the first in that
    // order) is at exactly `distance` from p, as distances() computed it, so is
    // a nearest point; false otherwise (the caller then takes nearest()).
    bool nearest_in_window(const Prefix& prefix, const Vec2& p, double distance, Eigen::Index hint,
                           NearestPoint* out) const;

    // Distances from `count` points (xs[j], ys[j]) to the prefix, written to
    // out[j]. Meant for runs of nearby points such as the samples of one
    // catheter body: short prefixes are scanned segment by segment in a loop the
    // compiler vectorises over the points; longer ones are certified point by
    // point (see above) or, failing that, searched in the hierarchy with each
    // point's answer as the next one's hint. All give the same values as
    // distance(), to the last bit. `hint`, when given, carries a segment near the
    // first point in and the one found for the first point out: runs such as
    // the bodies of candidate catheters all start near the same base. Like
    // nearest()'s hint, it changes no value.
    void distances(const Prefix& prefix, const double* xs, const double* ys, Eigen::Index count,
                   double* out, Eigen::Index* hint = nullptr) const;
    void distances(const double* xs, const double* ys, Eigen::Index count, double s_max, double* out,
                   Eigen::Index* hint = nullptr) const {
        distances(prepare(s_max), xs, ys, count, out, hint);
    }

    // Several runs at once, for example the bodies of up to kMaxRuns candidate
    // catheters: the same values as one distances() call per run, but on dense
    // polylines their searches interleave, which hides each one's latency.
    struct Run {
        const double* xs;
        const double* ys;
        Eigen::Index count;
        double* out;
        Eigen::Index* hint;  // may be null
    };
    static constexpr int kMaxRuns = 4;
    void distances(const Prefix& prefix, const Run* runs, int n_runs) const;

    // Diagnostics of the clearance index, for tests (each builds the index if
    // it was not built yet, whatever the distance mode).
    // The certified fast path on its own: true and the distance in *distance
    // when the clearance certificate holds for p (searching from segment *hint,
    // which is updated), false when the caller must fall back to nearest().
    // Always false for polylines of at most kScanSegments segments, which have
    // no clearances.
    bool certified_distance(const Vec2& p, double s_max, Eigen::Index* hint, double* distance) const;
    // Clearance of segment i on its left (side = +1) or right (side = -1), and
    // of the outer side of interior vertex i (1 <= i < n_vertices - 1): see
    // centerline_clearance.cpp. Zero when none was computed.
    double segment_clearance(Eigen::Index i, int side) const;
    double vertex_clearance(Eigen::Index i) const;
    // Whether the clearance index has been built (it is, lazily, on the first
    // dense distance query in the certified mode).
    bool has_clearance_index() const;

    // Prefixes with at most this many segments are scanned without the hierarchy.
    static constexpr Eigen::Index kScanSegments = 16;
    // Neighbours on each side that a clearance certificate leaves to be checked.
    static constexpr Eigen::Index kWindow = 1;

    // Number of BVH nodes (for tests and diagnostics).
    std::size_t n_nodes() const { return nodes_.size(); }

private:
    friend class detail::ClearanceIndex;
    // A node bounds its run of segments twice: by an axis-aligned box and by a
    // capsule (the chord from its first to its last vertex, inflated by the
    // largest distance of its vertices from that chord). The capsule is tight
    // for long, nearly straight or gently curved runs, where boxes are loose.
    struct Node {
        double min_x, min_y, max_x, max_y;
        double chord_x, chord_y, chord_ux, chord_uy, chord_len, radius;
        std::int32_t first, last;  // segment range [first, last)
        std::int32_t left, right;  // children, -1 for a leaf
        std::int32_t parent;       // -1 for the root
    };

    std::int32_t build(std::int32_t first, std::int32_t last);
    void build_buckets();
    // The clearance index, built on the first call (thread-safe).
    const detail::ClearanceIndex& clearance_index() const;
    // Squared distance from p to segment i limited to length `usable`; t = position along it.
    double segment_distance2(const Vec2& p, Eigen::Index i, double usable, double* t) const;

    Points2d vertices_;
    Points2d directions_;  // unit direction of each segment
    Eigen::VectorXd segment_lengths_;
    Eigen::VectorXd arc_lengths_;
    Eigen::VectorXd radii_;  // per vertex, empty when none
    std::vector<Node> nodes_;
    std::vector<std::int32_t> leaf_of_;  // leaf node holding each segment
    // Arc-length buckets of dense polylines: bucket b starts in segment bucket_segment_[b].
    std::vector<std::int32_t> bucket_segment_;
    double bucket_scale_ = 0.0;  // buckets per metre
    std::unique_ptr<detail::LazyClearance> clearance_;  // dense polylines only
};

}  // namespace catsim
