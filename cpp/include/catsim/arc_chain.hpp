// Arc-chain (piecewise constant curvature) model of a catheter with n actuators
// in series, method.md section 1. Each section bends into a circular arc of
// curvature kappa_i = M_i / EI. Points use the sinc form, which has no division
// by a moment, so a relaxed actuator (M_i = 0) is an ordinary straight section.
//
// In 3D (method.md section 7) section i bends towards b_i = cos(psi_i) e1 +
// sin(psi_i) e2 of the frame at its start (psi_i: its bending direction). The
// planar methods (Pose, heading) are the psi = 0 / z = 0 specialisation of the
// 3D ones (Pose3, frame); tests prove them equal (cpp/tests/test_arc_chain.cpp).
#pragma once

#include <vector>

#include "catsim/types.hpp"

namespace catsim {

class ArcChain {
public:
    // section_lengths in m (each > 0), bending_stiffness EI in N*m^2 (> 0).
    ArcChain(std::vector<double> section_lengths, double bending_stiffness);
    // With a bending direction psi_i (rad, finite) per section.
    ArcChain(std::vector<double> section_lengths, double bending_stiffness,
             std::vector<double> bending_directions);

    int n_sections() const { return static_cast<int>(section_lengths_.size()); }
    double length() const { return length_; }
    double bending_stiffness() const { return bending_stiffness_; }
    const std::vector<double>& section_lengths() const { return section_lengths_; }
    const std::vector<double>& bending_directions() const { return bending_directions_; }
    // Whether every bending direction is 0 (a planar catheter).
    bool is_planar() const;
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

    // 3D: pose at the start of every section plus the tip pose (n + 1 entries).
    void section_poses3(const double* moments, const Pose3& base, Pose3* out) const;
    Pose3 tip3(const double* moments, const Pose3& base) const;
    // Points / frames at arc lengths s (m from the base; as points()).
    Points3d points3(const double* moments, const Eigen::Ref<const Eigen::VectorXd>& s, const Pose3& base) const;
    std::vector<Mat3> frames3(const double* moments, const Eigen::Ref<const Eigen::VectorXd>& s,
                              const Pose3& base) const;

    // Section index holding arc length s (s on a boundary belongs to the earlier section).
    int section_of(double s) const;

private:
    std::vector<double> section_lengths_;
    std::vector<double> section_starts_;
    std::vector<double> bending_directions_;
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

// The bending plane of a section starting with `frame` and bending direction
// psi: its tangent t = frame e_z and direction b = cos(psi) e1 + sin(psi) e2.
inline Vec3 bending_vector(const Mat3& frame, double psi) {
    if (psi == 0.0) return frame.col(0);
    return std::cos(psi) * frame.col(0) + std::sin(psi) * frame.col(1);
}

// Point and frame at local arc length sigma of a section that starts at
// `start` (point, frame) with bending direction psi and curvature kappa
// (method.md section 7): with x = kappa sigma,
//   p = P + sigma sinc(x/2) (sin(x/2) b + cos(x/2) t),   R = R0 Rot(a, x).
inline Vec3 arc_point3(const Pose3& start, const Vec3& b, double kappa, double sigma) {
    const double half_turn = 0.5 * kappa * sigma;
    const double chord = sigma * sinc(half_turn);
    return start.point + (chord * std::sin(half_turn)) * b + (chord * std::cos(half_turn)) * start.frame.col(2);
}

inline Mat3 arc_frame3(const Mat3& frame, double psi, const Vec3& b, double kappa, double sigma) {
    const double x = kappa * sigma;
    const double c = std::cos(x), s = std::sin(x);
    const Vec3 t = frame.col(2);
    Mat3 out;
    out.col(2) = c * t + s * b;
    const Vec3 b_new = c * b - s * t;
    if (psi == 0.0) {
        // b = e1, a = e2: e1 turns with the tangent, e2 is the axis.
        out.col(0) = b_new;
        out.col(1) = frame.col(1);
    } else {
        const double cp = std::cos(psi), sp = std::sin(psi);
        const Vec3 a = -sp * frame.col(0) + cp * frame.col(1);  // the rotation axis, unchanged
        out.col(0) = cp * b_new - sp * a;
        out.col(1) = sp * b_new + cp * a;
    }
    return out;
}

}  // namespace catsim
