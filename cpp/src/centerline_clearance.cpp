// Clearance certificates: exact distances to a dense polyline in a few
// segment distances per query point.
//
// The certificate. Let p project onto segment j (foot f inside the segment) at
// distance d on side N of it. The open disk B(p, d) is tangent to the segment at
// f, and a point x lies inside it exactly when
//
//     G_f(x) = |x - f|^2 / (2 (x - f).N) < d          (with (x - f).N > 0).
//
// So if d <= rho_j = inf { G_f(x) : f on segment j, x on a segment outside the
// window [j - w, j + w] }, no segment outside the window is nearer to p than
// segment j, and the distance from p to the whole polyline (or to any prefix
// that holds segment j) is the minimum over the window alone. For a smooth curve
// of radius R sampled densely, rho_j is about R w / (w + 1) on the inner side and
// limited only by far parts of the path on the outer side, so almost every
// point of a catheter body near a vessel centerline is certified. Each segment
// keeps rho for w = kWindow (1) on both sides. (A second, wider window of five
// neighbours, for points farther out on the inner side of bends, measured no
// end-to-end gain and was removed: benchmarks/README.md.)
//
// A point that projects onto no segment lies in the outer wedge of a corner v,
// between the outer normals of its two segments. There d = |p - v| and, writing
// y = x - v, the disk B(p, d) holds x exactly when |y|^2 / (2 y.n) < d for the
// unit direction n of p - v. Over the wedge's directions that ratio is smallest
// either at one of the wedge's two edges, which is the tangent-disk ratio of the
// adjacent segments at their common end (bounded by their clearances), or, when
// y itself points into the wedge, it is |y| / 2. The corner's clearance is the
// least of the three. The end point of a prefix is a corner whose wedge is the
// half-plane ahead of it; its clearance depends on s_max and is found once per
// prefix (prepare()).
//
// The infima are computed in closed form per segment pair (G is convex along a
// segment wherever e and n are affine), over a hierarchy search that prunes a
// subtree by an exact bound over its capsule, and then shrunk by a relative
// margin so that rounding can never let an excluded segment come out nearer
// than the window's minimum. The window's minimum uses the very arithmetic of
// the hierarchy's segment distance, so both give the same bits.
//
// Queries (ClearanceIndex::distances()) follow the points of a run, such as a catheter
// body, along the path: each point's segment is guessed from the previous
// point's and the step between them, corrected by one segment either way
// without a branch, and certified there; two runs (two candidate bodies) share
// SIMD lanes for the common case (two runs of equal length). Points the
// certificate does not cover take a stepwise search, then the hierarchy. (A
// retry at the segment that limits a failed clearance, the other arm of a
// corner, measured no end-to-end gain and was removed: benchmarks/README.md.)
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "clearance_index.hpp"

namespace catsim::detail {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
// A subtree whose lower bound reaches this share of the best value found so far
// is not opened; its bound is kept instead. The result stays a lower bound of
// the infimum, and at worst 1 / kPrune times smaller than it.
constexpr double kPrune = 0.9;
// Clearances are shrunk by this factor so that no excluded segment can round
// below the window's minimum (the gap it leaves is many orders above rounding).
constexpr double kMargin = 1.0 - 1e-4;
// Polylines of at most this many segments search clearances up to their whole extent.
constexpr Eigen::Index kFullCapSegments = 256;
// Projection steps a certified query may take before it gives up.
constexpr int kMaxSteps = 8;

// A double for a float field that only steers searches, clamped to the float range.
float to_float(double x) {
    const double big = std::numeric_limits<float>::max();
    return static_cast<float>(std::clamp(x, -big, big));
}

// A step of `ahead` segments (truncated toward zero) from a search at a prefix
// ending in segment m: steps beyond the prefix are cut to just beyond it, which
// the caller's clamp to [0, m] makes the same answer, without a cast out of range.
Eigen::Index segments_ahead(double ahead, Eigen::Index m) {
    const double most = static_cast<double>(m) + 2.0;
    return static_cast<Eigen::Index>(std::clamp(ahead, -most, most));
}

// Radius of the smallest disk tangent on side n > 0 to the line of a segment
// [0, L] at a point of the segment that contains the point (u, n) in its
// closure, in the segment's frame: (e^2 + n^2) / (2 n), e = distance from u to [0, L].
double tangent_radius(double u, double n, double L) {
    const double e = std::max({0.0, -u, u - L});
    if (!(n > 0.0)) return kInf;
    return (e * e + n * n) / (2.0 * n);
}

struct Frame {
    double ax, ay, tx, ty, side;
    double u(double x, double y) const { return (x - ax) * tx + (y - ay) * ty; }
    double n(double x, double y) const { return side * ((y - ay) * tx - (x - ax) * ty); }
};
}  // namespace

