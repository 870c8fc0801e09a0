// The 3D core (method.md section 7) against closed forms and hand
// calculations written here, and against the planar core it specialises to.
#include <cmath>
#include <limits>
#include <memory>
#include <random>

#include <Eigen/Geometry>

#include "catsim/arc_chain.hpp"
#include "catsim/centerline3.hpp"
#include "catsim/step_evaluator.hpp"
#include "catsim/step_evaluator3.hpp"
#include "check.hpp"

using namespace catsim;

namespace {
constexpr double kPi = 3.14159265358979323846;
const double kEI = 1e8 * kPi * std::pow(0.004, 4) / 4.0;

Mat3 random_rotation(std::mt19937_64& rng) {
    std::normal_distribution<double> g;
    Eigen::Quaterniond q(g(rng), g(rng), g(rng), g(rng));
    return q.normalized().toRotationMatrix();
}

// Rotation about unit axis u by angle a (Rodrigues), written out.
Mat3 axis_angle(const Vec3& u, double a) { return Eigen::AngleAxisd(a, u.normalized()).toRotationMatrix(); }

double brute3(const Points3d& v, const Vec3& p, double s_max) {
    double best = std::numeric_limits<double>::infinity(), acc = 0.0;
    for (Eigen::Index i = 0; i + 1 < v.rows(); ++i) {
        const Vec3 a = v.row(i).transpose(), b = v.row(i + 1).transpose();
        const double len = (b - a).norm();
        const double usable = std::clamp(s_max - acc, 0.0, len);
        const Vec3 dir = (b - a) / len;
        const double t = std::clamp((p - a).dot(dir), 0.0, usable);
        best = std::min(best, (p - (a + t * dir)).norm());
        acc += len;
        if (acc >= s_max) break;
    }
    return best;
}
}  // namespace

TEST(one_section_bends_on_a_circle_in_the_t_b_plane) {
    std::mt19937_64 rng(3);
    const double l = 0.02;
    for (double psi : {0.0, 0.4, kPi / 2, 2.5, -1.2}) {
        ArcChain chain({l}, kEI, {psi});
        for (double M : {-5.0, -0.2, 0.7, 4.0}) {
            const Pose3 base{Vec3(0.01, -0.02, 0.03), random_rotation(rng)};
            const Pose3 tip = chain.tip3(&M, base);
            const Vec3 t = base.frame.col(2);
            const Vec3 b = std::cos(psi) * base.frame.col(0) + std::sin(psi) * base.frame.col(1);
            const double rho = kEI / M, phi = l / rho;
            const Vec3 expected = base.point + rho * std::sin(phi) * t + rho * (1.0 - std::cos(phi)) * b;
            for (int c = 0; c < 3; ++c) CHECK_CLOSE(tip.point[c], expected[c], 1e-12);
            const Vec3 t_tip = std::cos(phi) * t + std::sin(phi) * b;
            CHECK((tip.frame.col(2) - t_tip).norm() < 1e-13);
            CHECK((tip.frame.transpose() * tip.frame - Mat3::Identity()).norm() < 1e-13);
        }
        const double zero = 0.0;
        const Pose3 base{Vec3(0.01, -0.02, 0.03), random_rotation(rng)};
        const Pose3 straight = chain.tip3(&zero, base);
        const Vec3 expected = base.point + l * base.frame.col(2);
        CHECK(straight.point == expected);
        // The frame is exact for psi = 0; otherwise e1, e2 go through b and a.
        CHECK(psi == 0.0 ? straight.frame == base.frame : (straight.frame - base.frame).norm() < 1e-15);
    }
}

