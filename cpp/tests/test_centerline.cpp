// Polyline queries against brute force over every segment.
#include <algorithm>
#include <cmath>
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

namespace {
// A smooth curve of arcs (radii 1..4, both turning directions), sampled densely:
// the shape of a real vessel centerline, where the certificates should hold.
Points2d dense_arcs(int n) {
    const double radius[] = {2.0, 1.0, 4.0, 1.5};
    const double turn[] = {1.2, -2.0, 1.0, -1.5};
    const double total = 2.0 * 1.2 + 1.0 * 2.0 + 4.0 * 1.0 + 1.5 * 1.5;
    Points2d v(n, 2);
    double x = 0, y = 0, h = 0, acc = 0;
    int piece = 0;
    const double ds = total / (n - 1);
    v.row(0) << 0, 0;
    for (int i = 1; i < n; ++i) {
        while (piece < 3 && acc >= radius[piece] * std::abs(turn[piece])) {
            acc -= radius[piece] * std::abs(turn[piece]);
            ++piece;
        }
        const double kappa = (turn[piece] > 0 ? 1.0 : -1.0) / radius[piece];
        // Exact chord of the arc step.
        x += ds * std::cos(h + 0.5 * kappa * ds);
        y += ds * std::sin(h + 0.5 * kappa * ds);
        h += kappa * ds;
        acc += ds;
        v.row(i) << x, y;
    }
    return v;
}

// Points that run along the path at a random offset, like a catheter body.
void body_near(std::mt19937_64& rng, const Polyline& path, double s0, double offset, int count,
               std::vector<double>& xs, std::vector<double>& ys) {
    std::normal_distribution<double> g(0.0, 1.0);
    xs.resize(count);
    ys.resize(count);
    const double wobble = offset * g(rng);
    for (int j = 0; j < count; ++j) {
        const double s = s0 + 0.02 * j;
        const catsim::Vec2 q = path.point(s), t = path.tangent(s);
        const double off = wobble * std::sin(0.1 * j + 1.0) + 0.002 * g(rng);
        xs[j] = q.x() - off * t.y();
        ys[j] = q.y() + off * t.x();
    }
}
}  // namespace

TEST(clearances_are_about_the_radius_on_a_dense_arc) {
    // A circle of radius 2 sampled at 2000 vertices: inside, a window of one
    // neighbour each side leaves a clearance of about R / 2 (method in
    // centerline_clearance.cpp); outside, only the far side of the circle
    // limits it. Hand check: the first excluded vertex, two chords of length
    // c = 2 R sin(a / 2) from the end of a segment turning by a each, sits at
    // e = c cos a, n = c sin a, so G = c / (2 sin a) ~ R / 2.
    const int n = 2000;
    const double R = 2.0, a = 1.5 * M_PI / (n - 1);
    Points2d v(n, 2);
    for (int i = 0; i < n; ++i) v.row(i) << R * std::cos(i * a), R * std::sin(i * a);
    Polyline path(v);
    const double c = 2 * R * std::sin(a / 2);
    const double expect_inside = c / (2 * std::sin(a));
    for (int j : {100, 500, 1000, 1500}) {
        const double inside = path.segment_clearance(j, +1);  // counter-clockwise: centre on the left
        CHECK(inside <= expect_inside * (1 + 1e-9));
        CHECK(inside >= 0.75 * expect_inside);
        CHECK(path.segment_clearance(j, -1) > 0.75 * 0.5 * R);  // the far side of the 3/4 circle
        CHECK(path.vertex_clearance(j) > 0.0);
    }
}

