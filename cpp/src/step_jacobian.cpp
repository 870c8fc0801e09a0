// Exact Jacobians of one step's distances (see catsim/step_jacobian.hpp). One
// implementation in R^3 serves both evaluators: a planar step is embedded as
// method.md section 7 says (z = 0, frame planar_frame(heading), psi = 0), which
// is exactly the planar arc chain.
#include "catsim/step_jacobian.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <algorithm>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <utility>
#include <vector>

namespace catsim {

namespace {

// Both chord derivatives at x from sh = sin(x/2), ch = cos(x/2): sin x = 2 sh ch
// and 1 - cos x = 2 sh^2 (no cancellation), so one sincos serves a body point
// and its derivatives. Below |x| = 0.1 their Taylor series.
void chord_derivatives(double x, double sh, double ch, double& normal, double& tangent) {
    const double x2 = x * x;
    if (std::abs(x) < 0.1) {
        // (1 - cos x)/x = x/2 - x^3/24 + x^5/720 - x^7/40320 + x^9/3628800 - ...
        normal = 0.5 + x2 * (-1.0 / 8.0 + x2 * (1.0 / 144.0 + x2 * (-1.0 / 5760.0 + x2 * (1.0 / 403200.0))));
        // sin(x)/x = 1 - x^2/6 + x^4/120 - x^6/5040 + x^8/362880 - x^10/39916800 + ...
        tangent = x * (-1.0 / 3.0 + x2 * (1.0 / 30.0 + x2 * (-1.0 / 840.0 + x2 * (1.0 / 45360.0 - x2 / 3991680.0))));
        return;
    }
    const double sin_x = 2.0 * sh * ch, one_minus_cos = 2.0 * sh * sh;
    normal = (x * sin_x - one_minus_cos) / x2;
    tangent = (x * (1.0 - one_minus_cos) - sin_x) / x2;
}

}  // namespace

double chord_normal_derivative(double x) {
    double normal, tangent;
    chord_derivatives(x, std::sin(0.5 * x), std::cos(0.5 * x), normal, tangent);
    return normal;
}

double chord_tangent_derivative(double x) {
    double normal, tangent;
    chord_derivatives(x, std::sin(0.5 * x), std::cos(0.5 * x), normal, tangent);
    return tangent;
}

namespace {

using Mat3X = Eigen::Matrix<double, 3, Eigen::Dynamic>;

// How the action moves the base, to first order: dd translates the body along
// `along` (the base frame is constant along a path segment), droll (when
// `roll`) turns it about the base tangent.
struct BaseDerivative {
    Pose3 base;  // the base after the action
    Vec3 along;
    bool roll = false;
};

// Per-section buffers of a BodyJacobian. One per thread, reused: a local solver
// evaluates tens of thousands of points per selection, and allocating these
// afresh each time cost about a tenth of an evaluation.
struct BodyBuffers {
    std::vector<Vec3> points, b, a, end;
    std::vector<Mat3> frames;
    std::vector<double> kappa, zero_psi;
    Eigen::VectorXd moments;
    Mat3X jac;
};

BodyBuffers& body_buffers() {
    thread_local BodyBuffers buffers;
    return buffers;
}

// The body after the action: points at the samples and at the tip, and their
// 3 x n_variables Jacobians. Uses the thread's BodyBuffers: one at a time per thread.
class BodyJacobian {
public:
    BodyJacobian(const ArcChain& chain, const std::vector<double>& psi, const Eigen::VectorXd& moments,
                 const BaseDerivative& base, BodyBuffers& buffers)
        : chain_(chain), base_(base), n_(chain.n_sections()), nv_(n_ + (base.roll ? 2 : 1)),
          points_(buffers.points), b_(buffers.b), a_(buffers.a), end_(buffers.end), frames_(buffers.frames),
          kappa_(buffers.kappa) {
        inv_ei_ = 1.0 / chain.bending_stiffness();
        const auto un = static_cast<std::size_t>(n_);
        points_.resize(un + 1);
        frames_.resize(un + 1);
        b_.resize(un);
        a_.resize(un);
        kappa_.resize(un);
        end_.resize(un);
        points_[0] = base.base.point;
        frames_[0] = base.base.frame;
        for (std::size_t i = 0; i < un; ++i) {
            const double l = chain.section_lengths()[i];
            kappa_[i] = moments[static_cast<Eigen::Index>(i)] * inv_ei_;
            b_[i] = bending_vector(frames_[i], psi[i]);
            a_[i] = frames_[i].col(2).cross(b_[i]);
            const Pose3 start{points_[i], frames_[i]};
            points_[i + 1] = arc_point3(start, b_[i], kappa_[i], l);
            frames_[i + 1] = arc_frame3(frames_[i], psi[i], b_[i], kappa_[i], l);
            const double x = kappa_[i] * l;
            double normal, tangent;
            chord_derivatives(x, std::sin(0.5 * x), std::cos(0.5 * x), normal, tangent);
            end_[i] = (l * l) * (normal * b_[i] + tangent * frames_[i].col(2));
        }
    }

