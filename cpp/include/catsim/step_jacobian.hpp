// Exact first derivatives of one tracking step's distances with respect to the
// action u = (dM_1..dM_n, dd[, droll]) (method.md sections 1-3 and 7), for the
// gradient-based step solvers (issue 14).
//
// Shape derivatives come from the arc chain in its sinc form: with x = kappa l,
// a section's end point moves by l^2 (g1(x) b + g2(x) t) per unit of kappa,
// g1 = d/dx (1 - cos x)/x and g2 = d/dx sin(x)/x, taken from their Taylor
// series for |x| < 0.1 (so exact at M = 0, no division by a moment), and
// everything beyond the section turns rigidly about its axis a = t x b by
// l dkappa. On the rail the base frame is constant along a path segment, so dd
// translates the whole body along the segment's tangent (Straight: along the
// base tangent); droll turns it about the base tangent.
//
// Distances: b_j = |p_j - c_j| with c_j the nearest point of the prefix; its
// gradient is the unit vector (p_j - c_j) / b_j times dp_j/du (the envelope
// theorem: c_j's motion does not contribute). It is exact wherever the nearest
// point is unique. At a tie (a point equidistant from two parts of the prefix)
// it is the gradient of the part the distance query returns, a valid one-sided
// gradient: exact for the directions in which that part stays nearest. On the
// path (b_j <= 1e-9 catheter lengths, where p_j - c_j is rounding noise) the
// gradient is 0, a subgradient of the distance there; d_tip likewise. d_body_max takes the gradient of
// its active sample (the first index among equal maxima), with the same
// one-sided meaning at ties; the per-sample rows let a solver use one
// constraint per sample instead. Where the base crosses a path vertex (dd
// moving d + dd over a vertex) the derivative is the segment's on the side
// the evaluator uses (the arc length's segment, see Polyline::segment_of).
#pragma once

#include "catsim/step_evaluator.hpp"
#include "catsim/step_evaluator3.hpp"

namespace catsim {

// One action's values (as evaluate() returns them) and their gradients.
struct StepJacobian {
    double objective = 0.0;
    double tip_distance = 0.0;
    double body_mean = 0.0;
    double body_max = 0.0;
    Eigen::Index body_max_sample = 0;  // the active sample of body_max
    Eigen::VectorXd body;              // b_j, S values
    Eigen::VectorXd objective_grad;    // each gradient has n_variables entries
    Eigen::VectorXd tip_grad;
    Eigen::VectorXd body_mean_grad;
    Eigen::VectorXd body_max_grad;
    RowMatrixXd body_jac;              // (S, n_variables): row j = gradient of b_j
};

// The planar evaluator's step (n + 1 variables).
StepJacobian step_jacobian(const StepEvaluator& evaluator, const StepState& state, double target_arc,
                           const Eigen::Ref<const Eigen::VectorXd>& body_samples,
                           const Eigen::Ref<const Eigen::VectorXd>& action);

// The 3D evaluator's step (n_variables(): n + 1, or n + 2 with roll).
StepJacobian step_jacobian(const StepEvaluator3& evaluator, const StepState3& state, double target_arc,
                           const Eigen::Ref<const Eigen::VectorXd>& body_samples,
                           const Eigen::Ref<const Eigen::VectorXd>& action);

// d/dx (1 - cos x)/x and d/dx sin(x)/x, exact to double precision at every x.
double chord_normal_derivative(double x);
double chord_tangent_derivative(double x);

}  // namespace catsim
