// Lumen radius along a polyline, method.md section 8: one radius per vertex,
// linear in arc length between vertices. Shared by Polyline and Polyline3.
#pragma once

#include <cmath>
#include <stdexcept>
#include <string>

#include "catsim/types.hpp"

namespace catsim::detail {

// Radius at arc length s on segment k, s clamped to the segment. Exact at both
// vertices ((1 - l) r_k + l r_{k+1} with l = 0 or 1) and on constant runs.
inline double lumen_radius(const Eigen::VectorXd& radii, const Eigen::VectorXd& arc_lengths,
                           const Eigen::VectorXd& segment_lengths, Eigen::Index k, double s) {
    const double r0 = radii[k], r1 = radii[k + 1];
    if (r0 == r1) return r0;
    double l = (s - arc_lengths[k]) / segment_lengths[k];
    l = l < 0.0 ? 0.0 : (l > 1.0 ? 1.0 : l);
    return (1.0 - l) * r0 + l * r1;
}

// n_vertices radii, each finite and >= 0; otherwise std::invalid_argument naming the vertex.
inline void check_radii(const Eigen::VectorXd& radii, Eigen::Index n_vertices) {
    if (radii.size() != n_vertices)
        throw std::invalid_argument("radii must have one value per vertex (" + std::to_string(n_vertices) +
                                    "), got " + std::to_string(radii.size()));
    for (Eigen::Index i = 0; i < radii.size(); ++i)
        if (!(std::isfinite(radii[i]) && radii[i] >= 0.0))
            throw std::invalid_argument("radii[" + std::to_string(i) + "] must be finite and >= 0, got " +
                                        std::to_string(radii[i]));
}

}  // namespace catsim::detail