TEST(clearances_across_a_hairpin_are_half_the_gap) {
    // Two straight legs 0.1 apart (x = 0 going up, x = 0.1 coming down), 1000
    // segments each. Hand calculation: a disk tangent to a leg on the side of
    // the other leg reaches it first straight across, at diameter 0.1, so the
    // clearance there is at most 0.05 and, with the search's pruning factor of
    // 0.9, at least 0.9 * 0.05 (both shrunk by the margin 1 - 1e-4). On the
    // outer side nothing lies in any tangent disk: the clearance is the cap, a
    // quarter of the extent hypot(0.1, 5), within the same factor.
    Points2d pin(2001, 2);
    for (int i = 0; i <= 1000; ++i) pin.row(i) << 0.0, 0.005 * i;
    for (int i = 1; i <= 1000; ++i) pin.row(1000 + i) << 0.1, 5.0 - 0.005 * i;
    Polyline path(pin);
    const double cap = std::hypot(0.1, 5.0) / 4.0;
    for (int j : {200, 500, 800, 1200, 1500, 1800}) {
        const double across = path.segment_clearance(j, -1);  // both legs have the other on their right
        CHECK(across <= 0.05);
        CHECK(across >= 0.9 * 0.05 * (1 - 1e-4));
        const double outside = path.segment_clearance(j, +1);
        CHECK(outside <= cap);
        CHECK(outside >= 0.9 * cap * (1 - 1e-4));
    }
}

TEST(clearances_are_proven_by_brute_force) {
    // What a clearance certifies, checked over every segment: a point on either
    // side of segment j, projecting inside it, no farther from it than the
    // clearance, is no nearer to any segment outside the window j - 1 .. j + 1
    // than to segment j. Paths: dense arcs, a wandering walk that comes back
    // near itself, and a hairpin.
    std::mt19937_64 rng(31);
    std::normal_distribution<double> g(0.0, 1.0);
    Points2d walk(1500, 2);
    walk.row(0) << 0, 0;
    double heading = 0;
    for (int i = 1; i < 1500; ++i) {
        heading += 0.004 + 0.02 * g(rng);
        walk.row(i) << walk(i - 1, 0) + 0.004 * std::cos(heading), walk(i - 1, 1) + 0.004 * std::sin(heading);
    }
    Points2d pin(801, 2);
    for (int i = 0; i <= 400; ++i) pin.row(i) << 0.0, 0.01 * i;
    for (int i = 1; i <= 400; ++i) pin.row(400 + i) << 0.05, 4.0 - 0.01 * i;
    const Points2d paths[] = {dense_arcs(1200), walk, pin};
    for (const Points2d& v : paths) {
        Polyline path(v);
        const Eigen::Index ns = path.n_segments();
        int checked = 0;
        for (Eigen::Index j = 0; j < ns; j += 7) {
            const Vec2 a = v.row(j).transpose(), b = v.row(j + 1).transpose();
            const Vec2 t = (b - a).normalized(), left(-t.y(), t.x());
            for (int side : {+1, -1}) {
                const double c = path.segment_clearance(j, side);
                CHECK(c >= 0.0);
                if (!(c > 0.0)) continue;
                for (double along : {0.1, 0.5, 0.9}) {
                    const Vec2 p = a + along * (b - a) + (side * 0.999 * c) * left;
                    const double own = (p - (a + along * (b - a))).norm();
                    double far = std::numeric_limits<double>::infinity();
                    for (Eigen::Index k = 0; k < ns; ++k) {
                        if (k >= j - 1 && k <= j + 1) continue;
                        const Vec2 ka = v.row(k).transpose(), kb = v.row(k + 1).transpose();
                        const double s = std::clamp((p - ka).dot(kb - ka) / (kb - ka).squaredNorm(), 0.0, 1.0);
                        far = std::min(far, (p - (ka + s * (kb - ka))).norm());
                    }
                    CHECK(far >= own * (1 - 1e-12));
                    ++checked;
                }
            }
        }
        CHECK(checked > 3 * ns / 7);
    }
}

