// A bounding-volume hierarchy over the segments of a polyline in R^D, for exact
// distances from points to a prefix of it (method.md sections 3 and 7). Internal
// to the core.
//
// Written for any dimension D and used by Polyline3 (D = 3). It is the same
// method as the planar Polyline's hierarchy (cpp/src/centerline.cpp): nodes
// over contiguous runs of segments, each bounded by an axis-aligned box and a
// capsule (the chord of the run inflated by the largest distance of its
// vertices from the chord); a prefix is an index cut; the search is
// depth-first, nearer child first, or, from a hint, from the hint's leaf
// upwards. The segment distance has the planar one's arithmetic with the extra
// coordinate added last, so at D = 2, and on points of a plane z = const at
// D = 3, it gives the planar hierarchy's numbers to the bit (tested in
// cpp/tests/test_polyline3.cpp). The planar Polyline keeps its own copy, which
// its certified clearance index is tied to.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

#include <Eigen/Core>

namespace catsim::detail {

template <int D>
class SegmentHierarchy {
public:
    using Vec = Eigen::Matrix<double, D, 1>;
    using Points = Eigen::Matrix<double, Eigen::Dynamic, D, Eigen::RowMajor>;

    struct Nearest {
        double d2 = std::numeric_limits<double>::infinity();
        double t = 0.0;  // position along the segment
        Eigen::Index segment = 0;
    };

    // A node bounds its run of segments by a box and by a capsule: every point of
    // the run is within `radius` of the chord from `origin` along `unit`.
    struct Node {
        std::array<double, D> lo, hi;        // box
        std::array<double, D> origin, unit;  // chord start and unit direction
        double chord_len, radius;
        std::int32_t first, last;  // segment range [first, last)
        std::int32_t left, right;  // children, -1 for a leaf
        std::int32_t parent;       // -1 for the root
    };

    SegmentHierarchy() = default;
    // vertices (N, D), directions (N - 1, D) unit, lengths (N - 1): owned by the caller,
    // which must outlive the hierarchy and not move them.
    void build(const Points* vertices, const Points* directions, const Eigen::VectorXd* lengths) {
        vertices_ = vertices;
        directions_ = directions;
        lengths_ = lengths;
        const auto ns = static_cast<std::int32_t>(vertices->rows() - 1);
        nodes_.clear();
        nodes_.reserve(static_cast<std::size_t>(2 * (ns / kLeafSize + 1)));
        leaf_of_.assign(static_cast<std::size_t>(ns), 0);
        build_node(0, ns);
    }

    std::size_t n_nodes() const { return nodes_.size(); }

    // Squared distance from p to segment i limited to length `usable`; t = position along it.
    double segment_distance2(const Vec& p, Eigen::Index i, double usable, double* t) const {
        double pv[D];
        double along = 0.0;
        for (int c = 0; c < D; ++c) {
            pv[c] = p[c] - (*vertices_)(i, c);
            along += pv[c] * (*directions_)(i, c);
        }
        along = std::clamp(along, 0.0, usable);
        double d2 = 0.0;
        for (int c = 0; c < D; ++c) {
            const double e = pv[c] - along * (*directions_)(i, c);
            d2 += e * e;
        }
        *t = along;
        return d2;
    }

    // Nearest point of the prefix whose last segment is `last` (cut to
    // `last_length`). Ties go to the smaller segment index, so the answer does
    // not depend on the hint.
    Nearest nearest(const Vec& p, Eigen::Index last, double last_length, Eigen::Index hint) const {
        Nearest best;
        auto usable = [&](Eigen::Index i) { return i == last ? last_length : (*lengths_)[i]; };
        auto consider = [&](Eigen::Index i) {
            double t;
            const double d2 = segment_distance2(p, i, usable(i), &t);
            if (d2 < best.d2 || (d2 == best.d2 && i < best.segment)) best = {d2, t, i};
        };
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
                if (entry.bound2 > best.d2) continue;
                const Node& node = nodes_[static_cast<std::size_t>(entry.node)];
                if (node.first > last) continue;
                if (node.left < 0) {
                    const Eigen::Index end = std::min<Eigen::Index>(node.last - 1, last);
                    for (Eigen::Index i = node.first; i <= end; ++i) consider(i);
                    continue;
                }
                const Node& l = nodes_[static_cast<std::size_t>(node.left)];
                const Node& r = nodes_[static_cast<std::size_t>(node.right)];
                const double dl = bound2(l, p, best.d2);
                const double dr = r.first > last ? std::numeric_limits<double>::infinity() : bound2(r, p, best.d2);
                if (dl <= dr) {
                    if (dr <= best.d2) stack[top++] = {node.right, dr};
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
            // From the hint's leaf up to the root, searching each sibling that the
            // best distance so far cannot rule out: every segment is in the leaf
            // or in exactly one such sibling, so this is exact.
            std::int32_t node = leaf_of_[static_cast<std::size_t>(hint)];
            search(node, 0.0);
            while (nodes_[static_cast<std::size_t>(node)].parent >= 0) {
                const std::int32_t parent = nodes_[static_cast<std::size_t>(node)].parent;
                const Node& pn = nodes_[static_cast<std::size_t>(parent)];
                const std::int32_t sibling = pn.left == node ? pn.right : pn.left;
                const Node& sn = nodes_[static_cast<std::size_t>(sibling)];
                if (sn.first <= last) {
                    const double b = bound2(sn, p, best.d2);
                    if (b <= best.d2) search(sibling, b);
                }
                node = parent;
            }
        }
        return best;
    }

