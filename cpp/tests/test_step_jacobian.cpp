// step_jacobian against central differences of the evaluators' evaluate()
// (relative 1e-6 where smooth), and the series branch of the chord derivatives
// against their closed forms in long double.
#include <memory>
#include <random>

#include "catsim/step_jacobian.hpp"
#include "check.hpp"

using namespace catsim;

namespace {
const double kEI = 1e8 * 3.14159265358979 * std::pow(0.004, 4) / 4;

long double normal_closed(long double x) { return (x * std::sin(x) - (1.0L - std::cos(x))) / (x * x); }
long double tangent_closed(long double x) { return (x * std::cos(x) - std::sin(x)) / (x * x); }

Eigen::VectorXd samples(double length, int S) {
    Eigen::VectorXd s(S);
    for (int j = 0; j < S; ++j) s[j] = (j + 0.5) * length / S;
    return s;
}

// Central differences of evaluate()'s four outputs at u, steps h.
void check_against_differences(const StepJacobian& got, const std::function<StepEvaluation(const RowMatrixXd&)>& f,
                               const Eigen::VectorXd& u, const Eigen::VectorXd& h) {
    const Eigen::Index nv = u.size();
    RowMatrixXd U(2 * nv, nv);
    for (Eigen::Index i = 0; i < nv; ++i) {
        U.row(2 * i) = u.transpose();
        U.row(2 * i + 1) = u.transpose();
        U(2 * i, i) += h[i];
        U(2 * i + 1, i) -= h[i];
    }
    const StepEvaluation r = f(U);
    const std::pair<const Eigen::VectorXd*, const Eigen::VectorXd*> pairs[] = {
        {&r.tip_distance, &got.tip_grad},
        {&r.body_mean, &got.body_mean_grad},
        {&r.body_max, &got.body_max_grad},
        {&r.objective, &got.objective_grad}};
    for (const auto& [values, grad] : pairs) {
        const double scale = grad->cwiseAbs().maxCoeff();
        for (Eigen::Index i = 0; i < nv; ++i) {
            const double fd = ((*values)[2 * i] - (*values)[2 * i + 1]) / (2 * h[i]);
            CHECK_NEAR((*grad)[i], fd, 1e-6 * scale + 1e-10);
        }
    }
}
}  // namespace

TEST(chord_derivatives_are_exact_on_both_sides_of_the_series) {
    CHECK(chord_normal_derivative(0.0) == 0.5);
    CHECK(chord_tangent_derivative(0.0) == 0.0);
    for (const double x : {1e-3, 0.01, 0.05, 0.0999, 0.1, 0.3, 1.0, -0.07, -2.0, 6.0}) {
        CHECK_CLOSE(chord_normal_derivative(x), static_cast<double>(normal_closed(x)), 1e-13);
        CHECK_CLOSE(chord_tangent_derivative(x), static_cast<double>(tangent_closed(x)), 1e-12);
    }
}