TEST(two_sections_at_zero_and_ninety_degrees_by_hand) {
    // Base at the origin, frame identity (e1 = x, e2 = y, t = z); both sections
    // turn by a quarter circle of radius rho = 2 l / pi. Section 1 (psi = 0)
    // bends towards x: it ends at (rho, 0, rho) with t = x, e1 = -z, e2 = y.
    // Section 2 (psi = 90 deg) bends towards e2 = y: it ends at
    // (rho, 0, rho) + rho x + rho y = (2 rho, rho, rho), with t = y.
    const double l = 0.01, M = kEI * (kPi / 2) / l, rho = 2 * l / kPi;
    ArcChain chain({l, l}, kEI, {0.0, kPi / 2});
    const double moments[2] = {M, M};
    const Pose3 tip = chain.tip3(moments, Pose3{});
    CHECK_CLOSE(tip.point.x(), 2 * rho, 1e-12);
    CHECK_CLOSE(tip.point.y(), rho, 1e-12);
    CHECK_CLOSE(tip.point.z(), rho, 1e-12);
    CHECK((tip.frame.col(2) - Vec3(0, 1, 0)).norm() < 1e-12);
}

TEST(base_roll_rotates_the_shape_rigidly_about_the_tangent) {
    std::mt19937_64 rng(5);
    ArcChain chain({0.007, 0.006, 0.007}, kEI, {0.0, 0.0, 0.0});
    const double moments[3] = {2.0, -3.0, 1.5};
    Eigen::VectorXd s = Eigen::VectorXd::LinSpaced(21, 0.0, 0.02);
    for (double alpha : {0.3, -1.0, 2.8}) {
        const Pose3 base{Vec3(0.001, 0.002, -0.003), random_rotation(rng)};
        const Points3d flat = chain.points3(moments, s, base);
        const Points3d turned = chain.points3(moments, s, {base.point, rolled(base.frame, alpha)});
        const Mat3 rot = axis_angle(base.frame.col(2), alpha);
        for (Eigen::Index j = 0; j < s.size(); ++j) {
            const Vec3 expected = base.point + rot * (flat.row(j).transpose() - base.point);
            CHECK((turned.row(j).transpose() - expected).norm() < 1e-15);
        }
    }
}

TEST(planar_embedding_equals_the_planar_chain) {
    std::mt19937_64 rng(9);
    std::uniform_real_distribution<double> u(-6.0, 6.0);
    for (int trial = 0; trial < 40; ++trial) {
        const int n = 1 + trial % 4;
        std::vector<double> lengths(static_cast<std::size_t>(n), 0.02 / n), M(static_cast<std::size_t>(n));
        for (auto& m : M) m = u(rng);
        ArcChain chain(lengths, kEI);
        const double heading = u(rng);
        const Vec2 p0(u(rng) * 1e-3, u(rng) * 1e-3);
        Eigen::VectorXd s = Eigen::VectorXd::LinSpaced(33, 0.0, 0.02);
        const Points2d flat = chain.points(M.data(), s, {p0, heading});
        const Points3d three = chain.points3(M.data(), s, {Vec3(p0.x(), p0.y(), 0.0), planar_frame(heading)});
        for (Eigen::Index j = 0; j < s.size(); ++j) {
            CHECK_CLOSE(three(j, 0), flat(j, 0), 1e-12);
            CHECK_CLOSE(three(j, 1), flat(j, 1), 1e-12);
            CHECK(three(j, 2) == 0.0);
        }
        const Pose tip = chain.tip(M.data(), {p0, heading});
        const Pose3 tip3 = chain.tip3(M.data(), {Vec3(p0.x(), p0.y(), 0.0), planar_frame(heading)});
        CHECK((tip3.frame - planar_frame(tip.heading)).norm() < 1e-12);
    }
}

TEST(polyline3_frames_reversal_and_zero_length) {
    // A planar path in z = 0: e2 = (0, 0, 1) on every segment.
    Points3d v(5, 3);
    v << 0, 0, 0, 0.01, 0, 0, 0.02, 0.01, 0, 0.02, 0.03, 0, -0.01, 0.02, 0;
    const Polyline3 p(v);
    CHECK(p.is_planar_z());
    for (Eigen::Index k = 0; k < p.n_segments(); ++k) {
        CHECK((p.segment_frame(k).col(1) - Vec3::UnitZ()).norm() < 1e-15);
        CHECK((p.segment_frame(k).col(2) - p.tangent(p.arc_lengths()[k] + 1e-6)).norm() < 1e-15);
    }
    Points3d rev(3, 3);
    rev << 0, 0, 0, 0.01, 0, 0, 0.005, 0, 0;
    bool threw = false;
    try {
        Polyline3 bad(rev);
    } catch (const std::invalid_argument& e) {
        threw = std::string(e.what()).find("vertex 1") != std::string::npos;
    }
    CHECK(threw);
    Points3d dup(3, 3);
    dup << 0, 0, 0, 0.01, 0, 0, 0.01, 0, 0;
    threw = false;
    try {
        Polyline3 bad(dup);
    } catch (const std::invalid_argument& e) {
        threw = std::string(e.what()).find("vertices 1 and 2") != std::string::npos;
    }
    CHECK(threw);
}