namespace {
// inf over points x of the segment (u0, n0)-(u1, n1) of the tangent-disk ratio
// G(x) of a segment [0, L] on its side n > 0, both in that segment's frame.
double tangent_disk_bound(double L, double u0, double n0, double u1, double n1) {
    const double du = u1 - u0, dn = n1 - n0;
    const double touch = 1e-9 * L;  // a crossing this close to the segment counts as touching it
    double lo = 0.0, hi = 1.0;
    if (dn == 0.0) {
        if (n0 < 0.0) return kInf;
        if (n0 == 0.0) return (std::max(u0, u1) >= -touch && std::min(u0, u1) <= L + touch) ? 0.0 : kInf;
    } else {
        const double zero = -n0 / dn;  // where the segment crosses the line
        if (zero >= 0.0 && zero <= 1.0) {
            const double uz = u0 + du * zero;
            if (uz >= -touch && uz <= L + touch) return 0.0;  // the path touches itself
        }
        if (dn > 0.0) lo = std::max(lo, zero);
        else hi = std::min(hi, zero);
        if (lo > hi) return kInf;
    }
    // Pieces of [lo, hi] on which e is affine: split where u crosses 0 and L.
    std::array<double, 4> cuts{lo, hi, lo, lo};
    int n_cuts = 2;
    if (du != 0.0) {
        for (double target : {0.0, L}) {
            const double c = (target - u0) / du;
            if (c > lo && c < hi) cuts[static_cast<std::size_t>(n_cuts++)] = c;
        }
    }
    for (int i = 1; i < n_cuts; ++i)  // insertion sort of at most four values
        for (int q = i; q > 0 && cuts[static_cast<std::size_t>(q)] < cuts[static_cast<std::size_t>(q - 1)]; --q)
            std::swap(cuts[static_cast<std::size_t>(q)], cuts[static_cast<std::size_t>(q - 1)]);
    auto at = [&](double lam) { return tangent_radius(u0 + du * lam, n0 + dn * lam, L); };
    double best = kInf;
    for (int i = 0; i < n_cuts; ++i) best = std::min(best, at(cuts[static_cast<std::size_t>(i)]));
    if (dn == 0.0) return best;  // n constant: G grows with e, which is least at a cut
    for (int i = 0; i + 1 < n_cuts; ++i) {
        const double a = cuts[static_cast<std::size_t>(i)], b = cuts[static_cast<std::size_t>(i + 1)];
        const double um = u0 + du * 0.5 * (a + b);
        // e = c0 + c1 lambda on this piece.
        double c0 = 0.0, c1 = 0.0;
        if (um < 0.0) {
            c0 = -u0;
            c1 = -du;
        } else if (um > L) {
            c0 = u0 - L;
            c1 = du;
        }
        // In terms of w = n: e = alpha + beta w and G = alpha^2/(2w) + alpha beta + (1 + beta^2) w / 2,
        // smallest at w = |alpha| / sqrt(1 + beta^2).
        const double beta = c1 / dn, alpha = c0 - c1 * n0 / dn;
        const double w = std::abs(alpha) / std::sqrt(1.0 + beta * beta);
        best = std::min(best, at(std::clamp((w - n0) / dn, a, b)));
    }
    return best;
}

// Lower bound of G over a region whose frame coordinates lie in [u_lo, u_hi] x [n_lo, n_hi].
double tangent_disk_box_bound(double L, double u_lo, double u_hi, double n_lo, double n_hi) {
    if (!(n_hi > 0.0)) return kInf;
    const double e = std::max({0.0, -u_hi, u_lo - L});
    n_lo = std::max(n_lo, 0.0);
    if (e == 0.0) return 0.5 * n_lo;
    // (e^2 + n^2) / (2 n) grows with e; over n it is least at n = e.
    const double n = std::clamp(e, n_lo, n_hi);
    return (e * e + n * n) / (2.0 * n);
}
}  // namespace