    int n_variables() const { return nv_; }
    double length() const { return chain_.length(); }

    // The tip (arc length = the catheter's length) and its Jacobian.
    Vec3 tip(Mat3X& jac) const { return point(chain_.length(), jac); }

    // Point at arc length sigma from the base and its Jacobian.
    Vec3 point(double sigma, Mat3X& jac) const {
        const int k = sigma >= chain_.length() ? n_ - 1 : chain_.section_of(sigma);
        const auto uk = static_cast<std::size_t>(k);
        const double tau = sigma - chain_.section_starts()[uk];
        // arc_point3 written out with the one sincos the derivatives below share.
        const double x = kappa_[uk] * tau, half = 0.5 * x;
        const double sh = std::sin(half), ch = std::cos(half);
        const double chord = tau * (half * half < 1e-8 ? sinc(half) : sh / half);
        const Vec3 p = points_[uk] + (chord * sh) * b_[uk] + (chord * ch) * frames_[uk].col(2);
        jac.setZero(3, nv_);
        for (std::size_t i = 0; i < uk; ++i) {
            const double l = chain_.section_lengths()[i];
            jac.col(static_cast<Eigen::Index>(i)) = inv_ei_ * (end_[i] + l * a_[i].cross(p - points_[i + 1]));
        }
        double normal, tangent;
        chord_derivatives(x, sh, ch, normal, tangent);
        jac.col(k) = inv_ei_ * (tau * tau) * (normal * b_[uk] + tangent * frames_[uk].col(2));
        jac.col(n_) = base_.along;
        if (base_.roll) jac.col(n_ + 1) = base_.base.frame.col(2).cross(p - base_.base.point);
        return p;
    }

private:
    const ArcChain& chain_;
    BaseDerivative base_;
    int n_, nv_;
    double inv_ei_ = 0.0;
    std::vector<Vec3>&points_, &b_, &a_, &end_;
    std::vector<Mat3>& frames_;
    std::vector<double>& kappa_;
};

// The distances and their gradients, given the body and a nearest-point query
// nearest(p) -> (distance, nearest point of the prefix).
// Written into `out`, whose buffers are reused when their sizes fit.
template <class Nearest>
void assemble(const BodyJacobian& body, const Vec3& target, double gamma,
              const Eigen::Ref<const Eigen::VectorXd>& samples, Mat3X& jac, StepJacobian& out, Nearest&& nearest) {
    const Eigen::Index S = samples.size();
    const int nv = body.n_variables();
    out.body.resize(S);
    out.body_jac.setZero(S, nv);
    jac.resize(3, nv);
    double sum = 0.0;
    out.body_max = -1.0;
    const double on_path = 1e-9 * body.length();
    for (Eigen::Index j = 0; j < S; ++j) {
        const Vec3 p = body.point(samples[j], jac);
        Vec3 c;
        const double d = nearest(p, c);
        out.body[j] = d;
        sum += d;
        if (d > out.body_max) {
            out.body_max = d;
            out.body_max_sample = j;
        }
        // On the path (to rounding: b_j <= 1e-9 catheter lengths) p - c is
        // noise: the subgradient 0 is used.
        if (d > on_path) out.body_jac.row(j).noalias() = ((p - c) / d).transpose() * jac;
    }
    const Vec3 tip = body.tip(jac);
    const Vec3 gap = tip - target;
    out.tip_distance = gap.norm();
    out.tip_grad.setZero(nv);
    if (out.tip_distance > on_path) out.tip_grad.transpose().noalias() = (gap / out.tip_distance).transpose() * jac;
    const double inv_s = 1.0 / static_cast<double>(S);
    out.body_mean = sum * inv_s;
    out.body_mean_grad = out.body_jac.colwise().sum().transpose() * inv_s;
    out.body_max_grad = out.body_jac.row(out.body_max_sample).transpose();
    out.objective = out.tip_distance + gamma * out.body_mean;
    out.objective_grad = out.tip_grad + gamma * out.body_mean_grad;
}

void check_sizes(int n, int nv, Eigen::Index moments, Eigen::Index samples, Eigen::Index action) {
    if (moments != n) throw std::invalid_argument("state has the wrong number of moments");
    if (action != nv) throw std::invalid_argument("the action needs n_variables entries");
    if (samples < 1) throw std::invalid_argument("need at least one body sample");
}

}  // namespace

StepJacobian step_jacobian(const StepEvaluator& evaluator, const StepState& state, double target_arc,
                           const Eigen::Ref<const Eigen::VectorXd>& body_samples,
                           const Eigen::Ref<const Eigen::VectorXd>& action) {
    StepJacobian out;
    step_jacobian(evaluator, state, target_arc, body_samples, action, out);
    return out;
}

StepJacobian step_jacobian(const StepEvaluator3& evaluator, const StepState3& state, double target_arc,
                           const Eigen::Ref<const Eigen::VectorXd>& body_samples,
                           const Eigen::Ref<const Eigen::VectorXd>& action) {
    StepJacobian out;
    step_jacobian(evaluator, state, target_arc, body_samples, action, out);
    return out;
}

void step_jacobian(const StepEvaluator& evaluator, const StepState& state, double target_arc,
                   const Eigen::Ref<const Eigen::VectorXd>& body_samples,
                   const Eigen::Ref<const Eigen::VectorXd>& action, StepJacobian& out) {
    const ArcChain& chain = evaluator.chain();
    const Polyline& path = evaluator.path();
    const int n = chain.n_sections();
    check_sizes(n, n + 1, state.moments.size(), body_samples.size(), action.size());
    BodyBuffers& buffers = body_buffers();
    Eigen::VectorXd& moments = buffers.moments;
    moments = state.moments + action.head(n);
    const double dd = action[n];
    const Pose base = advance_base(path, state, dd, target_arc, evaluator.base_motion());
    const Vec2 along = evaluator.base_motion() == BaseMotion::Rail
                           ? path.tangent(state.depth + dd)
                           : Vec2(std::cos(state.base.heading), std::sin(state.base.heading));
    BaseDerivative bd;
    bd.base = {Vec3(base.point.x(), base.point.y(), 0.0), planar_frame(base.heading)};
    bd.along = Vec3(along.x(), along.y(), 0.0);
    // The planar evaluator's chain is planar whatever its directions say.
    buffers.zero_psi.assign(static_cast<std::size_t>(n), 0.0);
    const BodyJacobian body(chain, buffers.zero_psi, moments, bd, buffers);
    const Vec2 q = path.point(target_arc);
    assemble(body, Vec3(q.x(), q.y(), 0.0), evaluator.gamma(), body_samples, buffers.jac, out,
                    [&, hint = Eigen::Index{-1}, pre = path.prefix(target_arc)](const Vec3& p, Vec3& c) mutable {
                        // The previous sample's segment: coherent queries (exact either way).
                        const NearestPoint np = path.nearest(Vec2(p.x(), p.y()), pre, hint);
                        hint = np.segment;
                        const Vec2 foot = path.point(np.arc_length, np.segment);
                        c = Vec3(foot.x(), foot.y(), 0.0);
                        return np.distance;
                    });
}

void step_jacobian(const StepEvaluator3& evaluator, const StepState3& state, double target_arc,
                   const Eigen::Ref<const Eigen::VectorXd>& body_samples,
                   const Eigen::Ref<const Eigen::VectorXd>& action, StepJacobian& out) {
    const ArcChain& chain = evaluator.chain();
    const Polyline3& path = evaluator.path();
    const int n = chain.n_sections();
    check_sizes(n, evaluator.n_variables(), state.moments.size(), body_samples.size(), action.size());
    BodyBuffers& buffers = body_buffers();
    Eigen::VectorXd& moments = buffers.moments;
    moments = state.moments + action.head(n);
    const double dd = action[n];
    const double droll = evaluator.roll() ? action[n + 1] : 0.0;
    BaseDerivative bd;
    bd.base = advance_base3(path, state, dd, droll, target_arc, evaluator.base_motion());
    bd.along = evaluator.base_motion() == BaseMotion::Rail ? path.tangent(state.depth + dd)
                                                           : Vec3(state.base.frame.col(2));
    bd.roll = evaluator.roll();
    const BodyJacobian body(chain, chain.bending_directions(), moments, bd, buffers);
    assemble(body, path.point(target_arc), evaluator.gamma(), body_samples, buffers.jac, out,
                    [&, hint = Eigen::Index{-1}, pre = path.prepare(target_arc)](const Vec3& p, Vec3& c) mutable {
        const NearestPoint np = path.nearest(p, pre, hint);  // as the planar step
        hint = np.segment;
        c = path.point(np.arc_length, np.segment);
        return np.distance;
    });
}

namespace {

double finite_or_huge(double v) { return std::isfinite(v) ? v : kLocalHuge; }
double finite_or_zero(double v) { return std::isfinite(v) ? v : 0.0; }

}  // namespace

StepLocalProblem::StepLocalProblem(Evaluate evaluate, Eigen::VectorXd lower, Eigen::VectorXd span,
                                   LocalOptions options, Eigen::Index n_samples)
    : evaluate_(std::move(evaluate)), lower_(std::move(lower)), span_(std::move(span)), opt_(options) {
    if (lower_.size() != span_.size() || lower_.size() < 1)
        throw std::invalid_argument("lower and span need the same, non-zero size");
    if (n_samples < 1) throw std::invalid_argument("need at least one body sample");
    n_samples_ = n_samples;
    active_.resize(static_cast<std::size_t>(n_samples));
    for (Eigen::Index j = 0; j < n_samples; ++j) active_[static_cast<std::size_t>(j)] = j;
    z_.resize(lower_.size());
    x_.resize(lower_.size());
    best_z_.setZero(lower_.size());
    // d(value * s)/dz_i = s * dvalue/dx_i * span_i.
    unit_ = (opt_.length_scale * span_).transpose();
}

void StepLocalProblem::set_active(std::vector<Eigen::Index> samples) {
    const Eigen::Index S = n_samples_;
    std::sort(samples.begin(), samples.end());
    samples.erase(std::unique(samples.begin(), samples.end()), samples.end());
    for (const Eigen::Index j : samples)
        if (j < 0 || j >= S) throw std::invalid_argument("an active sample index lies outside [0, S)");
    active_ = std::move(samples);
}

bool StepLocalProblem::at(const double* z) {
    const Eigen::Index nv = lower_.size();
    if (has_point_ && std::memcmp(z, z_.data(), sizeof(double) * static_cast<std::size_t>(nv)) == 0) return true;
    for (Eigen::Index i = 0; i < nv; ++i)
        if (!std::isfinite(z[i])) return false;
    for (Eigen::Index i = 0; i < nv; ++i) {
        z_[i] = z[i];
        x_[i] = std::clamp(lower_[i] + z[i] * span_[i], lower_[i], lower_[i] + span_[i]);
    }
    StepJacobian& r = values_;
    evaluate_(x_, r);
    ++evaluations_;
    has_point_ = true;
    const double s = opt_.length_scale;
    const Eigen::RowVectorXd& unit = unit_;
    f_ = finite_or_huge(r.objective * s);
    tip_ = r.tip_distance * s - opt_.tip_limit;
    body_metric_ = (opt_.body_max ? r.body_max : r.body_mean) * s - opt_.body_limit;
    body_ = (r.body * s).array() - opt_.body_limit;
    f_grad_ = (r.objective_grad.transpose().array() * unit.array()).unaryExpr(&finite_or_zero).transpose();
    tip_grad_ = (r.tip_grad.transpose().array() * unit.array()).unaryExpr(&finite_or_zero).transpose();
    mean_grad_ = (r.body_mean_grad.transpose().array() * unit.array()).unaryExpr(&finite_or_zero).transpose();
    body_jac_ = (r.body_jac.array().rowwise() * unit.array()).unaryExpr(&finite_or_zero).matrix();
    // Deb's rules on the full constraints (NaN violation ranks last).
    constexpr double inf = std::numeric_limits<double>::infinity();
    double v = 0.0;
    for (const double c : {tip_, body_metric_}) {
        if (c > 0.0) v += c;
        else if (c != c) v = inf;
    }
    if (v != v) v = inf;
    const double f = std::isnan(r.objective) ? inf : r.objective * s;
    if (!has_best_ || v < best_v_ || (v == best_v_ && f < best_f_)) {
        has_best_ = true;
        best_z_ = z_;
        best_f_ = f;
        best_v_ = v;
        best_c_ = Eigen::Vector2d(tip_, body_metric_);
    }
    return true;
}

double StepLocalProblem::objective(const double* z, double* grad) {
    if (!at(z)) {
        if (grad) std::fill(grad, grad + lower_.size(), 0.0);
        return kLocalHuge;
    }
    if (grad) std::copy(f_grad_.data(), f_grad_.data() + f_grad_.size(), grad);
    return f_;
}

void StepLocalProblem::pieces(const double* z, double* result, double* grad) {
    const Eigen::Index nv = lower_.size();
    const int m = n_pieces();
    if (!at(z)) {
        std::fill(result, result + m, kLocalHuge);
        if (grad) std::fill(grad, grad + m * nv, 0.0);
        return;
    }
    const double margin = opt_.margin;
    result[0] = finite_or_huge(tip_ + margin);
    if (grad) std::copy(tip_grad_.data(), tip_grad_.data() + nv, grad);
    if (!opt_.body_max) {
        result[1] = finite_or_huge(body_metric_ + margin);
        if (grad) std::copy(mean_grad_.data(), mean_grad_.data() + nv, grad + nv);
        return;
    }
    for (std::size_t k = 0; k < active_.size(); ++k) {
        const Eigen::Index j = active_[k];
        result[k + 1] = finite_or_huge(body_[j] + margin);
        if (grad) {
            const double* row = body_jac_.data() + j * nv;
            std::copy(row, row + nv, grad + static_cast<Eigen::Index>(k + 1) * nv);
        }
    }
}

}  // namespace catsim
