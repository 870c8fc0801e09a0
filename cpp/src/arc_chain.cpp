#include "catsim/arc_chain.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace catsim {

ArcChain::ArcChain(std::vector<double> section_lengths, double bending_stiffness)
    : section_lengths_(std::move(section_lengths)), bending_stiffness_(bending_stiffness) {
    if (section_lengths_.empty()) throw std::invalid_argument("an arc chain needs at least one section");
    if (!(std::isfinite(bending_stiffness_) && bending_stiffness_ > 0.0))
        throw std::invalid_argument("bending stiffness must be a positive finite number, got " +
                                    std::to_string(bending_stiffness_));
    section_starts_.assign(1, 0.0);
    for (std::size_t i = 0; i < section_lengths_.size(); ++i) {
        const double li = section_lengths_[i];
        if (!(std::isfinite(li) && li > 0.0))
            throw std::invalid_argument("section length " + std::to_string(i) +
                                        " must be a positive finite number, got " + std::to_string(li));
        section_starts_.push_back(section_starts_.back() + li);
    }
    length_ = section_starts_.back();
    bending_directions_.assign(section_lengths_.size(), 0.0);
}

ArcChain::ArcChain(std::vector<double> section_lengths, double bending_stiffness,
                   std::vector<double> bending_directions)
    : ArcChain(std::move(section_lengths), bending_stiffness) {
    if (bending_directions.size() != section_lengths_.size())
        throw std::invalid_argument("bending_directions: one per section (" + std::to_string(section_lengths_.size()) +
                                    "), got " + std::to_string(bending_directions.size()));
    for (std::size_t i = 0; i < bending_directions.size(); ++i)
        if (!std::isfinite(bending_directions[i]))
            throw std::invalid_argument("bending direction " + std::to_string(i) + " must be finite");
    bending_directions_ = std::move(bending_directions);
}

bool ArcChain::is_planar() const {
    return std::all_of(bending_directions_.begin(), bending_directions_.end(), [](double p) { return p == 0.0; });
}

void ArcChain::section_poses3(const double* moments, const Pose3& base, Pose3* out) const {
    out[0] = base;
    for (int i = 0; i < n_sections(); ++i) {
        const auto u = static_cast<std::size_t>(i);
        const double kappa = moments[i] / bending_stiffness_;
        const double psi = bending_directions_[u];
        const Vec3 b = bending_vector(out[i].frame, psi);
        out[i + 1].point = arc_point3(out[i], b, kappa, section_lengths_[u]);
        out[i + 1].frame = arc_frame3(out[i].frame, psi, b, kappa, section_lengths_[u]);
    }
}

Pose3 ArcChain::tip3(const double* moments, const Pose3& base) const {
    std::vector<Pose3> poses(static_cast<std::size_t>(n_sections()) + 1);
    section_poses3(moments, base, poses.data());
    return poses.back();
}

Points3d ArcChain::points3(const double* moments, const Eigen::Ref<const Eigen::VectorXd>& s,
                           const Pose3& base) const {
    std::vector<Pose3> poses(static_cast<std::size_t>(n_sections()) + 1);
    section_poses3(moments, base, poses.data());
    Points3d out(s.size(), 3);
    for (Eigen::Index j = 0; j < s.size(); ++j) {
        const int i = section_of(s[j]);
        const auto u = static_cast<std::size_t>(i);
        const Vec3 b = bending_vector(poses[u].frame, bending_directions_[u]);
        out.row(j) = arc_point3(poses[u], b, moments[i] / bending_stiffness_, s[j] - section_starts_[u]).transpose();
    }
    return out;
}

std::vector<Mat3> ArcChain::frames3(const double* moments, const Eigen::Ref<const Eigen::VectorXd>& s,
                                    const Pose3& base) const {
    std::vector<Pose3> poses(static_cast<std::size_t>(n_sections()) + 1);
    section_poses3(moments, base, poses.data());
    std::vector<Mat3> out(static_cast<std::size_t>(s.size()));
    for (Eigen::Index j = 0; j < s.size(); ++j) {
        const int i = section_of(s[j]);
        const auto u = static_cast<std::size_t>(i);
        const double psi = bending_directions_[u];
        const Vec3 b = bending_vector(poses[u].frame, psi);
        out[static_cast<std::size_t>(j)] =
            arc_frame3(poses[u].frame, psi, b, moments[i] / bending_stiffness_, s[j] - section_starts_[u]);
    }
    return out;
}

void ArcChain::section_poses(const double* moments, const Pose& base, Pose* out) const {
    out[0] = base;
    for (int i = 0; i < n_sections(); ++i) {
        const double kappa = moments[i] / bending_stiffness_;
        const double li = section_lengths_[static_cast<std::size_t>(i)];
        out[i + 1].point = arc_point(out[i].point, out[i].heading, kappa, li);
        out[i + 1].heading = out[i].heading + kappa * li;
    }
}

Pose ArcChain::tip(const double* moments, const Pose& base) const {
    std::vector<Pose> poses(static_cast<std::size_t>(n_sections()) + 1);
    section_poses(moments, base, poses.data());
    return poses.back();
}

int ArcChain::section_of(double s) const {
    // First section whose end is >= s; s beyond the tip stays in the last one.
    const auto it = std::lower_bound(section_starts_.begin() + 1, section_starts_.end(), s);
    const auto idx = static_cast<int>(it - (section_starts_.begin() + 1));
    return std::min(idx, n_sections() - 1);
}

Points2d ArcChain::points(const double* moments, const Eigen::Ref<const Eigen::VectorXd>& s,
                          const Pose& base) const {
    std::vector<Pose> poses(static_cast<std::size_t>(n_sections()) + 1);
    section_poses(moments, base, poses.data());
    Points2d out(s.size(), 2);
    for (Eigen::Index j = 0; j < s.size(); ++j) {
        const int i = section_of(s[j]);
        const double sigma = s[j] - section_starts_[static_cast<std::size_t>(i)];
        out.row(j) = arc_point(poses[static_cast<std::size_t>(i)].point,
                               poses[static_cast<std::size_t>(i)].heading,
                               moments[i] / bending_stiffness_, sigma)
                         .transpose();
    }
    return out;
}

}  // namespace catsim