TEST(certified_distances_equal_brute_force_and_hierarchy) {
    std::mt19937_64 rng(23);
    std::uniform_real_distribution<double> u01(0.0, 1.0);
    std::normal_distribution<double> g(0.0, 1.0);
    // A gently wandering random walk (it may cross itself).
    Points2d walk(3000, 2);
    walk.row(0) << 0, 0;
    double heading = 0;
    for (int i = 1; i < 3000; ++i) {
        heading += 0.01 * g(rng);
        walk.row(i) << walk(i - 1, 0) + 0.004 * std::cos(heading), walk(i - 1, 1) + 0.004 * std::sin(heading);
    }
    // A hairpin of two dense parallel legs 0.1 apart: the certificate must see the other leg.
    Points2d pin(2001, 2);
    for (int i = 0; i <= 1000; ++i) pin.row(i) << 0.0, 0.005 * i;
    for (int i = 1; i <= 1000; ++i) pin.row(1000 + i) << 0.1, 5.0 - 0.005 * i;
    const Points2d paths[] = {dense_arcs(10000), walk, pin};
    for (int which = 0; which < 3; ++which) {
        const Points2d& v = paths[which];
        Polyline path(v);
        int certified = 0, total = 0;
        for (int body = 0; body < 60; ++body) {
            std::vector<double> xs, ys;
            const double s0 = u01(rng) * (path.length() - 2.5);
            const double offset = body % 3 == 0 ? 0.3 : 0.05;
            body_near(rng, path, s0, offset, 100, xs, ys);
            // Some prefixes end mid-body: the samples past the end must take the hierarchy.
            const bool mid_body = body % 4 == 0;
            const double s_max = mid_body ? s0 + 1.0 : std::min(path.length(), s0 + 2.1);
            std::vector<double> out(100);
            Eigen::Index hint = -1;
            path.distances(xs.data(), ys.data(), 100, s_max, out.data(), &hint);
            Eigen::Index h = path.segment_of(s0);
            for (int j = 0; j < 100; ++j) {
                const Vec2 p(xs[j], ys[j]);
                const double want = brute_distance(v, p, s_max);
                CHECK_NEAR(out[j], want, 1e-12);
                CHECK(out[j] == path.distance(p, s_max));  // bit for bit with the hierarchy
                double d;
                const bool ok = path.certified_distance(p, s_max, &h, &d);
                if (ok) CHECK(d == out[j]);
                else h = path.nearest(p, s_max).segment;
                if (!mid_body && offset < 0.1) {
                    ++total;
                    certified += ok ? 1 : 0;
                }
            }
        }
        // Bodies close to a smooth path are all but certified: the point of the fast path.
        // (On the hairpin, points between the legs need the hierarchy.)
        if (which < 2) CHECK(certified >= 0.98 * total);
    }
}

TEST(certificates_never_hold_where_they_must_not) {
    // Random points anywhere, random hints and prefixes, on self-crossing random
    // walks: whenever the certificate claims a value it is the brute-force one.
    std::mt19937_64 rng(29);
    std::uniform_real_distribution<double> u(-3.0, 3.0);
    for (int n : {18, 200, 2000}) {
        const Points2d v = random_walk(rng, n);
        Polyline path(v);
        int claimed = 0;
        for (int q = 0; q < 4000; ++q) {
            const Vec2 p(u(rng), u(rng));
            const double s_max = path.length() * (0.05 + 0.95 * (u(rng) + 3.0) / 6.0);
            // Half the hints arbitrary, half next to the true answer (as in a body run).
            Eigen::Index hint = (q * 7919) % (n - 1);
            if (q % 2 == 0) hint = std::clamp<Eigen::Index>(path.nearest(p, s_max).segment + q % 5 - 2, 0, n - 2);
            double d;
            if (path.certified_distance(p, s_max, &hint, &d)) {
                ++claimed;
                CHECK_NEAR(d, brute_distance(v, p, s_max), 1e-12);
            }
        }
        std::printf("n = %d: %d certified\n", n, claimed);
        CHECK(claimed > 100);  // the test must exercise the certificate, not only its refusals
    }
}