TEST(polyline3_distances_match_brute_force) {
    std::mt19937_64 rng(11);
    std::normal_distribution<double> g(0.0, 1.0);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (int size : {6, 40, 2000}) {
        Points3d v(size, 3);
        Vec3 p = Vec3::Zero(), dir(0, 0, 1);
        for (int i = 0; i < size; ++i) {
            v.row(i) = p.transpose();
            dir = (dir + 0.4 * Vec3(g(rng), g(rng), g(rng))).normalized();
            p += (0.001 + 0.001 * u(rng)) * dir;
        }
        const Polyline3 path(v);
        const double L = path.length();
        for (int q = 0; q < 200; ++q) {
            const double s_max = L * u(rng);
            const Vec3 x = path.point(L * u(rng)) + 0.003 * Vec3(g(rng), g(rng), g(rng));
            const double expected = brute3(v, x, s_max);
            CHECK(path.nearest(x, s_max).distance == expected || check::close(path.nearest(x, s_max).distance, expected, 1e-12));
            double out;
            path.distances(&x.x(), &x.y(), &x.z(), 1, s_max, &out);
            CHECK(out == path.nearest(x, s_max).distance);
        }
    }
}

TEST(polyline3_tube_certificate_matches_the_hierarchy) {
    // A dense helix (smooth, every segment turning): most points near the path
    // are certified, and every certified distance is the hierarchy's, to the bit.
    const int n = 6000;
    Points3d v(n, 3);
    for (int i = 0; i < n; ++i) {
        const double phi = 4 * kPi * i / (n - 1);
        v.row(i) << 0.02 * std::cos(phi), 0.02 * std::sin(phi), 0.01 * phi;
    }
    const Polyline3 path(v);
    std::mt19937_64 rng(17);
    std::normal_distribution<double> g(0.0, 1.0);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    int certified = 0, total = 0;
    for (int q = 0; q < 3000; ++q) {
        const double s_max = path.length() * (0.2 + 0.8 * u(rng));
        const Vec3 x = path.point(s_max * u(rng)) + 0.003 * Vec3(g(rng), g(rng), g(rng));
        Eigen::Index hint = path.nearest(x, s_max).segment;
        hint = std::max<Eigen::Index>(0, hint - 5);
        double d2;
        ++total;
        if (path.certified_distance2(x, s_max, &hint, &d2)) {
            ++certified;
            CHECK(d2 == path.nearest(x, s_max).distance2);
        }
        CHECK_CLOSE(path.nearest(x, s_max).distance, brute3(v, x, s_max), 1e-12);
    }
    CHECK(certified > total / 2);
    // The clearance of a helix segment is about a quarter of the curvature
    // radius (a^2 + c^2) / a = 0.025 m, far below the cap, and positive.
    CHECK(path.segment_clearance(n / 2) > 0.002 && path.segment_clearance(n / 2) < 0.025);
}

