// The clearance index of a dense polyline: certified exact distances in a few
// segment distances per query point. Internal to the core (not installed with
// the public headers); the method and its proofs are in centerline_clearance.cpp.
//
// A Polyline builds its index lazily, on the first dense distance query, once
// (Polyline::clearance_index(), std::call_once). The index holds no reference
// to its polyline: every query is handed the polyline it was built from.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <vector>

#include "catsim/centerline.hpp"

namespace catsim::detail {

class ClearanceIndex {
public:
    using Prefix = Polyline::Prefix;
    using Run = Polyline::Run;

    explicit ClearanceIndex(const Polyline& path);

    // The clearance of the end point of the prefix (stored in Prefix::end_clearance).
    double end_clearance(const Polyline& path, const Prefix& pre) const;
    // Polyline::distances() for prefixes of more than kScanSegments segments.
    void distances(const Polyline& path, const Prefix& pre, const Run* runs, int n_runs) const;
    // The certificate alone for one point (Polyline::certified_distance()).
    bool certified(const Polyline& path, const Vec2& p, const Prefix& pre, Eigen::Index* hint, double* d2) const;

    double segment_clearance(Eigen::Index i, int side) const;
    double vertex_clearance(Eigen::Index i) const;

private:
    // One cache line per segment for the certified queries, which visit few
    // segments each but in no order the prefetcher could guess from one array.
    struct alignas(64) Segment {
        double x, y, dx, dy;  // start vertex and unit direction
        double length;
        float clear_left, clear_right, clear_corner;  // clearances, rounded down; corner = start vertex
        float bend;        // turning per length into the next segment (> 0 to the left)
        float inv_length;  // (bend and inv_length only steer the search)
        // kConvexLeft / kConvexRight: both neighbours turn away from that side (or
        // go straight on) by less than 60 degrees, so neither is nearer than this
        // segment to a point on that side that projects well inside it.
        std::uint32_t flags;
    };
    static constexpr std::uint32_t kConvexLeft = 1, kConvexRight = 2;
    static constexpr Eigen::Index kWindow = Polyline::kWindow;

    void build_segments(const Polyline& path);
    void build_clearances(const Polyline& path);
    std::array<double, 2> segment_clearances(const Polyline& path, Eigen::Index j, double cap,
                                             std::int32_t* limiter) const;
    static double cone_search(const Polyline& path, const Vec2& apex, const Vec2& a1, const Vec2& a2,
                              Eigen::Index lo, Eigen::Index hi, double limit);
    Eigen::Index segment_near(const Polyline& path, double s, Eigen::Index lo, Eigen::Index hi) const;
    bool certify_slab(const Vec2& p, const Prefix& pre, Eigen::Index k, double t, double* d2) const;
    bool certify_corner(const Vec2& p, const Prefix& pre, Eigen::Index v, double* d2) const;
    double window_d2(const Vec2& p, const Prefix& pre, Eigen::Index first, Eigen::Index last) const;

    std::vector<Segment> segments_;
    // Per segment, left and right; per vertex, the outer side of the corner (0
    // at the two ends). In full precision; segments_ holds them rounded down to float.
    std::vector<double> clearance_left_, clearance_right_, clearance_vertex_;
};

// The lazily built index of one polyline.
struct LazyClearance {
    std::once_flag once;
    std::atomic<bool> built{false};  // for has_clearance_index(); queries go through `once`
    std::unique_ptr<const ClearanceIndex> index;
};

}  // namespace catsim::detail
