// The batch evaluator against a direct, unoptimised computation in this file:
// shape points from ArcChain::points (checked against closed forms in
// test_arc_chain) and brute-force distances over every prefix segment.
#include <limits>
#include <memory>
#include <random>

#include "catsim/step_evaluator.hpp"
#include "check.hpp"

using namespace catsim;

namespace {
double brute(const Points2d& v, const Vec2& p, double s_max) {
    double best = std::numeric_limits<double>::infinity(), acc = 0.0;
    for (Eigen::Index i = 0; i + 1 < v.rows(); ++i) {
        const Vec2 a = v.row(i).transpose(), b = v.row(i + 1).transpose();
        const double len = (b - a).norm();
        const double usable = std::clamp(s_max - acc, 0.0, len);
        const Vec2 dir = (b - a) / len;
        const double t = std::clamp((p - a).dot(dir), 0.0, usable);
        best = std::min(best, (p - (a + t * dir)).norm());
        acc += len;
        if (acc >= s_max) break;
    }
    return best;
}

struct Fixture {
    Points2d v;
    std::shared_ptr<Polyline> path;
    ArcChain chain;
};

Fixture make(int n_act) {
    // Access segment (0.02 m) then an L-shaped path.
    Points2d v(4, 2);
    v << 0, -0.02, 0, 0, 0, 0.03, 0.02, 0.05;
    const double EI = 1e8 * 3.14159265358979 * std::pow(0.004, 4) / 4;
    return {v, std::make_shared<Polyline>(v), ArcChain(std::vector<double>(n_act, 0.02 / n_act), EI)};
}
}  // namespace

TEST(batch_matches_direct_computation) {
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> dm(-3.0, 3.0), dd(0.0005, 0.004), uni(0.0, 1.0);
    for (int n = 1; n <= 4; ++n) {
        Fixture f = make(n);
        for (const BaseMotion motion : {BaseMotion::Rail, BaseMotion::Straight}) {
            StepEvaluator ev(f.chain, f.path, 0.7, motion);
            StepState st{Eigen::VectorXd::Constant(n, 0.5), 0.004, {}};
            st.base = {f.path->point(st.depth), f.path->heading(st.depth)};
            const double target = 0.028;
            for (const bool grid : {true, false}) {
                const int S = 37;
                Eigen::VectorXd samples(S);
                for (int j = 0; j < S; ++j)
                    samples[j] = grid ? (j + 0.5) * f.chain.length() / S : f.chain.length() * (1.0 - uni(rng));
                RowMatrixXd U(25, n + 1);
                for (int k = 0; k < U.rows(); ++k) {
                    for (int i = 0; i < n; ++i) U(k, i) = dm(rng);
                    U(k, n) = dd(rng);
                }
                const StepEvaluation r = ev.evaluate(st, target, samples, U);
                const StepEvaluation r2 = ev.evaluate(st, target, samples, U, 2);
                for (int k = 0; k < U.rows(); ++k) {
                    Eigen::VectorXd M = st.moments + U.row(k).head(n).transpose();
                    const Pose base = advance_base(*f.path, st, U(k, n), target, motion);
                    const Points2d pts = f.chain.points(M.data(), samples, base);
                    double sum = 0, mx = 0;
                    for (int j = 0; j < S; ++j) {
                        const double d = brute(f.v, pts.row(j).transpose(), target);
                        sum += d;
                        mx = std::max(mx, d);
                    }
                    const Pose tip = f.chain.tip(M.data(), base);
                    const double dtip = (tip.point - f.path->point(target)).norm();
                    CHECK_NEAR(r.tip_distance[k], dtip, 1e-14);
                    CHECK_NEAR(r.body_mean[k], sum / S, 1e-13);
                    CHECK_NEAR(r.body_max[k], mx, 1e-13);
                    CHECK_NEAR(r.objective[k], dtip + 0.7 * sum / S, 1e-13);
                    // Threads split the batch; results are bit-identical.
                    CHECK(r2.objective[k] == r.objective[k] && r2.body_max[k] == r.body_max[k]);
                }
            }
        }
    }
}

TEST(action_bounds_follow_section_3) {
    Eigen::VectorXd M(3);
    M << 0.5, -7.0, 2.0;
    const ActionBounds b = action_bounds(M, 0.002, 5.0, std::numeric_limits<double>::infinity());
    CHECK_NEAR(b.lower[0], -5.0, 0);
    CHECK_NEAR(b.upper[0], 5.0, 0);
    CHECK_NEAR(b.lower[1], -7.0, 0);  // may release a large moment in one step
    CHECK_NEAR(b.upper[1], 7.0, 0);
    CHECK_NEAR(b.lower[3], 0.001, 1e-18);
    CHECK_NEAR(b.upper[3], 0.004, 1e-18);
    // An absolute limit of 6 N m intersects: M_1 + dM in [-6, 6].
    const ActionBounds c = action_bounds(M, 0.002, 5.0, 6.0);
    CHECK_NEAR(c.lower[0], -5.0, 0);
    CHECK_NEAR(c.upper[0], 5.0, 0);
    CHECK_NEAR(c.lower[2], -5.0, 0);  // max(-5, -6 - 2)
    CHECK_NEAR(c.upper[2], 4.0, 0);   // min(5, 6 - 2)
    CHECK_NEAR(c.lower[1], 1.0, 0);   // M_1 = -7 is past the limit: max(-7, -6 + 7)
    CHECK_NEAR(c.upper[1], 7.0, 0);   // min(7, 6 + 7)
}

TEST_MAIN()
