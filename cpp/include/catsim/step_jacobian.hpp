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

#include <functional>
#include <vector>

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

// The same, written into `out` (its buffers reused when their sizes fit: the
// local solver's evaluations allocate nothing).
void step_jacobian(const StepEvaluator& evaluator, const StepState& state, double target_arc,
                   const Eigen::Ref<const Eigen::VectorXd>& body_samples,
                   const Eigen::Ref<const Eigen::VectorXd>& action, StepJacobian& out);
void step_jacobian(const StepEvaluator3& evaluator, const StepState3& state, double target_arc,
                   const Eigen::Ref<const Eigen::VectorXd>& body_samples,
                   const Eigen::Ref<const Eigen::VectorXd>& action, StepJacobian& out);

// One step as a local solver sees it (issue 14): values and unit-box gradients of
// the objective and of the constraint pieces at z in [0, 1]^nv, in one call.
//
// The action is x = lower + z span (clipped into [lower, lower + span]), in the
// evaluator's units (SI); every returned length is multiplied by length_scale
// (e.g. 100: cm), so the derivatives are d(value * length_scale)/dz. Pieces
// (each <= 0 when satisfied, margin added): d_tip - tip_limit, then with
// body_max one b_j - body_limit per *active* body sample (set_active; default
// every sample), otherwise d_body_mean - body_limit. Every point also updates
// a count of evaluations and the best point by Deb's feasible-first rules on
// the full constraints (d_tip - tip_limit, d_body_metric - body_limit): the
// inactive samples count there, so a point is never called feasible on the
// subset the solver sees. Non-finite values become huge (kLocalHuge) and
// non-finite derivatives 0, which is what SLSQP can model.
struct LocalOptions {
    double length_scale = 1.0;
    double tip_limit = 0.0;   // in scaled units
    double body_limit = 0.0;  // in scaled units
    double margin = 0.0;      // added to every piece
    bool body_max = true;     // d_body_max (pieces per sample) or d_body_mean
};

constexpr double kLocalHuge = 1e300;

class StepLocalProblem {
public:
    // Writes the values and gradients of `action` into its second argument.
    using Evaluate = std::function<void(const Eigen::VectorXd& action, StepJacobian& out)>;

    StepLocalProblem(Evaluate evaluate, Eigen::VectorXd lower, Eigen::VectorXd span, LocalOptions options,
                     Eigen::Index n_samples);

    int n_variables() const { return static_cast<int>(lower_.size()); }
    // 1 + the active samples (body_max) or 2.
    int n_pieces() const { return 1 + (opt_.body_max ? static_cast<int>(active_.size()) : 1); }
    void set_active(std::vector<Eigen::Index> samples);  // sorted, unique, in [0, S)
    const std::vector<Eigen::Index>& active() const { return active_; }

    // Values at z (evaluated unless z is the last point). False when z is not
    // finite (nothing evaluated).
    bool at(const double* z);
    // Objective at z; grad (n_variables) may be null.
    double objective(const double* z, double* grad);
    // Pieces at z into result (n_pieces); grad (n_pieces x n_variables, row-major) may be null.
    void pieces(const double* z, double* result, double* grad);

    const LocalOptions& options() const { return opt_; }
    long evaluations() const { return evaluations_; }
    // Body values b_j * length_scale - body_limit at the last point (S).
    const Eigen::VectorXd& last_body() const { return body_; }
    bool has_best() const { return has_best_; }
    const Eigen::VectorXd& best_z() const { return best_z_; }
    double best_objective() const { return best_f_; }
    double best_violation() const { return best_v_; }
    const Eigen::Vector2d& best_constraints() const { return best_c_; }

private:
    Evaluate evaluate_;
    Eigen::VectorXd lower_, span_;
    LocalOptions opt_;
    Eigen::Index n_samples_ = 0;
    std::vector<Eigen::Index> active_;
    Eigen::VectorXd z_, x_;
    Eigen::RowVectorXd unit_;  // length_scale * span: d/dx to d/dz
    StepJacobian values_;      // the last point's, its buffers reused
    bool has_point_ = false;
    long evaluations_ = 0;
    double f_ = 0.0, tip_ = 0.0, body_metric_ = 0.0;
    Eigen::VectorXd body_, f_grad_, tip_grad_, mean_grad_;
    RowMatrixXd body_jac_;
    bool has_best_ = false;
    Eigen::VectorXd best_z_;
    double best_f_ = 0.0, best_v_ = 0.0;
    Eigen::Vector2d best_c_ = Eigen::Vector2d::Zero();
};

// d/dx (1 - cos x)/x and d/dx sin(x)/x, exact to double precision at every x.
double chord_normal_derivative(double x);
double chord_tangent_derivative(double x);

}  // namespace catsim
