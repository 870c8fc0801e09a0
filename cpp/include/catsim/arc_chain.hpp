// Arc-chain (piecewise constant curvature) model of a catheter with n actuators
// in series, method.md section 1. Each section bends into a circular arc of
// curvature kappa_i = M_i / EI. Points use the sinc form, which has no division
// by a moment, so a relaxed actuator (M_i = 0) is an ordinary straight section.
#pragma once

#include <vector>

#include "catsim/types.hpp"

namespace catsim {

class ArcChain {
public:
    // section_lengths in m (each > 0), bending_stiffness EI in N*m^2 (> 0).
    ArcChain(std::vector<double> section_lengths, double bending_stiffness);

    int n_sections() const { return static_cast<int>(section_lengths_.size()); }
    double length() const { return length_; }
    double bending_stiffness() const { return bending_stiffness_; }
    const std::vector<double>& section_lengths() const { return section_lengths_; }
    // Arc length at which section i starts (size n + 1, last = length).
    const std::vector<double>& section_starts() const { return section_starts_; }

    // Pose at the start of every section plus the tip pose (n + 1 entries).
    // `moments` points to n values in N*m.
    void section_poses(const double* moments, const Pose& base, Pose* out) const;

    Pose tip(const double* moments, const Pose& base) const;

    // Shape points at arc lengths s (m, measured from the base; any order).
    // Arc lengths beyond the tip continue the last arc, below 0 the first one.
    Points2d points(const double* moments, const Eigen::Ref<const Eigen::VectorXd>& s,
                    const Pose& base) const;

    // Section index holding arc length s (s on a boundary belongs to the earlier section).
    int section_of(double s) const;

private:
    std::vector<double> section_lengths_;
    std::vector<double> section_starts_;
    double bending_stiffness_;
    double length_;
};

// Point at local arc length sigma along an arc that starts at `start` with
// heading `theta` and has curvature `kappa` (method.md section 1).
inline Vec2 arc_point(const Vec2& start, double theta, double kappa, double sigma) {
    const double half_turn = 0.5 * kappa * sigma;
    const double chord = sigma * sinc(half_turn);
    return {start.x() + chord * std::cos(theta + half_turn),
            start.y() + chord * std::sin(theta + half_turn)};
}

}  // namespace catsim