std::array<double, 2> ClearanceIndex::segment_clearances(const Polyline& path, Eigen::Index j, double cap,
                                                         std::int32_t* limiter) const {
    const auto& vertices_ = path.vertices_;
    const auto& directions_ = path.directions_;
    const auto& nodes_ = path.nodes_;
    // One search for both clearances of segment j, left and right. A subtree is
    // opened while either still needs it; bounds are shared since the sides
    // only flip n.
    const Frame f{vertices_(j, 0), vertices_(j, 1), directions_(j, 0), directions_(j, 1), 1.0};
    const double L = path.segment_lengths_[j];
    std::array<double, 2> best{cap, cap}, pruned{kInf, kInf};
    auto bound = [&](Eigen::Index k, double sign) {  // exact infimum over segment k, one side
        const double u0 = f.u(vertices_(k, 0), vertices_(k, 1)), n0 = f.n(vertices_(k, 0), vertices_(k, 1));
        const double u1 = f.u(vertices_(k + 1, 0), vertices_(k + 1, 1));
        const double n1 = f.n(vertices_(k + 1, 0), vertices_(k + 1, 1));
        return tangent_disk_bound(L, u0, sign * n0, u1, sign * n1);
    };
    // Lowers best[i] to segment k's infimum on side i where that is smaller. The
    // segment's frame box bounds the infimum from below in a few operations (the
    // box over its end points, tangent_disk_box_bound()), and the exact bound is
    // computed only when that is below best[i], with room for the rounding of
    // either and for the touch tolerance of tangent_disk_bound(), so the result
    // is that of computing every exact bound.
    const double room = 1e-9 * L;
    auto improve = [&](Eigen::Index k) {
        const double u0 = f.u(vertices_(k, 0), vertices_(k, 1)), n0 = f.n(vertices_(k, 0), vertices_(k, 1));
        const double u1 = f.u(vertices_(k + 1, 0), vertices_(k + 1, 1));
        const double n1 = f.n(vertices_(k + 1, 0), vertices_(k + 1, 1));
        const double u_lo = std::min(u0, u1), u_hi = std::max(u0, u1);
        const double n_lo = std::min(n0, n1), n_hi = std::max(n0, n1);
        if (tangent_disk_box_bound(L, u_lo, u_hi, n_lo, n_hi) < best[0] * (1.0 + 1e-9) + room) {
            const double b = tangent_disk_bound(L, u0, n0, u1, n1);
            if (b < best[0]) {
                best[0] = b;
                limiter[0] = static_cast<std::int32_t>(k);
            }
        }
        if (tangent_disk_box_bound(L, u_lo, u_hi, -n_hi, -n_lo) < best[1] * (1.0 + 1e-9) + room) {
            const double b = tangent_disk_bound(L, u0, -n0, u1, -n1);
            if (b < best[1]) {
                best[1] = b;
                limiter[1] = static_cast<std::int32_t>(k);
            }
        }
    };
    // Start from the segments that limited the previous segment's clearances
    // (and their neighbours): the limit of segment j is usually found there,
    // and a tight start prunes most of the search. They are segments outside
    // the window, so the result is the same lower bound of the infimum.
    const Eigen::Index ns = path.n_segments();
    for (std::size_t i = 0; i < 2; ++i) {
        if (limiter[i] < 0) continue;
        for (Eigen::Index k = limiter[i] - 1; k <= limiter[i] + 2; ++k) {
            if (k < 0 || k >= ns || (k > j ? k - j : j - k) <= kWindow) continue;
            const double b = bound(k, i == 0 ? 1.0 : -1.0);
            if (b < best[i]) {
                best[i] = b;
                limiter[i] = static_cast<std::int32_t>(k);
            }
        }
    }
    std::int32_t stack[128];
    int top = 0;
    stack[top++] = 0;
    while (top > 0) {
        const Polyline::Node& node = nodes_[static_cast<std::size_t>(stack[--top])];
        if (node.first >= j - kWindow && node.last - 1 <= j + kWindow) continue;  // inside the window
        // A node that holds segment j itself (an ancestor of its leaf) is opened
        // without a bound: its box holds segment j, so the box bound is zero,
        // and its capsule holds the window's neighbours, which touch segment j,
        // so the capsule bound is about as small. Opening a node only refines
        // the search (the result is a lower bound of the infimum either way).
        if (!(node.first <= j && j < node.last)) {
            double u_lo = kInf, u_hi = -kInf, n_lo = kInf, n_hi = -kInf;
            for (double x : {node.min_x, node.max_x}) {
                for (double y : {node.min_y, node.max_y}) {
                    const double u = f.u(x, y), n = f.n(x, y);
                    u_lo = std::min(u_lo, u);
                    u_hi = std::max(u_hi, u);
                    n_lo = std::min(n_lo, n);
                    n_hi = std::max(n_hi, n);
                }
            }
            double side_bound[2] = {tangent_disk_box_bound(L, u_lo, u_hi, n_lo, n_hi),
                                    tangent_disk_box_bound(L, u_lo, u_hi, -n_hi, -n_lo)};
            // A side whose box bound already reaches best needs nothing more: the
            // node can neither improve it nor, kept as a pruned bound, lower it.
            const bool need[2] = {side_bound[0] < best[0], side_bound[1] < best[1]};
            if (!need[0] && !need[1]) continue;
            {
                // The node's capsule (its chord inflated by r) bounds it exactly: a
                // point within r of the chord lies in the tangent disk of radius rho
                // only if a chord point lies in the disk of radius rho + r about the
                // same centre, which works out to G(u, n + r) - r < rho. Tight for
                // the straight or gently bent runs where the box is loose.
                const double ex = node.chord_x + node.chord_len * node.chord_ux;
                const double ey = node.chord_y + node.chord_len * node.chord_uy;
                const double ua = f.u(node.chord_x, node.chord_y), na = f.n(node.chord_x, node.chord_y);
                const double ub = f.u(ex, ey), nb = f.n(ex, ey);
                const double r = node.radius * (1.0 + 1e-9) + 1e-12 * (node.chord_len + L);  // rounding room
                if (need[0]) side_bound[0] = std::max(side_bound[0], tangent_disk_bound(L, ua, na + r, ub, nb + r) - r);
                if (need[1]) side_bound[1] = std::max(side_bound[1], tangent_disk_bound(L, ua, -na + r, ub, -nb + r) - r);
            }
            bool open = false;
            for (std::size_t i = 0; i < 2; ++i) {
                if (!need[i]) continue;
                const double b = side_bound[i];
                if (b >= kPrune * best[i]) pruned[i] = std::min(pruned[i], b);
                else open = true;
            }
            if (!open) continue;
        }
        if (node.left >= 0) {
            stack[top++] = node.right;
            stack[top++] = node.left;
            continue;
        }
        for (Eigen::Index k = node.first; k < node.last; ++k) {
            const Eigen::Index gap = k > j ? k - j : j - k;
            if (gap <= kWindow) continue;
            improve(k);
        }
    }
    for (std::size_t i = 0; i < 2; ++i) best[i] = std::min(best[i], pruned[i]);
    return best;
}


