#include "catsim/centerline.hpp"
#include "catsim/lumen.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "clearance_index.hpp"
#include "segment_search.hpp"

namespace catsim {

namespace {
constexpr std::int32_t kLeafSize = 8;

double box_distance2(double min_x, double min_y, double max_x, double max_y, const Vec2& p) {
    const double dx = std::max({min_x - p.x(), 0.0, p.x() - max_x});
    const double dy = std::max({min_y - p.y(), 0.0, p.y() - max_y});
    return dx * dx + dy * dy;
}
}  // namespace

template <class NodeT>
double capsule_gap(const NodeT& n, const Vec2& p) {
    const double px = p.x() - n.chord_x, py = p.y() - n.chord_y;
    const double t = std::clamp(px * n.chord_ux + py * n.chord_uy, 0.0, n.chord_len);
    const double ex = px - t * n.chord_ux, ey = py - t * n.chord_uy;
    return std::sqrt(ex * ex + ey * ey);
}

// Squared lower bound on the distance from p to any segment of the node. The
// box is cheap; the capsule, which needs a square root, is only consulted when
// the box alone would not prune against the current best `best2`.
template <class NodeT>
double node_bound2(const NodeT& n, const Vec2& p, double best2) {
    const double box = box_distance2(n.min_x, n.min_y, n.max_x, n.max_y, p);
    if (box > best2) return box;
    const double gap = std::max(0.0, capsule_gap(n, p) - n.radius);
    return std::max(box, gap * gap);
}

Polyline::Polyline(Points2d vertices) : vertices_(std::move(vertices)) {
    const Eigen::Index n = vertices_.rows();
    if (n < 2) throw std::invalid_argument("a polyline needs at least 2 vertices, got " + std::to_string(n));
    if (n > std::numeric_limits<std::int32_t>::max() / 4)
        throw std::invalid_argument("polyline has too many vertices");
    if (!vertices_.allFinite()) throw std::invalid_argument("polyline vertices must be finite");
    directions_.resize(n - 1, 2);
    segment_lengths_.resize(n - 1);
    arc_lengths_.resize(n);
    arc_lengths_[0] = 0.0;
    for (Eigen::Index i = 0; i + 1 < n; ++i) {
        const Vec2 d = (vertices_.row(i + 1) - vertices_.row(i)).transpose();
        const double len = d.norm();
        if (d.x() == 0.0 && d.y() == 0.0)
            throw std::invalid_argument("polyline vertices " + std::to_string(i) + " and " +
                                        std::to_string(i + 1) + " coincide");
        // Distances are compared squared: a segment whose squared length
        // overflows or underflows would give infinite or zero bounds.
        if (!std::isfinite(len * len) || !(len * len > 0.0))
            throw std::invalid_argument("vertices " + std::to_string(i) + " and " + std::to_string(i + 1) +
                                        " are too " + (len > 1.0 ? "far apart" : "close") +
                                        ": the squared segment length is not a positive finite number");
        segment_lengths_[i] = len;
        directions_.row(i) = (d / len).transpose();
        arc_lengths_[i + 1] = arc_lengths_[i] + len;
        if (!std::isfinite(arc_lengths_[i + 1]))
            throw std::invalid_argument("vertices: the total length is not finite (the polyline is too long)");
    }
    {
        const double w = vertices_.col(0).maxCoeff() - vertices_.col(0).minCoeff();
        const double h = vertices_.col(1).maxCoeff() - vertices_.col(1).minCoeff();
        if (!std::isfinite(w * w + h * h))
            throw std::invalid_argument("vertices span too large a range: squared distances would overflow");
    }
    nodes_.reserve(static_cast<std::size_t>(2 * (n / kLeafSize + 1)));
    leaf_of_.assign(static_cast<std::size_t>(n - 1), 0);
    build(0, static_cast<std::int32_t>(n - 1));
    // Short polylines are scanned whole (distances()); only dense ones need
    // buckets and, on their first dense query, the clearance index.
    if (n - 1 > kScanSegments) {
        build_buckets();
        clearance_ = std::make_unique<detail::LazyClearance>();
    }
}

Polyline::~Polyline() = default;

void Polyline::set_radii(Eigen::VectorXd radii) {
    detail::check_radii(radii, n_vertices());
    radii_ = std::move(radii);
}

bool Polyline::nearest_in_window(const Prefix& pre, const Vec2& p, double distance, Eigen::Index hint,
                            NearestPoint* out) const {
    const Eigen::Index last = pre.last_segment;
    auto usable = [&](Eigen::Index i) { return i == last ? pre.last_length : segment_lengths_[i]; };
    // Walk from the hint towards the foot of p: down while p projects before the
    // segment, up while after it (one direction only), at most kWalk segments.
    constexpr int kWalk = 64;
    Eigen::Index i = std::clamp<Eigen::Index>(hint, 0, last);
    int dir = 0;
    for (int step = 0; step < kWalk; ++step) {
        const double along = (p - vertices_.row(i).transpose()).dot(directions_.row(i).transpose());
        if (along < 0.0 && i > 0 && dir <= 0) {
            --i;
            dir = -1;
        } else if (along > usable(i) && i < last && dir >= 0) {
            ++i;
            dir = 1;
        } else {
            break;
        }
    }
    // A segment there at exactly the computed distance holds a nearest point.
    for (const Eigen::Index k : {i, i - 1, i + 1}) {
        if (k < 0 || k > last) continue;
        double t;
        const double d2 = segment_distance2(p, k, usable(k), &t);
        if (std::sqrt(d2) == distance) {
            *out = {distance, d2, arc_lengths_[k] + t, k};
            return true;
        }
    }
    return false;
}

double Polyline::radius_on(Eigen::Index k, double s) const {
    if (!has_radii()) throw std::logic_error("this polyline has no radii");
    return detail::lumen_radius(radii_, arc_lengths_, segment_lengths_, k, s);
}
Polyline::Polyline(Polyline&&) noexcept = default;
Polyline& Polyline::operator=(Polyline&&) noexcept = default;

namespace {
std::atomic<DistanceMode> g_distance_mode{DistanceMode::Certified};
}  // namespace

void set_distance_mode(DistanceMode mode) { g_distance_mode.store(mode, std::memory_order_relaxed); }
DistanceMode distance_mode() { return g_distance_mode.load(std::memory_order_relaxed); }

const detail::ClearanceIndex& Polyline::clearance_index() const {
    detail::LazyClearance& lazy = *clearance_;
    std::call_once(lazy.once, [&] {
        lazy.index = std::make_unique<const detail::ClearanceIndex>(*this);
        lazy.built.store(true, std::memory_order_release);
    });
    return *lazy.index;
}

bool Polyline::has_clearance_index() const {
    return clearance_ && clearance_->built.load(std::memory_order_acquire);
}

void Polyline::build_buckets() {
    // Buckets of equal arc length, one per segment, for jumping to the segment
    // an arc length falls in. Bucket b starts at arc length b / scale; its
    // segment is segment_of()'s binary-search answer, found here in one merge
    // pass since both the bucket starts and the answers increase.
    const Eigen::Index ns = n_segments();
    const double scale = static_cast<double>(ns) / length();
    bucket_segment_.resize(static_cast<std::size_t>(ns));
    Eigen::Index k = 0;
    for (Eigen::Index b = 0; b < ns; ++b) {
        const double s = static_cast<double>(b) / scale;
        while (k < ns - 1 && arc_lengths_[k + 1] < s) ++k;  // lower_bound over arc_lengths[1..]
        bucket_segment_[static_cast<std::size_t>(b)] = static_cast<std::int32_t>(k);
    }
    bucket_scale_ = scale;
}

std::int32_t Polyline::build(std::int32_t first, std::int32_t last) {
    const auto index = static_cast<std::int32_t>(nodes_.size());
    Node node{};
    node.first = first;
    node.last = last;
    // Vertices first..last bound the segments first..last-1.
    const auto block = vertices_.middleRows(first, last - first + 1);
    node.min_x = block.col(0).minCoeff();
    node.max_x = block.col(0).maxCoeff();
    node.min_y = block.col(1).minCoeff();
    node.max_y = block.col(1).maxCoeff();
    node.left = node.right = -1;
    node.parent = -1;
    node.chord_x = vertices_(first, 0);
    node.chord_y = vertices_(first, 1);
    const double cx = vertices_(last, 0) - node.chord_x, cy = vertices_(last, 1) - node.chord_y;
    node.chord_len = std::sqrt(cx * cx + cy * cy);
    node.chord_ux = node.chord_len > 0 ? cx / node.chord_len : 1.0;
    node.chord_uy = node.chord_len > 0 ? cy / node.chord_len : 0.0;
    // Distance to a segment is convex along a straight piece, so the farthest
    // point of the run from the chord is one of its vertices.
    double radius = 0.0;
    for (std::int32_t i = first; i <= last; ++i)
        radius = std::max(radius, capsule_gap(node, Vec2(vertices_(i, 0), vertices_(i, 1))));
    node.radius = radius * (1.0 + 1e-12) + 1e-300;  // rounding must never make the bound too tight
    nodes_.push_back(node);
    if (last - first > kLeafSize) {
        const std::int32_t mid = first + (last - first) / 2;
        const std::int32_t left = build(first, mid);
        const std::int32_t right = build(mid, last);
        nodes_[static_cast<std::size_t>(index)].left = left;
        nodes_[static_cast<std::size_t>(index)].right = right;
        nodes_[static_cast<std::size_t>(left)].parent = index;
        nodes_[static_cast<std::size_t>(right)].parent = index;
    } else {
        for (std::int32_t i = first; i < last; ++i) leaf_of_[static_cast<std::size_t>(i)] = index;
    }
    return index;
}

Eigen::Index Polyline::segment_of(double s) const {
    if (!bucket_segment_.empty() && std::isfinite(s)) {
        // Dense polylines: start in the arc-length bucket, then step to the same
        // answer as the binary search below.
        const double fb = std::clamp(s * bucket_scale_, 0.0, static_cast<double>(bucket_segment_.size() - 1));
        return detail::step_to_segment(arc_lengths_, n_segments() - 1, s, bucket_segment_[static_cast<std::size_t>(fb)]);
    }
    const double* begin = arc_lengths_.data() + 1;
    const double* end = arc_lengths_.data() + arc_lengths_.size();
    const auto k = static_cast<Eigen::Index>(std::lower_bound(begin, end, s) - begin);
    return std::min(k, n_segments() - 1);
}

Vec2 Polyline::point(double s, Eigen::Index near) const {
    if (!std::isfinite(s)) return point(s);
    const Eigen::Index k = detail::step_to_segment(arc_lengths_, n_segments() - 1, s, near);
    const double along = s - arc_lengths_[k];
    return vertices_.row(k).transpose() + along * directions_.row(k).transpose();
}

Vec2 Polyline::point(double s) const {
    const Eigen::Index k = segment_of(s);
    const double along = s - arc_lengths_[k];
    return vertices_.row(k).transpose() + along * directions_.row(k).transpose();
}

Vec2 Polyline::tangent(double s) const { return directions_.row(segment_of(s)).transpose(); }

double Polyline::heading(double s) const {
    const Eigen::Index k = segment_of(s);
    return std::atan2(directions_(k, 1), directions_(k, 0));
}

Pose Polyline::pose(double s) const {
    const Eigen::Index k = segment_of(s);
    const double along = s - arc_lengths_[k];
    return {vertices_.row(k).transpose() + along * directions_.row(k).transpose(),
            std::atan2(directions_(k, 1), directions_(k, 0))};
}

Polyline::Prefix Polyline::prefix(double s_max) const {
    const double s = std::clamp(s_max, 0.0, length());
    const Eigen::Index k = segment_of(s);
    const double usable = std::clamp(s - arc_lengths_[k], 0.0, segment_lengths_[k]);
    return {s, k, usable, 0.0};
}

double Polyline::segment_distance2(const Vec2& p, Eigen::Index i, double usable, double* t) const {
    const double ax = vertices_(i, 0), ay = vertices_(i, 1);
    const double dx = directions_(i, 0), dy = directions_(i, 1);
    const double px = p.x() - ax, py = p.y() - ay;
    const double along = std::clamp(px * dx + py * dy, 0.0, usable);
    const double ex = px - along * dx, ey = py - along * dy;
    *t = along;
    return ex * ex + ey * ey;
}

NearestPoint Polyline::nearest(const Vec2& p, double s_max, Eigen::Index hint) const {
    return nearest(p, prefix(s_max), hint);
}

NearestPoint Polyline::nearest(const Vec2& p, const Prefix& pre, Eigen::Index hint) const {
    const Eigen::Index last = pre.last_segment;
    auto usable = [&](Eigen::Index i) { return i == last ? pre.last_length : segment_lengths_[i]; };

    double best = std::numeric_limits<double>::infinity();
    double best_t = 0.0;
    Eigen::Index best_i = 0;
    // Ties go to the smaller segment index, so the answer does not depend on
    // the visiting order (and so not on the hint or on segments past s_max).
    auto consider = [&](Eigen::Index i) {
        double t;
        const double d2 = segment_distance2(p, i, usable(i), &t);
        if (d2 < best || (d2 == best && i < best_i)) {
            best = d2;
            best_t = t;
            best_i = i;
        }
    };
    // Search a subtree depth-first, nearer child first. Each stack entry keeps
    // its bound so a node is bounded once; a fixed-size stack suffices since
    // the tree is balanced (depth <= 64 for any 32-bit segment count).
    struct Entry {
        std::int32_t node;
        double bound2;
    };
    auto search = [&](std::int32_t root, double root_bound2) {
        Entry stack[128];
        int top = 0;
        stack[top++] = {root, root_bound2};
        while (top > 0) {
            const Entry entry = stack[--top];
            if (entry.bound2 > best) continue;
            const Node& node = nodes_[static_cast<std::size_t>(entry.node)];
            if (node.first > last) continue;
            if (node.left < 0) {
                const Eigen::Index end = std::min<Eigen::Index>(node.last - 1, last);
                for (Eigen::Index i = node.first; i <= end; ++i) consider(i);
                continue;
            }
            const Node& l = nodes_[static_cast<std::size_t>(node.left)];
            const Node& r = nodes_[static_cast<std::size_t>(node.right)];
            // The right child holds later segments: skip it whole past the prefix.
            const double dl = node_bound2(l, p, best);
            const double dr = r.first > last ? std::numeric_limits<double>::infinity() : node_bound2(r, p, best);
            if (dl <= dr) {
                if (dr <= best) stack[top++] = {node.right, dr};
                stack[top++] = {node.left, dl};
            } else {
                stack[top++] = {node.left, dl};
                stack[top++] = {node.right, dr};
            }
        }
    };

    if (hint < 0 || hint > last) {
        search(0, 0.0);
    } else {
        // Coherent queries: start in the hint's leaf, then climb to the root
        // and search each sibling subtree that the best distance cannot rule
        // out. Every segment lies in the leaf or in exactly one such sibling,
        // so this is exact; it needs one bound per level instead of two.
        std::int32_t node = leaf_of_[static_cast<std::size_t>(hint)];
        search(node, 0.0);
        while (nodes_[static_cast<std::size_t>(node)].parent >= 0) {
            const std::int32_t parent = nodes_[static_cast<std::size_t>(node)].parent;
            const Node& pn = nodes_[static_cast<std::size_t>(parent)];
            const std::int32_t sibling = pn.left == node ? pn.right : pn.left;
            const Node& sn = nodes_[static_cast<std::size_t>(sibling)];
            if (sn.first <= last) {
                const double b = node_bound2(sn, p, best);
                if (b <= best) search(sibling, b);
            }
            node = parent;
        }
    }
    return {std::sqrt(best), best, arc_lengths_[best_i] + best_t, best_i};
}

void Polyline::distances(const Prefix& pre, const double* xs, const double* ys, Eigen::Index count,
                         double* out, Eigen::Index* hint) const {
    if (pre.last_segment + 1 > kScanSegments) {
        const Run run{xs, ys, count, out, hint};
        distances(pre, &run, 1);
        return;
    }
    for (Eigen::Index j = 0; j < count; ++j) out[j] = std::numeric_limits<double>::infinity();
    for (Eigen::Index i = 0; i <= pre.last_segment; ++i) {
        const double ax = vertices_(i, 0), ay = vertices_(i, 1), dx = directions_(i, 0), dy = directions_(i, 1);
        const double usable = i == pre.last_segment ? pre.last_length : segment_lengths_[i];
        // Same arithmetic as segment_distance2, so the minimum is the same number.
        for (Eigen::Index j = 0; j < count; ++j) {
            const double px = xs[j] - ax, py = ys[j] - ay;
            double along = px * dx + py * dy;
            along = along < 0.0 ? 0.0 : along;
            along = usable < along ? usable : along;
            const double ex = px - along * dx, ey = py - along * dy;
            const double d2 = ex * ex + ey * ey;
            out[j] = d2 < out[j] ? d2 : out[j];
        }
    }
    for (Eigen::Index j = 0; j < count; ++j) out[j] = std::sqrt(out[j]);
}

void Polyline::distances(const Prefix& pre, const Run* runs, int n_runs) const {
    if (n_runs < 0 || n_runs > kMaxRuns) throw std::invalid_argument("distances: 0 to kMaxRuns runs");
    if (pre.last_segment + 1 > kScanSegments) {
        if (distance_mode() == DistanceMode::Certified) {
            clearance_index().distances(*this, pre, runs, n_runs);
            return;
        }
        // The hierarchy alone, each point's answer the next one's hint.
        for (int r = 0; r < n_runs; ++r) {
            const Run& run = runs[r];
            Eigen::Index h = run.hint ? *run.hint : -1;
            for (Eigen::Index j = 0; j < run.count; ++j) {
                const NearestPoint np = nearest(Vec2(run.xs[j], run.ys[j]), pre.s_max, h);
                run.out[j] = np.distance;
                if (j == 0 && run.hint) *run.hint = np.segment;
                h = np.segment;
            }
        }
        return;
    }
    for (int r = 0; r < n_runs; ++r) distances(pre, runs[r].xs, runs[r].ys, runs[r].count, runs[r].out, runs[r].hint);
}

Polyline::Prefix Polyline::prepare(double s_max) const {
    Prefix pre = prefix(s_max);
    if (clearance_ && pre.last_segment + 1 > kScanSegments && distance_mode() == DistanceMode::Certified)
        pre.end_clearance = clearance_index().end_clearance(*this, pre);
    return pre;
}

bool Polyline::certified_distance(const Vec2& p, double s_max, Eigen::Index* hint, double* distance) const {
    if (!clearance_ || *hint < 0) return false;
    const detail::ClearanceIndex& index = clearance_index();
    Prefix pre = prefix(s_max);
    pre.end_clearance = index.end_clearance(*this, pre);
    double d2;
    if (!index.certified(*this, p, pre, hint, &d2)) return false;
    *distance = std::sqrt(d2);
    return true;
}

double Polyline::segment_clearance(Eigen::Index i, int side) const {
    return clearance_ ? clearance_index().segment_clearance(i, side) : 0.0;
}

double Polyline::vertex_clearance(Eigen::Index i) const {
    return clearance_ ? clearance_index().vertex_clearance(i) : 0.0;
}

double Polyline::distance(const Vec2& p, double s_max, Eigen::Index* hint) const {
    const NearestPoint np = nearest(p, s_max, hint ? *hint : -1);
    if (hint) *hint = np.segment;
    return np.distance;
}

}  // namespace catsim