TEST(planar_and_3d_jacobians_match_central_differences) {
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> uni(-1.0, 1.0);
    // Access segment, then a quarter circle of radius 3 cm in 40 segments.
    Points2d v(42, 2);
    v.row(0) << 0.0, -0.02;
    for (int k = 0; k <= 40; ++k) {
        const double a = 1.5707963267948966 * k / 40;
        v.row(k + 1) << 0.03 * (std::cos(a) - 1.0), 0.03 * std::sin(a);
    }
    auto path2 = std::make_shared<Polyline>(v);
    Points3d v3(v.rows(), 3);
    for (Eigen::Index k = 0; k < v.rows(); ++k) v3.row(k) << v(k, 0), v(k, 1), 0.1 * v(k, 0) * v(k, 0);
    auto path3 = std::make_shared<Polyline3>(v3);
    for (int n = 1; n <= 3; ++n) {
        const ArcChain chain(std::vector<double>(static_cast<std::size_t>(n), 0.02 / n), kEI);
        const Eigen::VectorXd s = samples(0.02, 50);
        for (const BaseMotion motion : {BaseMotion::Rail, BaseMotion::Straight}) {
            for (const bool relaxed : {true, false}) {
                StepState st{Eigen::VectorXd::Zero(n), 0.027, {}};
                if (!relaxed)
                    for (int i = 0; i < n; ++i) st.moments[i] = 2 * uni(rng);
                st.base = path2->pose(st.depth);
                Eigen::VectorXd u = Eigen::VectorXd::Zero(n + 1), h = Eigen::VectorXd::Constant(n + 1, 1e-4);
                if (!relaxed)
                    for (int i = 0; i < n; ++i) u[i] = uni(rng);
                u[n] = 1.1e-3;
                h[n] = 1e-7;
                const StepEvaluator e2(chain, path2, 0.8, motion);
                check_against_differences(step_jacobian(e2, st, 0.05, s, u),
                                          [&](const RowMatrixXd& U) { return e2.evaluate(st, 0.05, s, U); }, u, h);

                // 3D, with roll and bending directions.
                const ArcChain chain3(std::vector<double>(static_cast<std::size_t>(n), 0.02 / n), kEI,
                                      std::vector<double>(static_cast<std::size_t>(n), 0.7));
                const StepEvaluator3 e3(chain3, path3, 0.8, motion, true);
                StepState3 st3{st.moments, st.depth, 0.3, path3->pose(st.depth)};
                st3.base.frame = rolled(st3.base.frame, st3.roll);
                Eigen::VectorXd u3(n + 2), h3(n + 2);
                u3 << u, 0.2;
                h3 << h, 1e-6;
                check_against_differences(step_jacobian(e3, st3, 0.05, s, u3),
                                          [&](const RowMatrixXd& U) { return e3.evaluate(st3, 0.05, s, U); }, u3, h3);
            }
        }
    }
}

TEST(local_problem_is_the_jacobian_in_the_unit_box) {
    // x = lower + z span; values times the length scale; d/dz = scale * d/dx * span.
    Points2d v(3, 2);
    v << 0.0, -0.02, 0.0, 0.0, 0.01, 0.03;
    auto path = std::make_shared<Polyline>(v);
    const int n = 2;
    const ArcChain chain(std::vector<double>(n, 0.01), kEI);
    const StepEvaluator e(chain, path, 0.8, BaseMotion::Rail);
    const Eigen::VectorXd s = samples(0.02, 20);
    StepState st{Eigen::Vector2d(0.3, -0.2), 0.021, path->pose(0.021)};
    Eigen::VectorXd lower(3), span(3);
    lower << -1.0, -1.0, 0.0;
    span << 2.0, 2.0, 4e-3;
    LocalOptions o;
    o.length_scale = 100.0;
    o.tip_limit = 0.1;
    o.body_limit = 0.2;
    o.margin = 1e-6;
    StepLocalProblem lp([&](const Eigen::VectorXd& a, StepJacobian& out) { step_jacobian(e, st, 0.03, s, a, out); },
                        lower, span,
                        o, s.size());
    const double z[3] = {0.6, 0.4, 0.3};
    Eigen::VectorXd x(3);
    for (int i = 0; i < 3; ++i) x[i] = lower[i] + z[i] * span[i];
    const StepJacobian r = step_jacobian(e, st, 0.03, s, x);
    double grad[3];
    CHECK_CLOSE(lp.objective(z, grad), 100.0 * r.objective, 1e-14);
    for (int i = 0; i < 3; ++i) CHECK_CLOSE(grad[i], 100.0 * r.objective_grad[i] * span[i], 1e-14);
    lp.set_active({5, 19});
    CHECK(lp.n_pieces() == 3);
    double c[3], jc[9];
    lp.pieces(z, c, jc);
    CHECK_CLOSE(c[0], 100.0 * r.tip_distance - 0.1 + 1e-6, 1e-14);
    CHECK_CLOSE(c[2], 100.0 * r.body[19] - 0.2 + 1e-6, 1e-14);
    for (int i = 0; i < 3; ++i) CHECK_CLOSE(jc[3 + i], 100.0 * r.body_jac(5, i) * span[i], 1e-14);
    CHECK(lp.evaluations() == 1);  // objective and pieces at one point: one evaluation
    CHECK(lp.has_best());
    CHECK_CLOSE(lp.best_constraints()[1], 100.0 * r.body_max - 0.2, 1e-14);
}

TEST_MAIN()
