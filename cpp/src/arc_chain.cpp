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