double ClearanceIndex::cone_search(const Polyline& path, const Vec2& apex, const Vec2& a1, const Vec2& a2,
                                   Eigen::Index lo, Eigen::Index hi, double limit) {
    const auto& vertices_ = path.vertices_;
    const auto& nodes_ = path.nodes_;
    // Least |x - apex| / 2 over points x of segments outside [lo, hi] inside the
    // cone {(x - apex).a1 >= 0, (x - apex).a2 >= 0}, or a lower bound of it
    // below `limit` (the result is at most `limit`).
    const double vx = apex.x(), vy = apex.y();
    auto in1 = [&](double x, double y) { return (x - vx) * a1.x() + (y - vy) * a1.y(); };
    auto in2 = [&](double x, double y) { return (x - vx) * a2.x() + (y - vy) * a2.y(); };
    double best = limit, pruned = kInf;
    std::int32_t stack[128];
    int top = 0;
    stack[top++] = 0;
    while (top > 0) {
        const Polyline::Node& node = nodes_[static_cast<std::size_t>(stack[--top])];
        if (node.first >= lo && node.last - 1 <= hi) continue;
        bool any1 = false, any2 = false;
        for (double x : {node.min_x, node.max_x}) {
            for (double y : {node.min_y, node.max_y}) {
                any1 = any1 || in1(x, y) >= 0.0;
                any2 = any2 || in2(x, y) >= 0.0;
            }
        }
        if (!any1 || !any2) continue;  // the box lies outside one of the half-planes
        const double dx = std::max({node.min_x - vx, 0.0, vx - node.max_x});
        const double dy = std::max({node.min_y - vy, 0.0, vy - node.max_y});
        const double b = 0.5 * std::sqrt(dx * dx + dy * dy);
        if (b >= kPrune * best) {
            pruned = std::min(pruned, b);
            continue;
        }
        if (node.left >= 0) {
            stack[top++] = node.right;
            stack[top++] = node.left;
            continue;
        }
        for (Eigen::Index k = node.first; k < node.last; ++k) {
            if (k >= lo && k <= hi) continue;
            // Clip segment k to the cone: lambda in [a, c] with both tests >= 0.
            const double x0 = vertices_(k, 0), y0 = vertices_(k, 1);
            const double ex = vertices_(k + 1, 0) - x0, ey = vertices_(k + 1, 1) - y0;
            double a = 0.0, c = 1.0;
            bool empty = false;
            for (int h = 0; h < 2 && !empty; ++h) {
                const double f0 = h == 0 ? in1(x0, y0) : in2(x0, y0);
                const double df = (h == 0 ? in1(x0 + ex, y0 + ey) : in2(x0 + ex, y0 + ey)) - f0;
                if (df == 0.0) {
                    empty = f0 < 0.0;
                } else if (df > 0.0) {
                    a = std::max(a, -f0 / df);
                } else {
                    c = std::min(c, -f0 / df);
                }
                empty = empty || a > c;
            }
            if (empty) continue;
            const double len2 = ex * ex + ey * ey;
            const double t = std::clamp(((vx - x0) * ex + (vy - y0) * ey) / len2, a, c);
            const double qx = x0 + t * ex - vx, qy = y0 + t * ey - vy;
            best = std::min(best, 0.5 * std::sqrt(qx * qx + qy * qy));
        }
    }
    return std::min(best, pruned);
}

ClearanceIndex::ClearanceIndex(const Polyline& path) {
    build_segments(path);
    build_clearances(path);
}

void ClearanceIndex::build_segments(const Polyline& path) {
    const auto& directions_ = path.directions_;
    const auto& segment_lengths_ = path.segment_lengths_;
    const Eigen::Index n = path.n_vertices();
    segments_.resize(static_cast<std::size_t>(n - 1));
    for (Eigen::Index i = 0; i + 1 < n; ++i) {
        Segment& g = segments_[static_cast<std::size_t>(i)];
        g.x = path.vertices_(i, 0);
        g.y = path.vertices_(i, 1);
        g.dx = directions_(i, 0);
        g.dy = directions_(i, 1);
        g.length = segment_lengths_[i];
        g.inv_length = to_float(1.0 / segment_lengths_[i]);
        g.clear_left = g.clear_right = g.clear_corner = 0.0f;
        g.bend = 0.0f;
        // Turn at each end (sin > 0: to the left) and whether it stays below 60 degrees.
        auto turn = [&](Eigen::Index a, double* sin_turn) {  // from segment a to a + 1
            const Vec2 u = directions_.row(a).transpose(), w = directions_.row(a + 1).transpose();
            *sin_turn = u.x() * w.y() - u.y() * w.x();
            // Turns below 1e-9 rad count as straight: a point well inside the
            // segment (see certify_slab()) is still nearer to it than to either neighbour.
            if (std::abs(*sin_turn) < 1e-9) *sin_turn = 0.0;
            return u.dot(w) > 0.5;  // below 60 degrees
        };
        bool left = true, right = true;  // convex on that side so far
        double sin_turn;
        if (i >= 1) {
            const bool acute = turn(i - 1, &sin_turn);
            left = left && acute && sin_turn <= 0.0;
            right = right && acute && sin_turn >= 0.0;
        }
        if (i + 2 < n) {
            const bool acute = turn(i, &sin_turn);
            left = left && acute && sin_turn <= 0.0;
            right = right && acute && sin_turn >= 0.0;
            g.bend = to_float(sin_turn / (0.5 * (g.length + segment_lengths_[i + 1])));
        }
        g.flags = (left ? kConvexLeft : 0u) | (right ? kConvexRight : 0u);
    }
}