TEST(runs_searched_together_equal_runs_searched_alone) {
    // The evaluator hands bodies over in pairs, whose searches share SIMD
    // lanes: the values must be those of one run at a time, to the bit, and
    // brute force's. Paths: smooth arcs, a resampled straight zigzag (whole
    // straight stretches, both sides convex), a hairpin.
    std::mt19937_64 rng(37);
    std::uniform_real_distribution<double> u01(0.0, 1.0);
    Points2d zig(4001, 2);
    for (int i = 0; i <= 4000; ++i) {
        const int leg = i / 1000, along = i % 1000;
        const double x = 0.004 * along, base = 4.0 * leg;
        zig.row(i) << (leg % 2 == 0 ? x : 4.0 - x), base + (leg % 2 == 0 ? 0.3 * x : 1.2 - 0.3 * x);
    }
    Points2d pin(2001, 2);
    for (int i = 0; i <= 1000; ++i) pin.row(i) << 0.0, 0.005 * i;
    for (int i = 1; i <= 1000; ++i) pin.row(1000 + i) << 0.1, 5.0 - 0.005 * i;
    const Points2d paths[] = {dense_arcs(6000), zig, pin};
    for (const Points2d& v : paths) {
        Polyline path(v);
        for (int pair = 0; pair < 40; ++pair) {
            std::vector<double> xa, ya, xb, yb;
            const double s0 = u01(rng) * (path.length() - 2.5);
            body_near(rng, path, s0, pair % 3 == 0 ? 0.3 : 0.05, 100, xa, ya);
            body_near(rng, path, s0 + 0.05 * u01(rng), 0.05, 100, xb, yb);
            const double s_max = pair % 5 == 0 ? s0 + 1.0 : std::min(path.length(), s0 + 2.1);
            const Polyline::Prefix pre = path.prepare(s_max);
            std::vector<double> oa(100), ob(100), sa(100), sb(100);
            Eigen::Index ha = path.segment_of(s0), hb = ha, h1 = ha, h2 = ha;
            const Polyline::Run runs[2] = {{xa.data(), ya.data(), 100, oa.data(), &ha},
                                           {xb.data(), yb.data(), 100, ob.data(), &hb}};
            path.distances(pre, runs, 2);
            path.distances(pre, xa.data(), ya.data(), 100, sa.data(), &h1);
            path.distances(pre, xb.data(), yb.data(), 100, sb.data(), &h2);
            // Three runs of unequal lengths (no SIMD pairing), and none at all.
            std::vector<double> o3a(100), o3b(60), o3c(100);
            Eigen::Index h3[3] = {path.segment_of(s0), path.segment_of(s0), path.segment_of(s0)};
            const Polyline::Run three[3] = {{xa.data(), ya.data(), 100, o3a.data(), &h3[0]},
                                            {xb.data(), yb.data(), 60, o3b.data(), &h3[1]},
                                            {xa.data(), ya.data(), 100, o3c.data(), nullptr}};
            path.distances(pre, three, 3);
            path.distances(pre, three, 0);
            for (int j = 0; j < 100; ++j) {
                CHECK(o3a[j] == sa[j]);
                CHECK(o3c[j] == sa[j]);
                if (j < 60) CHECK(o3b[j] == sb[j]);
                CHECK(oa[j] == sa[j]);
                CHECK(ob[j] == sb[j]);
                CHECK_NEAR(oa[j], brute_distance(v, Vec2(xa[j], ya[j]), s_max), 1e-12);
                CHECK_NEAR(ob[j], brute_distance(v, Vec2(xb[j], yb[j]), s_max), 1e-12);
            }
        }
    }
}

