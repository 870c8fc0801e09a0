// A planar polyline with arc-length parametrisation, and exact distances from
// points to a prefix [0, s_max] of it, method.md sections 2-3.
//
// Distance queries use a bounding-volume hierarchy over contiguous runs of
// segments. Contiguous runs fit polylines well (neighbouring segments are
// neighbours in space), and a prefix is then a simple index cut: a node whose
// first segment lies beyond the prefix is skipped whole. Queries are exact: a
// node is pruned only when its box is at least as far as the best segment found.
#pragma once

#include <cstdint>
#include <vector>

#include "catsim/types.hpp"

namespace catsim {

// Nearest point of a polyline prefix to a query point.
struct NearestPoint {
    double distance = 0.0;
    double arc_length = 0.0;  // arc length of the nearest point on the path
    Eigen::Index segment = 0;
};

class Polyline {
public:
    // vertices: (N, 2), N >= 2, finite, no two consecutive vertices equal.
    explicit Polyline(Points2d vertices);

    Eigen::Index n_vertices() const { return vertices_.rows(); }
    Eigen::Index n_segments() const { return vertices_.rows() - 1; }
    double length() const { return arc_lengths_[n_vertices() - 1]; }
    const Points2d& vertices() const { return vertices_; }
    const Eigen::VectorXd& arc_lengths() const { return arc_lengths_; }

    // Segment holding arc length s: arc_lengths[k] < s <= arc_lengths[k+1],
    // clamped to the first / last segment outside [0, length].
    Eigen::Index segment_of(double s) const;

    // Point and unit tangent at arc length s. Outside [0, length] the end
    // segments are extended as straight lines.
    Vec2 point(double s) const;
    Vec2 tangent(double s) const;
    double heading(double s) const;

    // Distance from p to the prefix [0, s_max] (s_max clamped to [0, length]).
    // `hint` is a segment index near the answer (for example the answer of the
    // previous, nearby query): it only speeds the search up, the result is the
    // same for any hint.
    NearestPoint nearest(const Vec2& p, double s_max, Eigen::Index hint = -1) const;
    double distance(const Vec2& p, double s_max, Eigen::Index* hint = nullptr) const;

    // Distances from `count` points (xs[j], ys[j]) to the prefix [0, s_max],
    // written to out[j]. Meant for runs of nearby points such as the samples of
    // one catheter body: short prefixes are scanned segment by segment in a loop
    // the compiler vectorises over the points; longer ones use the hierarchy with
    // each point's answer as the next one's hint. Both give the same values as
    // distance(), to the last bit.
    void distances(const double* xs, const double* ys, Eigen::Index count, double s_max, double* out) const;

    // Prefixes with at most this many segments are scanned without the hierarchy.
    static constexpr Eigen::Index kScanSegments = 16;

    // Number of BVH nodes (for tests and diagnostics).
    std::size_t n_nodes() const { return nodes_.size(); }

private:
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
    struct Prefix {
        Eigen::Index last_segment;  // segments > last_segment are excluded
        double last_length;         // usable length of the last segment
    };

    Prefix prefix(double s_max) const;
    std::int32_t build(std::int32_t first, std::int32_t last);
    // Squared distance from p to segment i limited to length `usable`; t = position along it.
    double segment_distance2(const Vec2& p, Eigen::Index i, double usable, double* t) const;

    Points2d vertices_;
    Points2d directions_;  // unit direction of each segment
    // The same segment data as separate arrays, for the vectorised scan.
    std::vector<double> seg_x_, seg_y_, seg_dx_, seg_dy_;
    Eigen::VectorXd segment_lengths_;
    Eigen::VectorXd arc_lengths_;
    std::vector<Node> nodes_;
    std::vector<std::int32_t> leaf_of_;  // leaf node holding each segment
};

}  // namespace catsim
