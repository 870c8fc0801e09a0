// Lumen clearance (method.md section 8): per-vertex radii on Polyline and
// Polyline3, and the evaluators' wall excess w = max_j (b_j + c - rho(s*_j)),
// against closed forms written here: a straight catheter parallel to a
// straight tube whose radius tapers linearly, offset from the axis by delta.
// Every body sample j at x_j then has its foot at s*_j = x_j and b_j = delta,
// so w = delta + c - rho0 + a * max_j x_j.
#include <memory>
#include <stdexcept>

#include "catsim/step_evaluator.hpp"
#include "catsim/step_evaluator3.hpp"
#include "check.hpp"

using namespace catsim;

namespace {
constexpr int kSegments = 20;  // > kScanSegments: the dense (certified) path
constexpr double kLength = 0.1, kRho0 = 0.005, kTaper = 0.02;  // rho(s) = rho0 - a s
constexpr double kOffset = 0.001;  // catheter radius + margin
constexpr double kBase = 0.04, kPush = 0.01, kTarget = 0.09, kCatheter = 0.03;
constexpr int kSamples = 10;

Eigen::VectorXd taper_radii() {
    Eigen::VectorXd r(kSegments + 1);
    for (int k = 0; k <= kSegments; ++k) r[k] = kRho0 - kTaper * (kLength * k / kSegments);
    return r;
}

Eigen::VectorXd samples() {
    Eigen::VectorXd s(kSamples);
    for (int j = 0; j < kSamples; ++j) s[j] = (j + 0.5) * kCatheter / kSamples;
    return s;
}

// The hand calculation: the last sample is the widest excess (rho decreases along x).
double expected_wall(double delta) {
    const double x_max = kBase + kPush + (kSamples - 0.5) * kCatheter / kSamples;
    return delta + kOffset - (kRho0 - kTaper * x_max);
}

ArcChain straight_chain() { return ArcChain({kCatheter}, 1e-3); }

StepEvaluation planar(double delta, bool wall) {
    Points2d v(kSegments + 1, 2);
    for (int k = 0; k <= kSegments; ++k) v.row(k) << kLength * k / kSegments, 0.0;
    auto path = std::make_shared<Polyline>(v);
    path->set_radii(taper_radii());
    StepEvaluator ev(straight_chain(), path, 1.0, BaseMotion::Straight);
    if (wall) ev.set_wall_offset(kOffset);
    StepState st{Eigen::VectorXd::Zero(1), kBase, {Vec2(kBase, delta), 0.0}};
    RowMatrixXd u(1, 2);
    u << 0.0, kPush;
    return ev.evaluate(st, kTarget, samples(), u);
}

StepEvaluation spatial(double delta, int axis, bool wall) {
    Points3d v(kSegments + 1, 3);
    for (int k = 0; k <= kSegments; ++k) v.row(k) << kLength * k / kSegments, 0.0, 0.0;
    auto path = std::make_shared<Polyline3>(v);
    path->set_radii(taper_radii());
    StepEvaluator3 ev(straight_chain(), path, 1.0, BaseMotion::Straight, false);
    if (wall) ev.set_wall_offset(kOffset);
    StepState3 st{Eigen::VectorXd::Zero(1), kBase, 0.0, {Vec3(kBase, 0.0, 0.0), path->frame(kBase)}};
    st.base.point[axis] = delta;
    RowMatrixXd u(1, 2);
    u << 0.0, kPush;
    return ev.evaluate(st, kTarget, samples(), u);
}
}  // namespace

TEST(radius_is_linear_in_arc_length_and_exact_at_vertices) {
    Points2d v(3, 2);
    v << 0, 0, 0.03, 0, 0.03, 0.04;  // segments of 0.03 and 0.04
    Polyline p(v);
    CHECK(!p.has_radii());
    Eigen::VectorXd r(3);
    r << 0.004, 0.001, 0.001;
    p.set_radii(r);
    CHECK(p.radius(0.0) == 0.004);
    CHECK(p.radius(0.03) == 0.001);
    CHECK(p.radius(0.05) == 0.001);
    CHECK_CLOSE(p.radius(0.01), 0.004 - 0.003 / 3.0, 1e-15);
    CHECK(p.radius(-1.0) == 0.004);  // clamped
    CHECK(p.radius(1.0) == 0.001);
    Eigen::VectorXd bad(3);
    bad << 0.001, -0.001, 0.001;
    CHECK_THROWS(p.set_radii(bad));
    CHECK_THROWS(p.set_radii(Eigen::VectorXd::Constant(2, 0.001)));
    Points3d v3(3, 3);
    v3 << 0, 0, 0, 0.03, 0, 0, 0.03, 0, 0.04;
    Polyline3 p3(v3);
    p3.set_radii(r);
    CHECK_CLOSE(p3.radius(0.05), 0.001, 0);
    CHECK_CLOSE(p3.radius(0.01), 0.004 - 0.003 / 3.0, 1e-15);
}

TEST(wall_offset_needs_radii_and_a_valid_value) {
    Points2d v(2, 2);
    v << 0, 0, 0.1, 0;
    StepEvaluator ev(straight_chain(), std::make_shared<Polyline>(v), 1.0, BaseMotion::Rail);
    CHECK_THROWS(ev.set_wall_offset(0.001));
    CHECK(!ev.has_wall());
}

TEST(planar_wall_excess_matches_the_taper_by_hand) {
    for (const double delta : {0.0, 0.001, 0.002, 0.0025}) {
        const StepEvaluation r = planar(delta, true);
        CHECK(r.wall_excess.size() == 1);
        CHECK_NEAR(r.wall_excess[0], expected_wall(delta), 1e-15);
        CHECK_NEAR(r.body_max[0], delta, 1e-18);
    }
    // The sign flips where the hand calculation says: delta* = rho0 - c - a x_max.
    const double star = -expected_wall(0.0);
    CHECK(planar(star - 1e-9, true).wall_excess[0] < 0.0);
    CHECK(planar(star + 1e-9, true).wall_excess[0] > 0.0);
}

TEST(distances_are_unchanged_by_the_wall_term) {
    const StepEvaluation a = planar(0.0013, false), b = planar(0.0013, true);
    CHECK(a.wall_excess.size() == 0);
    CHECK(a.objective[0] == b.objective[0]);
    CHECK(a.body_mean[0] == b.body_mean[0]);
    CHECK(a.body_max[0] == b.body_max[0]);
    CHECK(a.tip_distance[0] == b.tip_distance[0]);
}

TEST(spatial_wall_excess_matches_the_taper_by_hand) {
    for (const int axis : {1, 2}) {  // offset in the path's plane (planar fast path) and out of it
        for (const double delta : {0.0, 0.001, 0.0025}) {
            const StepEvaluation r = spatial(delta, axis, true);
            CHECK_NEAR(r.wall_excess[0], expected_wall(delta), 1e-15);
        }
        const StepEvaluation a = spatial(0.0013, axis, false), b = spatial(0.0013, axis, true);
        CHECK(a.wall_excess.size() == 0);
        CHECK(a.body_max[0] == b.body_max[0]);
        CHECK(a.objective[0] == b.objective[0]);
    }
}

TEST_MAIN()