TEST(polyline3_back_half_clearance_on_the_outer_side_of_a_bend) {
    // A 270-degree arc of radius R = 3 cm in a tilted plane: the clearance for
    // every direction is limited by the inner side (R / 6 with the stored
    // bound); on the outer side the back half's clearance is far larger, and a
    // point there, beyond the first, is still certified with the hierarchy's value.
    std::mt19937_64 rng(23);
    const Mat3 rot = random_rotation(rng);
    const double R = 0.03;
    const int n = 4000;
    Points3d v(n, 3);
    for (int i = 0; i < n; ++i) {
        const double phi = 1.5 * kPi * i / (n - 1);
        v.row(i) = (rot * Vec3(R * std::cos(phi), R * std::sin(phi), 0.0)).transpose();
    }
    const Polyline3 path(v);
    const Eigen::Index k = n / 2;
    const double all = path.segment_clearance(k), back = path.segment_back_clearance(k);
    CHECK(all > 0.1 * R && all < 0.5 * R);
    CHECK(back > 2.0 * all);
    const Vec3 mid = 0.5 * (v.row(k) + v.row(k + 1)).transpose();
    const Vec3 outward = mid.normalized();  // the circle's centre is the origin
    const Vec3 p = mid + 1.5 * all * outward;
    Eigen::Index hint = k - 3;
    double d2;
    CHECK(path.certified_distance2(p, path.length(), &hint, &d2));
    CHECK(d2 == path.nearest(p, path.length()).distance2);
    CHECK_CLOSE(std::sqrt(d2), brute3(v, p, path.length()), 1e-12);
    // On the inner side at the same distance: refused (the hierarchy answers).
    const Vec3 q = mid - 1.5 * all * outward;
    hint = k - 3;
    CHECK(!path.certified_distance2(q, path.length(), &hint, &d2));
}

TEST(evaluator3_on_planar_input_equals_the_planar_evaluator) {
    Points2d v2(5, 2);
    v2 << 0, -0.02, 0, 0, 0, 0.03, 0.02, 0.05, 0.015, 0.08;
    Points3d v3(5, 3);
    v3.leftCols<2>() = v2;
    v3.col(2).setZero();
    std::mt19937_64 rng(13);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    for (int n = 1; n <= 3; ++n) {
        ArcChain chain(std::vector<double>(static_cast<std::size_t>(n), 0.02 / n), kEI);
        StepEvaluator e2(chain, std::make_shared<Polyline>(v2), 1.0, BaseMotion::Rail);
        StepEvaluator3 e3(chain, std::make_shared<Polyline3>(v3), 1.0, BaseMotion::Rail, false);
        StepState st2{Eigen::VectorXd::Constant(n, 0.5), 0.01, {Vec2(0, -0.01), kPi / 2}};
        StepState3 st3{st2.moments, 0.01, 0.0, {Vec3(0, -0.01, 0), planar_frame(kPi / 2)}};
        RowMatrixXd acts(64, n + 1);
        for (Eigen::Index k = 0; k < acts.rows(); ++k) {
            for (int i = 0; i < n; ++i) acts(k, i) = 3.0 * u(rng);
            acts(k, n) = 0.002 * (1.5 + u(rng));
        }
        Eigen::VectorXd samples = Eigen::VectorXd::LinSpaced(100, 0.0002, 0.02);
        const StepEvaluation a = e2.evaluate(st2, 0.035, samples, acts);
        const StepEvaluation b = e3.evaluate(st3, 0.035, samples, acts);
        for (Eigen::Index k = 0; k < acts.rows(); ++k) {
            CHECK_CLOSE(b.objective[k], a.objective[k], 1e-12);
            CHECK_CLOSE(b.tip_distance[k], a.tip_distance[k], 1e-12);
            CHECK_CLOSE(b.body_mean[k], a.body_mean[k], 1e-12);
            CHECK_CLOSE(b.body_max[k], a.body_max[k], 1e-12);
        }
        // With a roll column of zeros, the same numbers again.
        StepEvaluator3 e3r(chain, std::make_shared<Polyline3>(v3), 1.0, BaseMotion::Rail, true);
        RowMatrixXd acts_r(acts.rows(), n + 2);
        acts_r.leftCols(n + 1) = acts;
        acts_r.col(n + 1).setZero();
        const StepEvaluation c = e3r.evaluate(st3, 0.035, samples, acts_r, 2);
        for (Eigen::Index k = 0; k < acts.rows(); ++k) CHECK(c.objective[k] == b.objective[k]);
    }
}

TEST_MAIN()