void ClearanceIndex::build_clearances(const Polyline& path) {
    const auto& vertices_ = path.vertices_;
    const auto& directions_ = path.directions_;
    const Eigen::Index ns = path.n_segments();
    // Beyond this radius no certificate is sought: such points take the
    // hierarchy. A quarter of the polyline's extent on dense polylines (catheter
    // bodies lie far closer to the path than that, and the searches, which must
    // rule out every far part of the path inside a disk of this radius, cost
    // half as much as with the whole extent: benchmarks/README.md); the whole
    // extent on polylines of up to kFullCapSegments segments, whose searches are cheap.
    const double width = vertices_.col(0).maxCoeff() - vertices_.col(0).minCoeff();
    const double height = vertices_.col(1).maxCoeff() - vertices_.col(1).minCoeff();
    const double cap = std::hypot(width, height) / (ns > kFullCapSegments ? 4.0 : 1.0);
    clearance_left_.assign(static_cast<std::size_t>(ns), 0.0);
    clearance_right_.assign(static_cast<std::size_t>(ns), 0.0);
    clearance_vertex_.assign(static_cast<std::size_t>(path.n_vertices()), 0.0);
    std::int32_t limiter[2] = {-1, -1};  // per side, the segment that limited the last clearance
    for (Eigen::Index j = 0; j < ns; ++j) {
        const auto i = static_cast<std::size_t>(j);
        const std::array<double, 2> c = segment_clearances(path, j, cap, limiter);
        clearance_left_[i] = c[0];
        clearance_right_[i] = c[1];
    }
    for (Eigen::Index v = 1; v < ns; ++v) {
        const double cross = directions_(v - 1, 0) * directions_(v, 1) - directions_(v - 1, 1) * directions_(v, 0);
        const double dot = directions_(v - 1, 0) * directions_(v, 0) + directions_(v - 1, 1) * directions_(v, 1);
        if (cross == 0.0 || dot <= -1.0) continue;  // no wedge (straight on) or a full reversal
        // A left turn (cross > 0) has its wedge on the right.
        const auto& side = cross > 0.0 ? clearance_right_ : clearance_left_;
        const double limit = std::min(side[static_cast<std::size_t>(v - 1)], side[static_cast<std::size_t>(v)]);
        // The wedge: past the end of segment v - 1 and before the start of segment v.
        const Vec2 t1 = directions_.row(v - 1).transpose(), t2 = directions_.row(v).transpose();
        clearance_vertex_[static_cast<std::size_t>(v)] =
            cone_search(path, vertices_.row(v).transpose(), t1, -t2, v - 1 - kWindow, v + kWindow, limit);
    }
    for (auto* c : {&clearance_left_, &clearance_right_, &clearance_vertex_})
        for (double& x : *c) x *= kMargin;
    auto down = [](double x) {  // float no larger than x
        if (x >= static_cast<double>(std::numeric_limits<float>::max())) return std::numeric_limits<float>::max();
        float f = static_cast<float>(x);
        return static_cast<double>(f) > x ? std::nextafter(f, 0.0f) : f;
    };
    for (Eigen::Index j = 0; j < ns; ++j) {
        const auto i = static_cast<std::size_t>(j);
        segments_[i].clear_left = down(clearance_left_[i]);
        segments_[i].clear_right = down(clearance_right_[i]);
        segments_[i].clear_corner = down(clearance_vertex_[i]);
    }

}

Eigen::Index ClearanceIndex::segment_near(const Polyline& path, double s, Eigen::Index lo, Eigen::Index hi) const {
    const auto& arc_lengths_ = path.arc_lengths_;
    const auto& buckets = path.bucket_segment_;
    const double fb = std::clamp(s * path.bucket_scale_, 0.0, static_cast<double>(buckets.size() - 1));
    Eigen::Index k = buckets[static_cast<std::size_t>(fb)];
    const Eigen::Index stop = std::min(hi, k + 64);  // a bounded walk: the caller re-checks anyway
    while (k < stop && arc_lengths_[k + 1] < s) ++k;
    return std::clamp(k, lo, hi);
}

double ClearanceIndex::end_clearance(const Polyline& path, const Prefix& pre) const {
    // The end point e of the prefix: a point past it is nearest to e among the
    // window [m - kWindow, m]; the certificate is the corner one with the wedge
    // widened to the half-plane ahead of e and only prefix segments counted.
    const Eigen::Index m = pre.last_segment;
    const auto i = static_cast<std::size_t>(m);
    const double limit = std::min(clearance_left_[i], clearance_right_[i]);  // already shrunk
    const Vec2 t = path.directions_.row(m).transpose();
    const Vec2 e = path.vertices_.row(m).transpose() + pre.last_length * t;
    return kMargin * cone_search(path, e, t, t, m - kWindow, path.n_segments(), limit);
}

namespace {
// Squared distance from (px, py) to a segment limited to length `usable`: the
// arithmetic of Polyline::segment_distance2, so the minimum is the same number.
inline double segment_d2(double px, double py, double ax, double ay, double dx, double dy, double usable) {
    const double qx = px - ax, qy = py - ay;
    const double along = std::clamp(qx * dx + qy * dy, 0.0, usable);
    const double ex = qx - along * dx, ey = qy - along * dy;
    return ex * ex + ey * ey;
}
}  // namespace

// Least squared distance from p to segments first..last of the prefix (clipped to it).
inline double ClearanceIndex::window_d2(const Vec2& p, const Prefix& pre, Eigen::Index first, Eigen::Index last) const {
    const Eigen::Index m = pre.last_segment;
    first = std::max<Eigen::Index>(first, 0);
    last = std::min(last, m);
    double best = kInf;
    for (Eigen::Index q = first; q <= last; ++q) {
        const Segment& g = segments_[static_cast<std::size_t>(q)];
        best = std::min(best, segment_d2(p.x(), p.y(), g.x, g.y, g.dx, g.dy, q == m ? pre.last_length : g.length));
    }
    return best;
}

