// Arc chain against closed forms: the paper's (P 3)-(P 5) in the EI/M form,
// rotated and moved by (P 10)-(P 11), written out independently here.
#include <cmath>
#include <random>

#include "catsim/arc_chain.hpp"
#include "check.hpp"

using catsim::ArcChain;
using catsim::Pose;
using catsim::Vec2;

namespace {
constexpr double kPi = 3.14159265358979323846;
// EI of a solid round rod, r in m.
double ei(double r, double E) { return E * kPi * std::pow(r, 4) / 4.0; }

// (P 3)-(P 5) in the paper's frame (section start at the origin, heading +y):
// x = (EI/M)(1 - cos(Ms/EI)), y = (EI/M) sin(Ms/EI). method.md counts curvature
// positive counter-clockwise, which turns a +y heading towards -x: hence -x.
Vec2 paper_local(double M, double EI, double s) {
    const double rho = EI / M;
    return {-rho * (1.0 - std::cos(s / rho)), rho * std::sin(s / rho)};
}
// (P 10)-(P 11): rotate the paper's +y frame to heading theta and translate.
Vec2 to_world(const Vec2& local, const Vec2& origin, double theta) {
    const double a = theta - kPi / 2.0;
    return {origin.x() + std::cos(a) * local.x() - std::sin(a) * local.y(),
            origin.y() + std::sin(a) * local.x() + std::cos(a) * local.y()};
}
}  // namespace

TEST(one_actuator_tip_matches_closed_form) {
    const double EI = ei(0.004, 1e8), l = 0.02;
    ArcChain chain({l}, EI);
    for (double M : {-5.0, -1.0, -0.01, 0.3, 2.0, 5.0, 9.0}) {
        for (double theta : {kPi / 2, 0.3, -2.0}) {
            const Vec2 origin(0.01, -0.03);
            const Pose tip = chain.tip(&M, {origin, theta});
            const Vec2 expected = to_world(paper_local(M, EI, l), origin, theta);
            CHECK_CLOSE(tip.point.x(), expected.x(), 1e-12);
            CHECK_CLOSE(tip.point.y(), expected.y(), 1e-12);
            CHECK_CLOSE(tip.heading, theta + M * l / EI, 1e-13);
        }
    }
}

TEST(n_actuators_match_chained_closed_form) {
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> mom(-8.0, 8.0), len(0.002, 0.01);
    const double EI = ei(0.004, 1e8);
    for (int trial = 0; trial < 50; ++trial) {
        const int n = 1 + trial % 5;
        std::vector<double> lengths(n), M(n);
        for (int i = 0; i < n; ++i) {
            lengths[i] = len(rng);
            M[i] = mom(rng);
        }
        ArcChain chain(lengths, EI);
        const double theta0 = 0.7 * trial;
        Vec2 origin(0.001 * trial, -0.002);
        // Sample every section at a few interior points and its end.
        Vec2 start = origin;
        double heading = theta0;
        std::vector<double> s;
        std::vector<Vec2> expected;
        double acc = 0.0;
        for (int i = 0; i < n; ++i) {
            for (double f : {0.25, 0.5, 1.0}) {
                s.push_back(acc + f * lengths[i]);
                expected.push_back(to_world(paper_local(M[i], EI, f * lengths[i]), start, heading));
            }
            start = to_world(paper_local(M[i], EI, lengths[i]), start, heading);
            heading += M[i] * lengths[i] / EI;
            acc += lengths[i];
        }
        const catsim::Points2d pts =
            chain.points(M.data(), Eigen::Map<Eigen::VectorXd>(s.data(), static_cast<Eigen::Index>(s.size())),
                         {origin, theta0});
        for (std::size_t j = 0; j < s.size(); ++j) {
            // Relative to the catheter length: points near the origin have tiny coordinates.
            CHECK_NEAR(pts(static_cast<Eigen::Index>(j), 0), expected[j].x(), 1e-12 * chain.length());
            CHECK_NEAR(pts(static_cast<Eigen::Index>(j), 1), expected[j].y(), 1e-12 * chain.length());
        }
        const Pose tip = chain.tip(M.data(), {origin, theta0});
        CHECK_CLOSE(tip.heading, heading, 1e-12);
    }
}

TEST(zero_moment_limit_is_straight_and_continuous) {
    const double EI = ei(0.004, 1e8), l = 0.02;
    ArcChain chain({l / 2, l / 2}, EI);
    double zero[2] = {0.0, 0.0};
    const Pose straight = chain.tip(zero, {{0.0, 0.0}, kPi / 2});
    CHECK_NEAR(straight.point.x(), 0.0, 1e-17);  // cos(pi/2) is 6e-17 in double
    CHECK_NEAR(straight.point.y(), l, 1e-18);
    for (double eps : {1e-9, -1e-9}) {
        double M[2] = {eps, eps};
        const Pose tip = chain.tip(M, {{0.0, 0.0}, kPi / 2});
        CHECK(std::isfinite(tip.point.x()) && std::isfinite(tip.point.y()));
        // Exact arc of curvature k over length l: sideways offset (1 - cos(k l))/k
        // ~ k l^2 / 2, shortening ~ k^2 l^3 / 6; the straight limit as eps -> 0.
        const double k = eps / EI;
        CHECK_CLOSE(tip.point.x(), -k * l * l / 2.0, 1e-6);
        CHECK_NEAR(tip.point.y(), l, k * k * l * l * l);
    }
}

TEST(inextensible_polyline_length) {
    const double EI = ei(0.004, 1e8);
    ArcChain chain({0.005, 0.007, 0.008}, EI);
    double M[3] = {3.0, -6.0, 4.5};
    const Eigen::Index N = 10000;
    Eigen::VectorXd s = Eigen::VectorXd::LinSpaced(N, 0.0, chain.length());
    const catsim::Points2d pts = chain.points(M, s, {{0, 0}, 0.0});
    double total = 0.0;
    for (Eigen::Index j = 1; j < N; ++j) total += (pts.row(j) - pts.row(j - 1)).norm();
    CHECK_CLOSE(total, chain.length(), 1e-6);
}

TEST(s_curve_returns_to_base_heading) {
    const double EI = ei(0.004, 1e8);
    ArcChain chain({0.01, 0.01}, EI);
    double M[2] = {4.0, -4.0};
    const Pose tip = chain.tip(M, {{0, 0}, 1.1});
    CHECK_NEAR(tip.heading, 1.1, 1e-14);
    // Point symmetry of the S: the tip is displaced sideways from the straight line.
    CHECK(std::abs(tip.point.x() - 0.02 * std::cos(1.1)) > 1e-4);
}

TEST(unit_check_value) {
    // method.md section 0: r = 0.4 cm, E = 1e8 Pa: EI = 0.020106 N m^2, kappa(5 N m) = 248.7 1/m.
    const double EI = ei(0.004, 1e8);
    CHECK_CLOSE(EI, 0.020106, 1e-4);
    ArcChain chain({0.02}, EI);
    double M = 5.0;
    const Pose tip = chain.tip(&M, {{0, 0}, 0.0});
    CHECK_CLOSE(tip.heading / 0.02, 248.7, 2e-4);
}

TEST(rejects_bad_sections) {
    CHECK_THROWS(ArcChain({}, 1.0));
    CHECK_THROWS(ArcChain({0.01, -0.01}, 1.0));
    CHECK_THROWS(ArcChain({0.01, std::nan("")}, 1.0));
    CHECK_THROWS(ArcChain({0.01}, 0.0));
}

TEST_MAIN()
