// Polyline queries against brute force over every segment.
#include <limits>
#include <random>

#include "catsim/centerline.hpp"
#include "check.hpp"

using catsim::Points2d;
using catsim::Polyline;
using catsim::Vec2;

namespace {
// Brute force: distance to every segment of the prefix [0, s_max], clipping the last one.
double brute_distance(const Points2d& v, const Vec2& p, double s_max) {
    double best = std::numeric_limits<double>::infinity();
    double acc = 0.0;
    s_max = std::max(0.0, s_max);
    for (Eigen::Index i = 0; i + 1 < v.rows(); ++i) {
        const Vec2 a = v.row(i).transpose(), b = v.row(i + 1).transpose();
        const double len = (b - a).norm();
        const double usable = std::min(len, s_max - acc);
        if (usable < 0) break;
        const Vec2 end = a + (b - a) * (usable / len);
        const Vec2 ab = end - a;
        const double t = ab.squaredNorm() > 0 ? std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0) : 0.0;
        best = std::min(best, (p - (a + t * ab)).norm());
        acc += len;
        if (acc >= s_max) break;
    }
    return best;
}

Points2d random_walk(std::mt19937_64& rng, int n) {
    std::normal_distribution<double> g(0.0, 1.0);
    Points2d v(n, 2);
    v.row(0) << 0, 0;
    double heading = 0;
    for (int i = 1; i < n; ++i) {
        heading += 0.8 * g(rng);
        const double step = 0.1 + 0.05 * std::abs(g(rng));
        v.row(i) << v(i - 1, 0) + step * std::cos(heading), v(i - 1, 1) + step * std::sin(heading);
    }
    return v;
}
}  // namespace

TEST(distance_matches_brute_force_on_random_polylines) {
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> u(-3.0, 3.0);
    for (int n : {2, 3, 7, 40, 500}) {
        const Points2d v = random_walk(rng, n);
        Polyline path(v);
        for (int q = 0; q < 300; ++q) {
            const Vec2 p(u(rng), u(rng));
            // Prefixes before the start, mid-segment, at vertices and beyond the end.
            const double s_max = (q % 5 == 0) ? path.arc_lengths()[q % n] : u(rng) * path.length() / 2 + path.length() / 2;
            Eigen::Index hint = q % 3 == 0 ? -1 : (q * 7) % (n - 1);
            const double d = path.distance(p, s_max, &hint);
            CHECK_NEAR(d, brute_distance(v, p, std::min(s_max, path.length())), 1e-12);
        }
    }
}

TEST(curl_back_prefix_excludes_later_segments) {
    // A hairpin: up, across, down. A point next to the descending leg is far
    // from the prefix that stops before the hairpin.
    Points2d v(4, 2);
    v << 0, 0, 0, 1, 0.1, 1, 0.1, 0;
    Polyline path(v);
    const Vec2 p(0.2, 0.5);
    CHECK_NEAR(path.distance(p, 1.0), 0.2, 1e-15);            // only the first leg
    CHECK_NEAR(path.distance(p, path.length()), 0.1, 1e-15);  // the whole hairpin
    CHECK_NEAR(path.distance(p, 1.05), brute_distance(v, p, 1.05), 1e-15);
    // Behind the start: distance to the first vertex.
    CHECK_NEAR(path.distance(Vec2(0.0, -0.3), 0.5), 0.3, 1e-15);
}

TEST(point_and_tangent_at_arc_length) {
    Points2d v(3, 2);
    v << 0, 0, 3, 4, 3, 10;  // segment lengths 5 and 6
    Polyline path(v);
    CHECK_NEAR(path.length(), 11.0, 1e-14);
    CHECK_NEAR(path.point(2.5).x(), 1.5, 1e-14);
    CHECK_NEAR(path.point(2.5).y(), 2.0, 1e-14);
    CHECK_NEAR(path.point(8.0).y(), 7.0, 1e-14);
    CHECK_NEAR(path.tangent(1.0).x(), 0.6, 1e-15);
    CHECK_NEAR(path.tangent(6.0).y(), 1.0, 1e-15);
    // Vertex at s = 5 belongs to the earlier segment.
    CHECK_NEAR(path.tangent(5.0).x(), 0.6, 1e-15);
    // Extension beyond both ends along the end segments.
    CHECK_NEAR(path.point(-5.0).x(), -3.0, 1e-14);
    CHECK_NEAR(path.point(12.0).y(), 11.0, 1e-14);
}

TEST(dense_polyline_builds_a_hierarchy) {
    std::mt19937_64 rng(3);
    Points2d v = random_walk(rng, 10000);
    Polyline path(v);
    CHECK(path.n_nodes() > 1000);
    std::uniform_real_distribution<double> u(-5.0, 5.0);
    for (int q = 0; q < 200; ++q) {
        const Vec2 p(u(rng), u(rng));
        const double s_max = path.length() * (q + 1) / 200.0;
        CHECK_NEAR(path.distance(p, s_max), brute_distance(v, p, s_max), 1e-12);
    }
}

TEST(batch_scan_equals_hierarchy_bit_for_bit) {
    // Short prefixes take the vectorised scan, long ones the hierarchy; both
    // must give the very same numbers (shared-prefix tracking relies on it).
    std::mt19937_64 rng(17);
    std::uniform_real_distribution<double> u(-2.0, 2.0);
    for (int n : {3, 10, static_cast<int>(Polyline::kScanSegments) + 2, 60}) {
        const Points2d v = random_walk(rng, n);
        Polyline path(v);
        std::vector<double> xs(200), ys(200), out(200);
        for (int j = 0; j < 200; ++j) {
            xs[j] = u(rng);
            ys[j] = u(rng);
        }
        for (double frac : {0.1, 0.5, 1.0}) {
            const double s_max = frac * path.length();
            path.distances(xs.data(), ys.data(), 200, s_max, out.data());
            for (int j = 0; j < 200; ++j) {
                CHECK(out[j] == path.distance(Vec2(xs[j], ys[j]), s_max));
                CHECK_NEAR(out[j], brute_distance(v, Vec2(xs[j], ys[j]), s_max), 1e-12);
            }
        }
    }
}

TEST(rejects_degenerate_polylines) {
    Points2d one(1, 2);
    one << 0, 0;
    CHECK_THROWS(Polyline{one});
    Points2d dup(3, 2);
    dup << 0, 0, 0, 0, 1, 1;
    CHECK_THROWS(Polyline{dup});
    Points2d bad(2, 2);
    bad << 0, 0, std::nan(""), 1;
    CHECK_THROWS(Polyline{bad});
}

TEST_MAIN()