// The slab case of certified(): p projects onto segment k at t, inside it.
static_assert(Polyline::kWindow == 1, "certify_slab scans one neighbour on each side");
#if defined(__GNUC__)
__attribute__((always_inline))
#endif
inline bool ClearanceIndex::certify_slab(const Vec2& p, const Prefix& pre, Eigen::Index k, double t, double* d2) const {
    const Eigen::Index m = pre.last_segment;
    const Segment* seg = segments_.data();
    const Segment& g = seg[k];
    const double px = p.x() - g.x, py = p.y() - g.y;
    const double len = k == m ? pre.last_length : g.length;
    const double n = py * g.dx - px * g.dy;  // > 0 on the left
    const double c = n > 0.0 ? g.clear_left : g.clear_right;
    // On the convex side, well inside the segment, the neighbours are farther
    // by at least the distance to the nearer end, squared, far above rounding:
    // the segment alone gives the window's minimum.
    const double inset = 1e-6 * (len + std::abs(n));
    if ((g.flags & (n > 0.0 ? kConvexLeft : kConvexRight)) && t >= inset && t <= len - inset && std::abs(n) <= c) {
        *d2 = segment_d2(p.x(), p.y(), g.x, g.y, g.dx, g.dy, len);
        return true;
    }
    if (std::abs(n) <= c) {
        // The window of one neighbour each side. A neighbour that p lies beyond
        // (before the start of the next segment, past the end of the previous
        // one) is nearest to p at the shared vertex, which is farther than this
        // segment by the distance along it to that vertex: skip it then.
        double best = segment_d2(p.x(), p.y(), g.x, g.y, g.dx, g.dy, len);
        if (k >= 1) {
            const Segment& a = seg[k - 1];
            const double ta = (p.x() - a.x) * a.dx + (p.y() - a.y) * a.dy;
            if (!(ta > a.length && t >= inset))
                best = std::min(best, segment_d2(p.x(), p.y(), a.x, a.y, a.dx, a.dy, a.length));
        }
        if (k + 1 <= m) {
            const Segment& b = seg[k + 1];
            const double tb = (p.x() - b.x) * b.dx + (p.y() - b.y) * b.dy;
            if (!(tb < 0.0 && t <= len - inset))
                best = std::min(best, segment_d2(p.x(), p.y(), b.x, b.y, b.dx, b.dy,
                                                 k + 1 == m ? pre.last_length : b.length));
        }
        *d2 = best;
        return true;
    }
    return false;
}

// The wedge of corner v (past the end of segment v - 1, before the start of v):
// certified when p is within the corner's clearance of the vertex.
inline bool ClearanceIndex::certify_corner(const Vec2& p, const Prefix& pre, Eigen::Index v, double* d2) const {
    const Segment& corner = segments_[static_cast<std::size_t>(v)];
    const double qx = p.x() - corner.x, qy = p.y() - corner.y;
    const double r = corner.clear_corner;
    if (!(qx * qx + qy * qy <= r * r)) return false;
    *d2 = window_d2(p, pre, v - 1 - kWindow, v + kWindow);
    return true;
}

// Out of line: the rare, branchy search stays out of the hot loop's code.
#if defined(__GNUC__)
__attribute__((noinline))
#endif
bool ClearanceIndex::certified(const Polyline& path, const Vec2& p, const Prefix& pre, Eigen::Index* hint,
                               double* d2) const {
    const auto& arc_lengths_ = path.arc_lengths_;
    const Eigen::Index m = pre.last_segment;
    const Segment* seg = segments_.data();
    // Arc length from the start of segment g to the foot of a point projecting
    // t along it at offset n: where the path bends by `bend` per length, the
    // foot moves 1 / (1 - bend n) times as fast as the projection. This only
    // steers the search; the checks below decide.
    // (To first order, so without a division in the chain of dependent steps.)
    auto ahead = [](const Segment& g, double t, double px, double py) {
        const double f = std::clamp(static_cast<double>(g.bend) * (py * g.dx - px * g.dy), -0.5, 0.5);
        return t * (1.0 + f) * static_cast<double>(g.inv_length);
    };
    Eigen::Index k = std::clamp<Eigen::Index>(*hint, 0, m);
    Eigen::Index from = -1;
    int came = 0;  // +1: left `from` past its end, -1: before its start
    for (int step = 0; step < kMaxSteps; ++step) {
        const Segment& g = seg[k];
        const double px = p.x() - g.x, py = p.y() - g.y;
        const double t = px * g.dx + py * g.dy;
        const double len = k == m ? pre.last_length : g.length;
        bool ok;
        if (t < 0.0) {
            if (k == 0) return false;  // behind the start
            if (!(from == k - 1 && came > 0)) {
                from = k;
                came = -1;
                k = step < 4 ? std::max<Eigen::Index>(0, k - 1 + segments_ahead(ahead(g, t, px, py), m))
                              : std::min(k - 1, segment_near(path, arc_lengths_[k] + t, 0, m));
                continue;
            }
            ok = certify_corner(p, pre, k, d2);  // past the end of k - 1 and before the start of k
        } else if (t > len) {
            if (k == m) {
                // Past the end of the prefix.
                const double ex = px - len * g.dx, ey = py - len * g.dy;
                ok = ex * ex + ey * ey <= pre.end_clearance * pre.end_clearance;
                if (ok) *d2 = window_d2(p, pre, m - kWindow, m);
            } else if (from == k + 1 && came < 0) {
                ok = certify_corner(p, pre, k + 1, d2);
            } else {
                from = k;
                came = +1;
                k = step < 4 ? std::min(m, k + segments_ahead(ahead(g, t, px, py), m))
                              : std::max(k + 1, segment_near(path, arc_lengths_[k] + t, 0, m));
                continue;
            }
        } else {
            ok = certify_slab(p, pre, k, t, d2);
        }
        if (ok) *hint = k;
        return ok;
    }
    return false;
}

