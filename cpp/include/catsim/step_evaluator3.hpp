// One tracking step's batch objective and constraints in 3D, method.md
// sections 3 and 7: the state carries a base frame and a roll angle, the
// catheter bends each section in its own direction psi_i, and an action may
// roll the catheter about its base tangent (u = dM_1..dM_n, dd[, droll]).
//
// The planar StepEvaluator is this evaluator's specialisation to psi = 0, no
// roll and a path in z = 0 (kept separately: it is the code every 2D scenario
// runs, with the planar certified distance index); tests prove both give the
// same J, d_tip, d_body_mean and d_body_max (cpp/tests/test_step_evaluator3.cpp,
// tests/test_core3d_evaluator.py). All lengths in metres, moments in N*m, angles in rad.
#pragma once

#include <memory>

#include "catsim/arc_chain.hpp"
#include "catsim/centerline3.hpp"
#include "catsim/step_evaluator.hpp"

namespace catsim {

struct StepState3 {
    Eigen::VectorXd moments;  // n values, N*m
    double depth = 0.0;       // insertion depth d_t, m
    double roll = 0.0;        // accumulated roll alpha_t, rad
    Pose3 base;               // base point and frame at step t (the frame includes the roll)
};

// Base pose after pushing by dd and rolling by droll. Rail: the path point at
// d + dd with frame R_pt(d + dd) Rot(z, roll + droll). Straight (P 8): the base
// moves by dd along its tangent; the frame is the path's at the nearest point
// of the prefix [0, target_arc], turned by roll + droll.
Pose3 advance_base3(const Polyline3& path, const StepState3& state, double dd, double droll, double target_arc,
                    BaseMotion motion);

// Section 3 bounds (action_bounds) and, when roll_step_max is finite (>= 0),
// droll in [-roll_step_max, roll_step_max] as an (n + 2)-th variable.
ActionBounds action_bounds3(const Eigen::Ref<const Eigen::VectorXd>& moments, double tip_to_target,
                            double moment_step_max, double moment_limit, double roll_step_max);

class StepEvaluator3 {
public:
    StepEvaluator3(ArcChain chain, std::shared_ptr<const Polyline3> path, double gamma, BaseMotion motion,
                   bool roll);

    const ArcChain& chain() const { return chain_; }
    const Polyline3& path() const { return *path_; }
    double gamma() const { return gamma_; }
    BaseMotion base_motion() const { return motion_; }
    bool roll() const { return roll_; }
    int n_variables() const { return chain_.n_sections() + (roll_ ? 2 : 1); }

    // Lumen clearance, as StepEvaluator::set_wall_offset (StepEvaluation::wall_excess).
    void set_wall_offset(double offset);
    bool has_wall() const { return !std::isnan(wall_offset_); }
    double wall_offset() const { return wall_offset_; }

    // actions: (K, n_variables()). As StepEvaluator::evaluate; results do not
    // depend on n_threads.
    StepEvaluation evaluate(const StepState3& state, double target_arc,
                            const Eigen::Ref<const Eigen::VectorXd>& body_samples,
                            const Eigen::Ref<const RowMatrixXd>& actions, int n_threads = 1) const;

private:
    ArcChain chain_;
    std::shared_ptr<const Polyline3> path_;
    double gamma_;
    BaseMotion motion_;
    bool roll_;
    double wall_offset_ = std::numeric_limits<double>::quiet_NaN();
};

}  // namespace catsim
