// The segment of an arc length, searched from a nearby segment (internal).
//
// Both polylines (2D and 3D) map an arc length s to the segment holding it: the
// largest k with arc_lengths[k] < s (else 0), capped at the last segment, which is
// what their binary search finds. Stepping there from a segment near the answer (a
// bucket's first segment, or the nearest point's segment) gives the same k.
#pragma once

#include <algorithm>

#include <Eigen/Core>

namespace catsim::detail {

inline Eigen::Index step_to_segment(const Eigen::VectorXd& arc_lengths, Eigen::Index last, double s,
                                    Eigen::Index k) {
    k = std::clamp<Eigen::Index>(k, 0, last);
    while (k < last && arc_lengths[k + 1] < s) ++k;
    while (k > 0 && arc_lengths[k] >= s) --k;
    return k;
}

}  // namespace catsim::detail