void ClearanceIndex::distances(const Polyline& path, const Prefix& pre, const Run* runs, int n_runs) const {
    // Certified window first; the hierarchy where the certificate does not hold.
    // Either way the value is the minimum over the same nearest segment.
    const Eigen::Index m = pre.last_segment;
    const Segment* seg = segments_.data();
    // One chain of nearby points. h: the segment found for the previous point;
    // step: how far it moved from the one before. Points along a body advance
    // steadily, so h + step is usually the very segment the next one projects onto.
    struct Chain {
        Eigen::Index h, step, first;
    };
    // After a run's first point, found on segment k: no step seen yet, so expect
    // the foot to move as far along the path as the point moves to the next one
    // (a guess; the search checks it).
    auto start = [&](const Run& run, Chain& chain, Eigen::Index j, Eigen::Index k) {
        chain.step = 0;
        if (j + 1 < run.count && k >= 0) {
            const Segment& g = seg[k];
            const double ahead = ((run.xs[j + 1] - run.xs[j]) * g.dx + (run.ys[j + 1] - run.ys[j]) * g.dy) *
                                 static_cast<double>(g.inv_length);
            chain.step = static_cast<Eigen::Index>(std::lround(std::clamp(ahead, -1e4, 1e4)));
        }
        chain.first = k;
        chain.h = k;
    };
    auto advance = [&](const Run& run, Chain& chain, Eigen::Index j, bool first) {
        const Vec2 p(run.xs[j], run.ys[j]);
        double d2;
        bool done = false;
        const Eigen::Index h = chain.h;
        Eigen::Index guess = h < 0 ? -1 : std::clamp<Eigen::Index>(h + chain.step, 0, m);
        if (guess >= 1 && guess < m) {
            // The guess is off by one about as often as it is right: when the point
            // projects off it, take the neighbour on that side, without a branch
            // since the next point's guess waits for this one.
            const Segment& c = seg[guess];
            const double tc = (p.x() - c.x) * c.dx + (p.y() - c.y) * c.dy;
            const Eigen::Index k = guess + static_cast<Eigen::Index>(tc > c.length) - static_cast<Eigen::Index>(tc < 0.0);
            const Segment& g = seg[k];
            const double t = (p.x() - g.x) * g.dx + (p.y() - g.y) * g.dy;
            const double len = k == m ? pre.last_length : g.length;
            if (t >= 0.0 && t <= len) {
                guess = k;
                done = certify_slab(p, pre, k, t, &d2);
            } else if ((k > guess && t < 0.0) || (k < guess && t > len)) {
                // Past the end of one segment and before the start of the next:
                // the wedge of the corner between them.
                guess = std::max(k, guess);
                done = certify_corner(p, pre, guess, &d2);
            } else {
                done = certified(path, p, pre, &guess, &d2);  // farther off
            }
        } else if (guess >= 0) {  // at either end of the prefix
            done = certified(path, p, pre, &guess, &d2);
        }
        if (done) {
            run.out[j] = d2;
        } else {
            const NearestPoint np = path.nearest(p, pre.s_max, h);
            run.out[j] = np.distance2;
            guess = np.segment;
        }
        if (first) {
            start(run, chain, j, guess);
        } else {
            chain.step = h < 0 ? 0 : guess - h;
            chain.h = guess;
        }
    };
    // Several runs are searched in lockstep: their chains are independent, so
    // the processor overlaps them instead of waiting on one.
    Chain chains[Polyline::kMaxRuns];
    Eigen::Index longest = 0;
    for (int r = 0; r < n_runs; ++r) {
        chains[r] = {runs[r].hint ? *runs[r].hint : -1, 0, -1};
        longest = std::max(longest, runs[r].count);
    }
#if defined(__SSE2__)
    // Two runs of equal length (the evaluator's pairs of bodies): the common
    // case, a point that projects onto its guess or a neighbour and lies within
    // that segment's clearance, is done for both runs at once, one run per SIMD
    // lane: the window of one neighbour each side (only the segment itself when
    // both points are well inside on a side their neighbours turn away from).
    // The arithmetic is the scalar path's, operation for operation, so the
    // values are the same bits. Anything else takes the scalar path, for both.
    const bool pair = n_runs == 2 && runs[0].count == runs[1].count && m >= 2;
#else
    const bool pair = false;
#endif
#if defined(__SSE2__)
    // Local copies: stores through the output pointers could otherwise make the
    // compiler reload the run descriptors at every point.
    const double* const xs0 = pair ? runs[0].xs : nullptr;
    const double* const ys0 = pair ? runs[0].ys : nullptr;
    const double* const xs1 = pair ? runs[1].xs : nullptr;
    const double* const ys1 = pair ? runs[1].ys : nullptr;
    double* const out0 = pair ? runs[0].out : nullptr;
    double* const out1 = pair ? runs[1].out : nullptr;
#endif
    for (Eigen::Index j = 0; j < longest; ++j) {
#if defined(__SSE2__)
        if (pair) {
            Chain& c0 = chains[0];
            Chain& c1 = chains[1];
            const Eigen::Index g0 = c0.h + c0.step, g1 = c1.h + c1.step;
            if (c0.h >= 0 && c1.h >= 0 && g0 >= 2 && g0 < m - 2 && g1 >= 2 && g1 < m - 2) {
                const Segment& a0 = seg[g0];
                const Segment& a1 = seg[g1];
                const __m128d px = _mm_set_pd(xs1[j], xs0[j]);
                const __m128d py = _mm_set_pd(ys1[j], ys0[j]);
                const __m128d tc = _mm_add_pd(_mm_mul_pd(_mm_sub_pd(px, _mm_set_pd(a1.x, a0.x)), _mm_set_pd(a1.dx, a0.dx)),
                                              _mm_mul_pd(_mm_sub_pd(py, _mm_set_pd(a1.y, a0.y)), _mm_set_pd(a1.dy, a0.dy)));
                const int past = _mm_movemask_pd(_mm_cmpgt_pd(tc, _mm_set_pd(a1.length, a0.length)));
                const int before = _mm_movemask_pd(_mm_cmplt_pd(tc, _mm_setzero_pd()));
                const Eigen::Index k0 = g0 + (past & 1) - (before & 1);
                const Eigen::Index k1 = g1 + ((past >> 1) & 1) - ((before >> 1) & 1);
                const Segment& b0 = seg[k0];
                const Segment& b1 = seg[k1];
                const __m128d dx = _mm_set_pd(b1.dx, b0.dx), dy = _mm_set_pd(b1.dy, b0.dy);
                const __m128d qx = _mm_sub_pd(px, _mm_set_pd(b1.x, b0.x));
                const __m128d qy = _mm_sub_pd(py, _mm_set_pd(b1.y, b0.y));
                const __m128d t = _mm_add_pd(_mm_mul_pd(qx, dx), _mm_mul_pd(qy, dy));
                const __m128d n = _mm_sub_pd(_mm_mul_pd(qy, dx), _mm_mul_pd(qx, dy));
                const __m128d len = _mm_set_pd(b1.length, b0.length);
                const __m128d abs_n = _mm_andnot_pd(_mm_set1_pd(-0.0), n);
                const int left = _mm_movemask_pd(_mm_cmpgt_pd(n, _mm_setzero_pd()));
                const double cl0 = (left & 1) ? b0.clear_left : b0.clear_right;
                const double cl1 = (left & 2) ? b1.clear_left : b1.clear_right;
                // In the slab of k and within its clearance: the window k - 1..k + 1 decides.
                const __m128d in = _mm_and_pd(_mm_and_pd(_mm_cmpge_pd(t, _mm_setzero_pd()), _mm_cmple_pd(t, len)),
                                              _mm_cmple_pd(abs_n, _mm_set_pd(cl1, cl0)));
                if (_mm_movemask_pd(in) == 3) {
                    const __m128d inset = _mm_mul_pd(_mm_set1_pd(1e-6), _mm_add_pd(len, abs_n));
                    const __m128d inside = _mm_and_pd(_mm_cmpge_pd(t, inset), _mm_cmple_pd(t, _mm_sub_pd(len, inset)));
                    const bool convex0 = b0.flags & ((left & 1) ? kConvexLeft : kConvexRight);
                    const bool convex1 = b1.flags & ((left & 2) ? kConvexLeft : kConvexRight);
                    // segment_d2 of k with along = t (inside the segment the clamp keeps it).
                    const __m128d ex = _mm_sub_pd(qx, _mm_mul_pd(t, dx));
                    const __m128d ey = _mm_sub_pd(qy, _mm_mul_pd(t, dy));
                    __m128d d2 = _mm_add_pd(_mm_mul_pd(ex, ex), _mm_mul_pd(ey, ey));
                    if (!(convex0 && convex1 && _mm_movemask_pd(inside) == 3)) {
                        // Not both on a convex side well inside: the neighbours too
                        // (k - 1 and k + 1 are whole segments of the prefix here).
                        auto neighbour = [&](const Segment& s0, const Segment& s1) {
                            const __m128d ndx = _mm_set_pd(s1.dx, s0.dx), ndy = _mm_set_pd(s1.dy, s0.dy);
                            const __m128d rx = _mm_sub_pd(px, _mm_set_pd(s1.x, s0.x));
                            const __m128d ry = _mm_sub_pd(py, _mm_set_pd(s1.y, s0.y));
                            __m128d along = _mm_add_pd(_mm_mul_pd(rx, ndx), _mm_mul_pd(ry, ndy));
                            along = _mm_min_pd(_mm_max_pd(along, _mm_setzero_pd()), _mm_set_pd(s1.length, s0.length));
                            const __m128d fx = _mm_sub_pd(rx, _mm_mul_pd(along, ndx));
                            const __m128d fy = _mm_sub_pd(ry, _mm_mul_pd(along, ndy));
                            return _mm_add_pd(_mm_mul_pd(fx, fx), _mm_mul_pd(fy, fy));
                        };
                        d2 = _mm_min_pd(d2, neighbour(seg[k0 - 1], seg[k1 - 1]));
                        d2 = _mm_min_pd(d2, neighbour(seg[k0 + 1], seg[k1 + 1]));
                    }
                    _mm_storel_pd(out0 + j, d2);
                    _mm_storeh_pd(out1 + j, d2);
                    if (j == 0) {
                        start(runs[0], c0, j, k0);
                        start(runs[1], c1, j, k1);
                    } else {
                        c0.step = k0 - c0.h;
                        c0.h = k0;
                        c1.step = k1 - c1.h;
                        c1.h = k1;
                    }
                    continue;
                }
            }
        }
#endif
        for (int r = 0; r < n_runs; ++r)
            if (j < runs[r].count) advance(runs[r], chains[r], j, j == 0);
    }
    for (int r = 0; r < n_runs; ++r) {
        // Square roots last, in a loop that vectorises, off the chains of searches.
        for (Eigen::Index j = 0; j < runs[r].count; ++j) runs[r].out[j] = std::sqrt(runs[r].out[j]);
        if (runs[r].hint && runs[r].count > 0) *runs[r].hint = chains[r].first;
    }
}

double ClearanceIndex::segment_clearance(Eigen::Index i, int side) const {
    if (i < 0 || i >= static_cast<Eigen::Index>(segments_.size())) return 0.0;
    return (side > 0 ? clearance_left_ : clearance_right_)[static_cast<std::size_t>(i)];
}

double ClearanceIndex::vertex_clearance(Eigen::Index i) const {
    if (i < 0 || i >= static_cast<Eigen::Index>(clearance_vertex_.size())) return 0.0;
    return clearance_vertex_[static_cast<std::size_t>(i)];
}

}  // namespace catsim::detail