    // Visits every segment of every node that `keep(node)` does not rule out:
    // leaf(i) for each of its segments.
    template <class Keep, class Leaf>
    void traverse(Keep&& keep, Leaf&& leaf) const {
        std::int32_t stack[128];
        int top = 0;
        stack[top++] = 0;
        while (top > 0) {
            const Node& node = nodes_[static_cast<std::size_t>(stack[--top])];
            if (!keep(node)) continue;
            if (node.left < 0) {
                for (std::int32_t i = node.first; i < node.last; ++i) leaf(static_cast<Eigen::Index>(i));
                continue;
            }
            stack[top++] = node.right;
            stack[top++] = node.left;
        }
    }

    // Best first: nodes in increasing order of bound(node) (a lower bound of what
    // their segments can contribute), leaf(i) for the segments of each leaf,
    // stopping at the first node whose bound is >= `limit` (which leaf() may lower).
    template <class Bound, class Leaf>
    void best_first(Bound&& bound, Leaf&& leaf, const double& limit) const {
        std::vector<std::pair<double, std::int32_t>> heap;
        auto later = [](const auto& a, const auto& b) { return a.first > b.first; };
        heap.emplace_back(bound(nodes_[0]), 0);
        while (!heap.empty()) {
            std::pop_heap(heap.begin(), heap.end(), later);
            const auto [b, index] = heap.back();
            heap.pop_back();
            if (!(b < limit)) break;
            const Node& node = nodes_[static_cast<std::size_t>(index)];
            if (node.left < 0) {
                for (std::int32_t i = node.first; i < node.last; ++i) leaf(static_cast<Eigen::Index>(i));
                continue;
            }
            for (const std::int32_t child : {node.left, node.right}) {
                const double cb = bound(nodes_[static_cast<std::size_t>(child)]);
                if (cb < limit) {
                    heap.emplace_back(cb, child);
                    std::push_heap(heap.begin(), heap.end(), later);
                }
            }
        }
    }

private:
    static constexpr std::int32_t kLeafSize = 8;


    static double capsule_gap(const Node& n, const Vec& p) {
        double pv[D];
        double t = 0.0;
        for (int c = 0; c < D; ++c) {
            pv[c] = p[c] - n.origin[static_cast<std::size_t>(c)];
            t += pv[c] * n.unit[static_cast<std::size_t>(c)];
        }
        t = std::clamp(t, 0.0, n.chord_len);
        double e2 = 0.0;
        for (int c = 0; c < D; ++c) {
            const double e = pv[c] - t * n.unit[static_cast<std::size_t>(c)];
            e2 += e * e;
        }
        return std::sqrt(e2);
    }

    // Squared lower bound on the distance from p to any segment of the node: the
    // box, and the capsule where the box alone would not prune against best2.
    static double bound2(const Node& n, const Vec& p, double best2) {
        double box = 0.0;
        for (int c = 0; c < D; ++c) {
            const auto u = static_cast<std::size_t>(c);
            const double d = std::max({n.lo[u] - p[c], 0.0, p[c] - n.hi[u]});
            box += d * d;
        }
        if (box > best2) return box;
        const double gap = std::max(0.0, capsule_gap(n, p) - n.radius);
        return std::max(box, gap * gap);
    }

    std::int32_t build_node(std::int32_t first, std::int32_t last) {
        const auto index = static_cast<std::int32_t>(nodes_.size());
        Node node{};
        node.first = first;
        node.last = last;
        const auto block = vertices_->middleRows(first, last - first + 1);
        for (int c = 0; c < D; ++c) {
            const auto u = static_cast<std::size_t>(c);
            node.lo[u] = block.col(c).minCoeff();
            node.hi[u] = block.col(c).maxCoeff();
            node.origin[u] = (*vertices_)(first, c);
        }
        node.left = node.right = -1;
        node.parent = -1;
        double len2 = 0.0;
        for (int c = 0; c < D; ++c) {
            const double d = (*vertices_)(last, c) - node.origin[static_cast<std::size_t>(c)];
            len2 += d * d;
        }
        node.chord_len = std::sqrt(len2);
        for (int c = 0; c < D; ++c) {
            const auto u = static_cast<std::size_t>(c);
            node.unit[u] = node.chord_len > 0 ? ((*vertices_)(last, c) - node.origin[u]) / node.chord_len
                                              : (c == 0 ? 1.0 : 0.0);
        }
        // Distance to the chord is convex along a straight piece: the farthest
        // point of the run from it is one of its vertices.
        double radius = 0.0;
        for (std::int32_t i = first; i <= last; ++i)
            radius = std::max(radius, capsule_gap(node, vertices_->row(i).transpose()));
        node.radius = radius * (1.0 + 1e-12) + 1e-300;  // rounding must never make the bound too tight
        nodes_.push_back(node);
        if (last - first > kLeafSize) {
            const std::int32_t mid = first + (last - first) / 2;
            const std::int32_t left = build_node(first, mid);
            const std::int32_t right = build_node(mid, last);
            nodes_[static_cast<std::size_t>(index)].left = left;
            nodes_[static_cast<std::size_t>(index)].right = right;
            nodes_[static_cast<std::size_t>(left)].parent = index;
            nodes_[static_cast<std::size_t>(right)].parent = index;
        } else {
            for (std::int32_t i = first; i < last; ++i) leaf_of_[static_cast<std::size_t>(i)] = index;
        }
        return index;
    }

    const Points* vertices_ = nullptr;
    const Points* directions_ = nullptr;
    const Eigen::VectorXd* lengths_ = nullptr;
    std::vector<Node> nodes_;
    std::vector<std::int32_t> leaf_of_;
};

}  // namespace catsim::detail