TEST(segment_lookup_by_buckets_equals_binary_search) {
    // Dense polylines look segments up through arc-length buckets; the answer
    // must be the binary search's: arc[k] < s <= arc[k + 1], clamped.
    std::mt19937_64 rng(31);
    std::uniform_real_distribution<double> u01(0.0, 1.0);
    Points2d v = random_walk(rng, 3000);
    for (Eigen::Index i = 1; i < v.rows(); ++i)  // uneven lengths: some very short segments
        if (i % 7 == 0) v.row(i) = v.row(i - 1) + 1e-4 * (v.row(i + (i + 1 < v.rows() ? 1 : 0)) - v.row(i - 1));
    Polyline path(v);
    const auto& arc = path.arc_lengths();
    auto expect = [&](double s) {
        const auto k = std::lower_bound(arc.data() + 1, arc.data() + arc.size(), s) - (arc.data() + 1);
        return std::min<Eigen::Index>(k, path.n_segments() - 1);
    };
    std::vector<double> queries = {-1.0, 0.0, path.length(), 2 * path.length()};
    for (int q = 0; q < 20000; ++q) queries.push_back(u01(rng) * path.length());
    for (Eigen::Index i = 0; i < arc.size(); i += 3) queries.push_back(arc[i]);  // exactly on vertices
    for (double s : queries) CHECK(path.segment_of(s) == expect(s));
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

TEST(clearance_index_is_built_on_the_first_dense_query_only) {
    const Points2d v = dense_arcs(3000);
    Polyline path(v);
    CHECK(!path.has_clearance_index());
    (void)path.point(1.0);
    (void)path.nearest(Vec2(0.1, 0.2), path.length());  // the hierarchy: no index
    std::vector<double> xs{0.1, 0.2}, ys{0.0, 0.1}, out(2);
    path.distances(xs.data(), ys.data(), 2, path.arc_lengths()[5], out.data());  // a short prefix is scanned
    CHECK(!path.has_clearance_index());
    path.distances(xs.data(), ys.data(), 2, path.length(), out.data());
    CHECK(path.has_clearance_index());
    // Moving a polyline moves its index with it.
    Polyline moved(std::move(path));
    CHECK(moved.has_clearance_index());
    double d;
    Eigen::Index hint = moved.nearest(Vec2(xs[0], ys[0]), moved.length()).segment;
    if (moved.certified_distance(Vec2(xs[0], ys[0]), moved.length(), &hint, &d)) CHECK(d == out[0]);
}

TEST(hierarchy_mode_gives_the_certified_values_and_builds_no_index) {
    std::mt19937_64 rng(41);
    std::uniform_real_distribution<double> u01(0.0, 1.0);
    const Points2d v = dense_arcs(5000);
    Polyline certified(v);
    catsim::set_distance_mode(catsim::DistanceMode::Hierarchy);
    Polyline plain(v);
    for (int body = 0; body < 20; ++body) {
        std::vector<double> xs, ys;
        const double s0 = u01(rng) * (plain.length() - 2.5);
        body_near(rng, plain, s0, body % 3 == 0 ? 0.3 : 0.05, 100, xs, ys);
        const double s_max = body % 4 == 0 ? s0 + 1.0 : plain.length();
        std::vector<double> a(100), b(100);
        catsim::set_distance_mode(catsim::DistanceMode::Hierarchy);
        plain.distances(xs.data(), ys.data(), 100, s_max, a.data());
        catsim::set_distance_mode(catsim::DistanceMode::Certified);
        certified.distances(xs.data(), ys.data(), 100, s_max, b.data());
        for (int j = 0; j < 100; ++j) CHECK(a[j] == b[j]);
    }
    CHECK(!plain.has_clearance_index());
    CHECK(certified.has_clearance_index());
    CHECK(catsim::distance_mode() == catsim::DistanceMode::Certified);
}

TEST(rejects_polylines_with_non_finite_lengths) {
    Points2d far(2, 2);
    far << 0, 0, 1e200, 0;  // length 1e200, but its square overflows
    CHECK_THROWS(Polyline{far});
    Points2d close(3, 2);
    close << 0, 0, 1, 0, 1, 1e-170;
    CHECK_THROWS(Polyline{close});
    Points2d wide(3, 2);
    wide << -1e154, 0, 0, 0, 1e154, 0;
    CHECK_THROWS(Polyline{wide});
}

TEST_MAIN()
