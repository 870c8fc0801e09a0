// One tracking step's batch objective and constraints, method.md section 3.
//
// For a state (moments, insertion depth, base pose), a target arc length on
// the extended path and K candidate actions u = (dM_1..dM_n, dd), evaluate
// d_tip, d_body_mean, d_body_max and J = d_tip + gamma * d_body_mean for every
// candidate in one call. All lengths in metres, moments in N*m.
#pragma once

#include <cmath>
#include <limits>
#include <memory>

#include "catsim/arc_chain.hpp"
#include "catsim/centerline.hpp"

namespace catsim {

enum class BaseMotion {
    Rail,      // base at the path point and tangent at arc length d + dd (default)
    Straight,  // (P 8): base moves along its heading; new heading = tangent nearest the new base
};

struct StepState {
    Eigen::VectorXd moments;  // n values, N*m
    double depth = 0.0;       // insertion depth d_t, m (arc length of the base on the extended path)
    Pose base;                // base pose at step t
};

struct StepEvaluation {
    Eigen::VectorXd objective;
    Eigen::VectorXd tip_distance;
    Eigen::VectorXd body_mean;
    Eigen::VectorXd body_max;
    // Lumen clearance (method.md section 8), only when the evaluator has a wall
    // offset: w = max_j (b_j + offset - rho(s*_j)), b_j the body distance (the
    // same numbers as body_max's) and s*_j the arc length of a nearest point of
    // the prefix to sample j. Which one, where several are equally near: the one
    // a short walk along the path from the previous sample's foot ends on when
    // that segment is at exactly b_j (Polyline::nearest_in_window), else
    // Polyline::nearest's, the one on the lowest-index segment. Else empty.
    Eigen::VectorXd wall_excess;
};

struct ActionBounds {
    Eigen::VectorXd lower;
    Eigen::VectorXd upper;
};

// Base pose after pushing by dd from `state` (shared by the evaluator and the tracker).
Pose advance_base(const Polyline& path, const StepState& state, double dd, double target_arc,
                  BaseMotion motion);

// Section 3 bounds: dM_i in [min(-M_max, -|M_i|), max(M_max, |M_i|)], intersected
// with |M_i + dM_i| <= moment_limit when that is finite; dd in [0.5, 2] * tip_to_target.
ActionBounds action_bounds(const Eigen::Ref<const Eigen::VectorXd>& moments, double tip_to_target,
                           double moment_step_max, double moment_limit);

class StepEvaluator {
public:
    StepEvaluator(ArcChain chain, std::shared_ptr<const Polyline> path, double gamma, BaseMotion motion);

    const ArcChain& chain() const { return chain_; }
    const Polyline& path() const { return *path_; }
    double gamma() const { return gamma_; }
    BaseMotion base_motion() const { return motion_; }

    // Lumen clearance: offset = catheter radius + margin (m), finite and >= 0;
    // the path must have radii (std::invalid_argument otherwise). NaN: off.
    void set_wall_offset(double offset);
    bool has_wall() const { return !std::isnan(wall_offset_); }
    double wall_offset() const { return wall_offset_; }

    // body_samples: S arc lengths in (0, length] measured from the base.
    // actions: (K, n + 1). Candidates are independent, so the batch is split
    // into n_threads contiguous chunks; results do not depend on n_threads.
    StepEvaluation evaluate(const StepState& state, double target_arc,
                            const Eigen::Ref<const Eigen::VectorXd>& body_samples,
                            const Eigen::Ref<const RowMatrixXd>& actions, int n_threads = 1) const;

private:
    ArcChain chain_;
    std::shared_ptr<const Polyline> path_;
    double gamma_;
    BaseMotion motion_;
    double wall_offset_ = std::numeric_limits<double>::quiet_NaN();
};

}  // namespace catsim
