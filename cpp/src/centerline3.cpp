// Polyline3 (cpp/include/catsim/centerline3.hpp): construction, parallel-
// transport frames, arc-length queries, and distances with the tube
// certificate. (About 500 lines: the certificate's proof, its clearances and its
// query read the polyline's own arrays, so they stay with it.)
#include "catsim/centerline3.hpp"
#include "catsim/lumen.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <array>
#include <limits>
#include <mutex>
#include <stdexcept>
#include <string>

#include "segment_hierarchy.hpp"
#include "segment_search.hpp"

namespace catsim {

namespace {
// 1 + t_a . t_b at or below this is a reversal (a turn within about 1.4e-6 rad
// of 180 degrees, whose rotation axis is not determined).
constexpr double kReversal = 1e-12;
// The default start frame fits a plane to the vertices within this arc length
// past the first vertex off the first segment's line (method.md section 7:
// "the first centimetres").
constexpr double kPlaneWindow = 0.02;  // m

Vec3 unit_orthogonal(const Vec3& v, const Vec3& t) {
    const Vec3 w = v - v.dot(t) * t;
    return w / w.norm();
}
}  // namespace

Polyline3::Polyline3(Points3d vertices, std::optional<Vec3> reference_normal) : vertices_(std::move(vertices)) {
    const Eigen::Index n = vertices_.rows();
    if (n < 2) throw std::invalid_argument("a polyline needs at least 2 vertices, got " + std::to_string(n));
    if (n > std::numeric_limits<std::int32_t>::max() / 4)
        throw std::invalid_argument("polyline has too many vertices");
    if (!vertices_.allFinite()) throw std::invalid_argument("polyline vertices must be finite");
    directions_.resize(n - 1, 3);
    segment_lengths_.resize(n - 1);
    arc_lengths_.resize(n);
    arc_lengths_[0] = 0.0;
    for (Eigen::Index i = 0; i + 1 < n; ++i) {
        const Vec3 d = (vertices_.row(i + 1) - vertices_.row(i)).transpose();
        if (d.x() == 0.0 && d.y() == 0.0 && d.z() == 0.0)
            throw std::invalid_argument("polyline vertices " + std::to_string(i) + " and " + std::to_string(i + 1) +
                                        " coincide (a zero-length segment)");
        // The planar polyline's arithmetic: sqrt(x^2 + y^2) with z^2 added last.
        const double len2 = d.x() * d.x() + d.y() * d.y() + d.z() * d.z();
        const double len = std::sqrt(len2);
        if (!std::isfinite(len2) || !(len2 > 0.0))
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
        double ext2 = 0.0;
        for (int c = 0; c < 3; ++c) {
            const double w = vertices_.col(c).maxCoeff() - vertices_.col(c).minCoeff();
            ext2 += w * w;
        }
        if (!std::isfinite(ext2))
            throw std::invalid_argument("vertices span too large a range: squared distances would overflow");
        extent_ = std::sqrt(ext2);
        // Rounding of coordinates and distances is a few ulps of the largest
        // coordinate: 1e-9 of it and of the extent bounds it many times over.
        scan_margin_ = 1e-9 * (extent_ + vertices_.cwiseAbs().maxCoeff());
    }
    for (Eigen::Index k = 1; k + 1 < n; ++k) {
        const double c = directions_.row(k - 1).dot(directions_.row(k));
        if (1.0 + c <= kReversal)
            throw std::invalid_argument("the path reverses at vertex " + std::to_string(k) +
                                        " (the segments before and after it point in opposite directions)");
    }
    build_frames(reference_normal);
    if (n - 1 > kScanSegments) {
        // Buckets of equal arc length, one per segment: bucket b starts in
        // segment bucket_segment_[b] (segment_of's binary-search answer).
        const Eigen::Index ns = n - 1;
        bucket_scale_ = static_cast<double>(ns) / length();
        bucket_segment_.resize(static_cast<std::size_t>(ns));
        Eigen::Index k = 0;
        for (Eigen::Index b = 0; b < ns; ++b) {
            const double s = static_cast<double>(b) / bucket_scale_;
            while (k < ns - 1 && arc_lengths_[k + 1] < s) ++k;
            bucket_segment_[static_cast<std::size_t>(b)] = static_cast<std::int32_t>(k);
        }
    }
    hierarchy_ = std::make_unique<detail::SegmentHierarchy<3>>();
    hierarchy_->build(&vertices_, &directions_, &segment_lengths_);
    build_plane();
}

// --------------------------------------------------------------------------- planar paths
//
// A polyline whose vertices lie within h = plane_deviation_ <= kPlaneTolerance *
// extent of a plane P keeps the planar Polyline of its in-plane coordinates
// q_i = R (v_i - c) (R: rows u, v, n with n the unit normal of P, c a point of
// P; a rotation, det R = u . (v x n) = 1). Claim: for every point p and prefix,
// |d(p) - sqrt(d2(q)^2 + q_z^2)| <= h, with q = R (p - c), d the distance to
// the 3D prefix and d2 the planar polyline's distance of (q_x, q_y) to the
// planar prefix ending at the image of the 3D prefix's end.
// Proof. The distance is invariant under the rigid motion p -> R (p - c). Let
// pi drop the third coordinate: the planar prefix, set at z = 0, is pi of the
// rotated 3D prefix (pi is affine, so it maps segment k's point at length u to
// the planar segment k's point at length u |pi(d_k)| / |d_k|, planar_arc), and
// every point x of the rotated prefix is within |x_z| <= h of pi(x) (x is a
// convex combination of two vertices, each within h). So the two prefixes are
// within Hausdorff distance h, and distances to them differ by at most h.
// The distance of q to a set in the plane z = 0 is sqrt(d2^2 + q_z^2)
// (Pythagoras: q - y = (q_xy - y_xy, q_z) for every y in that plane).
// For a plane z = const the vertices are in it exactly (h = 0, R = I, no
// arithmetic on x, y): runs of points in the plane get d2 itself, which is the
// hierarchy's value to the bit; such paths send points off the plane the 3D way,
// as before. Rounding of R (orthonormal to a few ulps) and of q adds a few
// ulps of |p - c|.

void Polyline3::build_plane() {
    const Eigen::Index n = n_vertices();
    const double z0 = vertices_(0, 2);
    if ((vertices_.col(2).array() == z0).all()) {
        Points2d xy = vertices_.leftCols<2>();
        planar_ = std::make_unique<Polyline>(std::move(xy));
        plane_is_z_ = true;
        plane_origin_ = Vec3(0.0, 0.0, z0);
        return;
    }
    const double extent = extent_;
    const Eigen::RowVector3d mean = vertices_.colwise().mean();
    const Eigen::Matrix<double, Eigen::Dynamic, 3> centred = vertices_.rowwise() - mean;
    const Eigen::SelfAdjointEigenSolver<Mat3> eig(centred.transpose() * centred);
    if (eig.info() != Eigen::Success) return;
    const Vec3 normal = eig.eigenvectors().col(0).normalized();  // smallest eigenvalue
    const Vec3 major = eig.eigenvectors().col(2);
    const Vec3 u = (major - major.dot(normal) * normal).normalized();
    Mat3 r;
    r.row(0) = u.transpose();
    r.row(1) = normal.cross(u).transpose();
    r.row(2) = normal.transpose();
    const Points3d q = centred * r.transpose();  // rows R (v_i - c)
    const double deviation = q.col(2).cwiseAbs().maxCoeff();
    if (!(deviation <= kPlaneTolerance * extent)) return;
    std::unique_ptr<Polyline> flat;
    try {
        flat = std::make_unique<Polyline>(Points2d(q.leftCols<2>()));
    } catch (const std::invalid_argument&) {
        return;  // a segment (nearly) along the normal: no planar path
    }
    for (Eigen::Index k = 0; k + 1 < n; ++k) {
        const double flat_length = flat->arc_lengths()[k + 1] - flat->arc_lengths()[k];
        if (!(flat_length >= 0.5 * segment_lengths_[k])) return;
    }
    planar_ = std::move(flat);
    plane_rotation_ = r;
    plane_origin_ = mean.transpose();
    plane_deviation_ = deviation;
    window_slack_ = 2.0 * deviation + 1e-13 * extent;
}

double Polyline3::planar_arc(Eigen::Index k, double usable) const {
    const Eigen::VectorXd& a = planar_->arc_lengths();
    return a[k] + usable * ((a[k + 1] - a[k]) / segment_lengths_[k]);
}

void Polyline3::planar_runs(const Prefix& pre, const Run* runs, int n_runs) const {
    // In-plane coordinates of every run, then plane_distances.
    Eigen::Index total = 0;
    for (int r = 0; r < n_runs; ++r) total += runs[r].count;
    thread_local std::vector<double> buffer;
    buffer.resize(static_cast<std::size_t>(3 * total));
    Run rotated[kMaxRuns];
    double* next = buffer.data();
    const Mat3& m = plane_rotation_;
    const double cx = plane_origin_.x(), cy = plane_origin_.y(), cz = plane_origin_.z();
    for (int r = 0; r < n_runs; ++r) {
        const Run& run = runs[r];
        double* qx = next;
        double* qy = next + run.count;
        double* qz = next + 2 * run.count;
        next += 3 * run.count;
        for (Eigen::Index j = 0; j < run.count; ++j) {
            const double x = run.xs[j] - cx, y = run.ys[j] - cy, z = run.zs[j] - cz;
            qx[j] = m(0, 0) * x + m(0, 1) * y + m(0, 2) * z;
            qy[j] = m(1, 0) * x + m(1, 1) * y + m(1, 2) * z;
            qz[j] = m(2, 0) * x + m(2, 1) * y + m(2, 2) * z;
        }
        rotated[r] = {qx, qy, qz, run.count, run.out, run.hint};
    }
    plane_distances(pre, rotated, n_runs);
}

void Polyline3::plane_distances(const Prefix& pre, const Run* runs, int n_runs) const {
    if (!is_tilted_plane()) throw std::logic_error("plane_distances: the path is not in a tilted plane");
    if (n_runs < 0 || n_runs > kMaxRuns) throw std::invalid_argument("distances: 0 to kMaxRuns runs");
    // sqrt(d2^2 + q_z^2), d2 the planar polyline's distance of (q_x, q_y) (see above).
    Polyline::Run flat[kMaxRuns] = {};
    for (int r = 0; r < n_runs; ++r) flat[r] = {runs[r].xs, runs[r].ys, runs[r].count, runs[r].out, runs[r].hint};
    planar_->distances(pre.planar, flat, n_runs);
    for (int r = 0; r < n_runs; ++r) {
        const double* qz = runs[r].zs;
        double* out = runs[r].out;
        for (Eigen::Index j = 0; j < runs[r].count; ++j) out[j] = std::sqrt(out[j] * out[j] + qz[j] * qz[j]);
    }
}

Polyline3::~Polyline3() = default;

void Polyline3::set_radii(Eigen::VectorXd radii) {
    detail::check_radii(radii, n_vertices());
    radii_ = std::move(radii);
}

bool Polyline3::nearest_in_window(const Prefix& pre, const Vec3& p, double distance, Eigen::Index hint,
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
        const double d2 = hierarchy_->segment_distance2(p, k, usable(k), &t);
        // (On a tilted plane `distance` came through the planar index: within
        // window_slack_ of the exact one, see above; a segment that near it is taken.)
        if (std::abs(std::sqrt(d2) - distance) <= window_slack_) {  // 0: exactly
            *out = {distance, d2, arc_lengths_[k] + t, k};
            return true;
        }
    }
    return false;
}

double Polyline3::radius_on(Eigen::Index k, double s) const {
    if (!has_radii()) throw std::logic_error("this polyline has no radii");
    return detail::lumen_radius(radii_, arc_lengths_, segment_lengths_, k, s);
}

Mat3 Polyline3::default_start_frame() const {
    const Vec3 t0 = directions_.row(0).transpose();
    Vec3 normal;
    const Eigen::Index n = n_vertices();
    if ((vertices_.col(2).array() == vertices_(0, 2)).all()) {
        normal = Vec3::UnitZ();  // the planar embedding, exactly
    } else {
        // First vertex off the first segment's line (relative tolerance).
        const Vec3 v0 = vertices_.row(0).transpose();
        Eigen::Index off = -1;
        for (Eigen::Index k = 2; k < n && off < 0; ++k) {
            const Vec3 r = vertices_.row(k).transpose() - v0;
            if (r.cross(t0).norm() > 1e-9 * r.norm()) off = k;
        }
        if (off < 0) {
            // A straight path: no plane. Take z (or y for a path along z) as the normal.
            normal = std::abs(t0.z()) < 1.0 - 1e-9 ? Vec3::UnitZ() : Vec3::UnitY();
        } else {
            const double window = arc_lengths_[off] + kPlaneWindow;
            Eigen::Index last = off;
            while (last + 1 < n && arc_lengths_[last + 1] <= window) ++last;
            const auto block = vertices_.topRows(last + 1);
            const Eigen::RowVector3d mean = block.colwise().mean();
            const Eigen::Matrix<double, Eigen::Dynamic, 3> centred = block.rowwise() - mean;
            const Mat3 cov = centred.transpose() * centred;
            const Eigen::SelfAdjointEigenSolver<Mat3> eig(cov);
            normal = eig.eigenvectors().col(0);  // smallest eigenvalue
            // A fixed orientation: +z, else +y, else +x.
            const double key = std::abs(normal.z()) > 1e-12 ? normal.z()
                               : std::abs(normal.y()) > 1e-12 ? normal.y()
                                                               : normal.x();
            if (key < 0) normal = -normal;
            if (normal.cross(t0).norm() < 1e-9)  // the plane is normal to t0: fall back
                normal = std::abs(t0.z()) < 1.0 - 1e-9 ? Vec3::UnitZ() : Vec3::UnitY();
        }
    }
    Mat3 f;
    f.col(2) = t0;
    if (normal == Vec3::UnitZ() && t0.z() == 0.0) {
        f.col(0) = Vec3(-t0.y(), t0.x(), 0.0);
        f.col(1) = Vec3::UnitZ();
    } else {
        f.col(1) = unit_orthogonal(normal, t0);
        f.col(0) = f.col(1).cross(t0);
    }
    return f;
}

void Polyline3::build_frames(const std::optional<Vec3>& reference_normal) {
    Mat3 f;
    const Vec3 t0 = directions_.row(0).transpose();
    if (reference_normal) {
        const Vec3& r = *reference_normal;
        if (!r.allFinite()) throw std::invalid_argument("reference_normal must be finite");
        const Vec3 w = r - r.dot(t0) * t0;
        if (!(w.norm() > 1e-9 * r.norm()))
            throw std::invalid_argument("reference_normal is parallel to the first tangent of the path");
        f.col(2) = t0;
        f.col(0) = w / w.norm();
        f.col(1) = t0.cross(f.col(0));
    } else {
        f = default_start_frame();
    }
    frames_.resize(static_cast<std::size_t>(n_segments()));
    frames_[0] = f;
    for (Eigen::Index k = 1; k < n_segments(); ++k) {
        const Vec3 a = directions_.row(k - 1).transpose(), b = directions_.row(k).transpose();
        const Mat3& prev = frames_[static_cast<std::size_t>(k - 1)];
        // The smallest rotation taking a to b, applied to e1:
        // R x = x + v x x + v x (v x x) / (1 + c), v = a x b, c = a . b.
        const Vec3 v = a.cross(b);
        const double c = a.dot(b);
        const Vec3 x = prev.col(0);
        const Vec3 vx = v.cross(x);
        Vec3 e1 = x + vx + v.cross(vx) / (1.0 + c);
        // Re-orthonormalise against the new tangent (no drift along long paths).
        e1 = unit_orthogonal(e1, b);
        Mat3 g;
        g.col(0) = e1;
        g.col(1) = b.cross(e1);
        g.col(2) = b;
        frames_[static_cast<std::size_t>(k)] = g;
    }
}

Eigen::Index Polyline3::segment_of(double s) const {
    if (!bucket_segment_.empty() && std::isfinite(s)) {
        // Dense polylines: start in the arc-length bucket, then step to the
        // binary search's answer (as the planar Polyline does).
        const double fb = std::clamp(s * bucket_scale_, 0.0, static_cast<double>(bucket_segment_.size() - 1));
        return detail::step_to_segment(arc_lengths_, n_segments() - 1, s, bucket_segment_[static_cast<std::size_t>(fb)]);
    }
    const double* begin = arc_lengths_.data() + 1;
    const double* end = arc_lengths_.data() + arc_lengths_.size();
    const auto k = static_cast<Eigen::Index>(std::lower_bound(begin, end, s) - begin);
    return std::min(k, n_segments() - 1);
}

Vec3 Polyline3::point(double s, Eigen::Index near) const {
    if (!std::isfinite(s)) return point(s);
    const Eigen::Index k = detail::step_to_segment(arc_lengths_, n_segments() - 1, s, near);
    return vertices_.row(k).transpose() + (s - arc_lengths_[k]) * directions_.row(k).transpose();
}

Vec3 Polyline3::point(double s) const {
    const Eigen::Index k = segment_of(s);
    return vertices_.row(k).transpose() + (s - arc_lengths_[k]) * directions_.row(k).transpose();
}

Vec3 Polyline3::tangent(double s) const { return directions_.row(segment_of(s)).transpose(); }

Pose3 Polyline3::pose(double s) const {
    const Eigen::Index k = segment_of(s);
    return {vertices_.row(k).transpose() + (s - arc_lengths_[k]) * directions_.row(k).transpose(),
            frames_[static_cast<std::size_t>(k)]};
}

Polyline3::Prefix Polyline3::prepare(double s_max) const {
    const double s = std::clamp(s_max, 0.0, length());
    const Eigen::Index k = segment_of(s);
    const double usable = std::clamp(s - arc_lengths_[k], 0.0, segment_lengths_[k]);
    Prefix pre{s, k, usable, {}};
    if (planar_) pre.planar = planar_->prepare(plane_is_z_ ? s_max : planar_arc(k, usable));
    // A dense prefix builds the clearances here (once), before any worker thread
    // of an evaluation starts.
    if (!planar_ && k + 1 > kScanSegments && distance_mode() == DistanceMode::Certified) clearances();
    return pre;
}

NearestPoint Polyline3::nearest(const Vec3& p, double s_max, Eigen::Index hint) const {
    return nearest(p, prepare(s_max), hint);
}

NearestPoint Polyline3::nearest(const Vec3& p, const Prefix& pre, Eigen::Index hint) const {
    const auto np = hierarchy_->nearest(p, pre.last_segment, pre.last_length, hint);
    return {std::sqrt(np.d2), np.d2, arc_lengths_[np.segment] + np.t, np.segment};
}

namespace {
// Running minimum and maximum of x[0..count) in four lanes each (independent
// chains the compiler keeps in vector registers), then folded.
void min_max(const double* x, Eigen::Index count, double* lo, double* hi) {
    double a[4] = {x[0], x[0], x[0], x[0]}, b[4] = {x[0], x[0], x[0], x[0]};
    Eigen::Index j = 0;
    for (; j + 4 <= count; j += 4)
        for (int l = 0; l < 4; ++l) {
            a[l] = x[j + l] < a[l] ? x[j + l] : a[l];
            b[l] = x[j + l] > b[l] ? x[j + l] : b[l];
        }
    for (; j < count; ++j) {
        a[0] = x[j] < a[0] ? x[j] : a[0];
        b[0] = x[j] > b[0] ? x[j] : b[0];
    }
    *lo = std::min({a[0], a[1], a[2], a[3]});
    *hi = std::max({b[0], b[1], b[2], b[3]});
}

double max_of(const double* x, Eigen::Index count) {
    double lo, hi;
    min_max(x, count, &lo, &hi);
    return hi;
}
}  // namespace

void Polyline3::scan(const Prefix& pre, const Run& run) const {
    // Segments in the order of their boxes' distance from the run's box, a lower
    // bound of every sample's distance to them; once that bound exceeds the
    // largest distance found so far (by scan_margin_, far more than the rounding
    // of either), no later segment can lower any sample's minimum, and the scan
    // stops. The minimum over the segments scanned is then the minimum over all
    // of them: the same number as a full scan.
    const Eigen::Index count = run.count;
    double* out = run.out;
    for (Eigen::Index j = 0; j < count; ++j) out[j] = std::numeric_limits<double>::infinity();
    if (count == 0) return;
    double lo[3], hi[3];
    min_max(run.xs, count, &lo[0], &hi[0]);
    min_max(run.ys, count, &lo[1], &hi[1]);
    min_max(run.zs, count, &lo[2], &hi[2]);
    const auto ns = static_cast<int>(pre.last_segment + 1);  // <= kScanSegments
    std::array<double, kScanSegments> gap{};
    std::array<int, kScanSegments> order{};
    for (int i = 0; i < ns; ++i) {
        const double usable = i == pre.last_segment ? pre.last_length : segment_lengths_[i];
        double g2 = 0.0;
        for (int c = 0; c < 3; ++c) {
            const double a = vertices_(i, c), b = a + usable * directions_(i, c);
            const double g = std::max({std::min(a, b) - hi[c], 0.0, lo[c] - std::max(a, b)});
            g2 += g * g;
        }
        const double gi = std::sqrt(g2);
        int k = i;  // insertion sort by gap (at most kScanSegments entries)
        for (; k > 0 && gap[static_cast<std::size_t>(k - 1)] > gi; --k) {
            gap[static_cast<std::size_t>(k)] = gap[static_cast<std::size_t>(k - 1)];
            order[static_cast<std::size_t>(k)] = order[static_cast<std::size_t>(k - 1)];
        }
        gap[static_cast<std::size_t>(k)] = gi;
        order[static_cast<std::size_t>(k)] = i;
    }
    // The largest distance so far, recomputed only when a stale (larger) value
    // does not already stop the scan.
    double worst = std::numeric_limits<double>::infinity();
    for (int o = 0; o < ns; ++o) {
        const double bound = gap[static_cast<std::size_t>(o)] - scan_margin_;
        if (o > 0 && !(bound > worst)) worst = std::sqrt(max_of(out, count));
        if (bound > worst) break;
        const int i = order[static_cast<std::size_t>(o)];
        const double ax = vertices_(i, 0), ay = vertices_(i, 1), az = vertices_(i, 2);
        const double dx = directions_(i, 0), dy = directions_(i, 1), dz = directions_(i, 2);
        const double usable = i == pre.last_segment ? pre.last_length : segment_lengths_[i];
        // SegmentHierarchy::segment_distance2's arithmetic, so the minimum is the same number.
        for (Eigen::Index j = 0; j < count; ++j) {
            const double px = run.xs[j] - ax, py = run.ys[j] - ay, pz = run.zs[j] - az;
            double along = px * dx + py * dy + pz * dz;
            along = along < 0.0 ? 0.0 : along;
            along = usable < along ? usable : along;
            const double ex = px - along * dx, ey = py - along * dy, ez = pz - along * dz;
            const double d2 = ex * ex + ey * ey + ez * ez;
            out[j] = d2 < out[j] ? d2 : out[j];
        }
    }
    for (Eigen::Index j = 0; j < count; ++j) out[j] = std::sqrt(out[j]);
}

// --------------------------------------------------------------------------- tube certificate
//
// Claim. Let p have its foot f on segment k (the projection onto k's line lies
// inside the segment) at distance delta = |p - f| <= c_k. Then no segment j
// outside the window |j - k| <= 1 is strictly nearer to p than delta.
//
// Proof. With u = (p - f) / delta, the ball B(p, delta) lies inside the ball
// B(f + c_k u, c_k) (for x in the first, |x - f - c_k u| <= |x - p| + (c_k -
// delta) < c_k). The union of the balls B(f + c u, c) over all feet f on the
// segment and unit u orthogonal to it is the set of points x with
// e(x)^2 + rho(x)^2 < 2 c rho(x), where rho is the distance of x from k's line
// and e its axial distance beyond the segment's ends (0 alongside it): that is
// |x - f - c u|^2 = e^2 + (rho - c)^2 < c^2 for the best f and u. So it
// suffices that every point x of every segment outside the window has
// g(x) = (e^2 + rho^2) / (2 rho) = D(x)^2 / (2 rho(x)) >= c_k, with D(x) the
// distance of x from segment k; c_k is therefore the infimum of g over them.
//
// Stored bound. For segment j, g >= D_kj^2 / (2 max(rho(a_j), rho(b_j))), with
// D_kj the segment-to-segment distance (rho is convex along a segment, so its
// maximum is at an end); collinear continuations (rho = 0) never limit c_k.
// The search visits the hierarchy best first, by a lower bound of g over a
// node (its box's distance from segment k's box bounds D from below; rho at its
// chord's ends plus its capsule radius bounds rho from above; and g >= D / 2
// since rho <= D), and stops at the first node that cannot lower c_k. The
// stored clearance is the bound rounded down by 1e-6 relative (rounding of D
// and rho), capped at a quarter of the path's extent.
//
// Back half. Only directions u with (x - f) . u > 0 can bring x into a ball
// B(f + c u, c): x is in one with u in the half {u . n <= 0} (n a unit normal
// of segment k) iff e^2 + rho^2 < 2 c rho_eff, rho_eff = max over that half of
// w . u, w the radial part of x - a_k (independent of f): |w| if w . n <= 0,
// else |w . m|, m = t x n. rho_eff is a support function of w, hence convex
// along a segment and 1-Lipschitz, and <= rho: the same search with rho_eff
// for rho gives a clearance c_back >= c_k for points p with (p - f) . n < 0.
// n is taken towards what limited c_k, so that the back half, which does not
// face it, usually gets a much larger clearance (the outer side of a bend, and
// the sides out of its plane).
//
// A certified point's distance is the least of the window's three segment
// distances, computed with the hierarchy's arithmetic: the hierarchy's value.

namespace {
// Squared distance between segments [p1, q1] and [p2, q2] (Ericson, Real-Time
// Collision Detection, 5.1.9), and no more than any endpoint-to-segment distance.
double segment_segment2(const Vec3& p1, const Vec3& q1, const Vec3& p2, const Vec3& q2) {
    const Vec3 d1 = q1 - p1, d2 = q2 - p2, r = p1 - p2;
    const double a = d1.dot(d1), e = d2.dot(d2), f = d2.dot(r);
    const double c = d1.dot(r), b = d1.dot(d2), denom = a * e - b * b;
    double s = denom > 0.0 ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
    double t = (b * s + f) / e;
    if (t < 0.0) {
        t = 0.0;
        s = std::clamp(-c / a, 0.0, 1.0);
    } else if (t > 1.0) {
        t = 1.0;
        s = std::clamp((b - c) / a, 0.0, 1.0);
    }
    double best = (p1 + s * d1 - (p2 + t * d2)).squaredNorm();
    auto point_segment2 = [](const Vec3& x, const Vec3& a0, const Vec3& d, double dd) {
        const double u = std::clamp((x - a0).dot(d) / dd, 0.0, 1.0);
        return (x - a0 - u * d).squaredNorm();
    };
    best = std::min({best, point_segment2(p1, p2, d2, e), point_segment2(q1, p2, d2, e),
                     point_segment2(p2, p1, d1, a), point_segment2(q2, p1, d1, a)});
    return best;
}
}  // namespace

void Polyline3::build_clearances() const {
    const Eigen::Index ns = n_segments();
    clearance_.assign(static_cast<std::size_t>(ns), Clearance{});
    // Clearances are capped at a quarter of the extent (as the planar index's):
    // body samples farther than that from the path take the hierarchy.
    const double cap = 0.25 * extent_;
    using Node = detail::SegmentHierarchy<3>::Node;
    for (Eigen::Index k = 0; k < ns; ++k) {
        const Vec3 a = vertices_.row(k).transpose(), b = vertices_.row(k + 1).transpose();
        const Vec3 d = directions_.row(k).transpose();
        const Vec3 lo = a.cwiseMin(b), hi = a.cwiseMax(b);
        auto radial = [&](const Vec3& x) {
            const Vec3 r = x - a;
            return Vec3(r - r.dot(d) * d);
        };
        // The search of one clearance, for a bound `reach` of the reach rho_eff
        // of a point (rho for every direction; see above for the back half).
        auto search = [&](auto&& reach, double* clear, Vec3* limiter) {
            auto consider = [&](Eigen::Index j) {
                if (j >= k - 1 && j <= k + 1) return;
                const Vec3 aj = vertices_.row(j).transpose(), bj = vertices_.row(j + 1).transpose();
                const double r = std::max(reach(aj), reach(bj)) * (1.0 + 1e-12);
                if (r == 0.0) return;  // e.g. on segment k's line: never nearer to a footed point
                const double g = segment_segment2(a, b, aj, bj) / (2.0 * r);
                if (g < *clear) {
                    *clear = g;
                    if (limiter) *limiter = radial(0.5 * (aj + bj));
                }
            };
            // The nearest neighbours outside the window first: they usually set
            // the clearance, and a small one prunes the search.
            for (Eigen::Index j : {k - 2, k + 2, k - 3, k + 3})
                if (j >= 0 && j < ns) consider(j);
            hierarchy_->best_first(
                [&](const Node& node) {
                    // Lower bound of g over the node: D >= its box's distance from
                    // segment k's box; the reach is at most its value at the chord's
                    // ends (it is convex along the chord) plus the capsule radius
                    // (it is 1-Lipschitz); and g >= D / 2 since the reach is <= D.
                    double gap2 = 0.0;
                    for (int c = 0; c < 3; ++c) {
                        const auto u = static_cast<std::size_t>(c);
                        const double g = std::max({node.lo[u] - hi[c], 0.0, lo[c] - node.hi[u]});
                        gap2 += g * g;
                    }
                    const Vec3 o(node.origin[0], node.origin[1], node.origin[2]);
                    const Vec3 e = o + node.chord_len * Vec3(node.unit[0], node.unit[1], node.unit[2]);
                    const double r = (std::max(reach(o), reach(e)) + node.radius) * (1.0 + 1e-12);
                    return std::max(0.5 * std::sqrt(gap2), gap2 / (2.0 * r));
                },
                consider, *clear);
        };
        Clearance& out = clearance_[static_cast<std::size_t>(k)];
        double all = cap;
        Vec3 limiter = Vec3::Zero();
        search([&](const Vec3& x) { return radial(x).norm(); }, &all, &limiter);
        out.all = all * (1.0 - 1e-6);
        out.back = out.all;
        const double ln = limiter.norm();
        if (!(ln > 0.0)) continue;  // nothing limited the clearance: the cap, every way
        // The back half: directions u with u . n <= 0, n towards what limited c_k.
        const Vec3 n = limiter / ln;
        const Vec3 m = d.cross(n);
        double back = cap;
        search(
            [&](const Vec3& x) {
                const Vec3 w = radial(x);
                return w.dot(n) <= 0.0 ? w.norm() : std::abs(w.dot(m));
            },
            &back, nullptr);
        out.back = std::max(out.all, back * (1.0 - 1e-6));
        out.normal = n;
    }
}

const std::vector<Polyline3::Clearance>& Polyline3::clearances() const {
    std::call_once(clearance_once_, [this] { build_clearances(); });
    return clearance_;
}

bool Polyline3::certified(const Vec3& p, const Prefix& pre, Eigen::Index* hint, double* d2_out) const {
    const std::vector<Clearance>& clear = clearances();
    const Eigen::Index last = pre.last_segment;
    Eigen::Index k = std::clamp<Eigen::Index>(*hint, 0, last);
    auto along = [&](Eigen::Index i) {
        return (p.x() - vertices_(i, 0)) * directions_(i, 0) + (p.y() - vertices_(i, 1)) * directions_(i, 1) +
               (p.z() - vertices_(i, 2)) * directions_(i, 2);
    };
    int stepped = 0;  // direction of the last one-segment step (a reversal: a corner's wedge)
    bool found = false;
    for (int it = 0; it < 24 && !found; ++it) {
        const double t = along(k);
        const double usable = k == last ? pre.last_length : segment_lengths_[k];
        if (t < 0.0) {
            if (k == 0 || stepped > 0) return false;
            if (t < -4.0 * segment_lengths_[k]) {
                k = std::min(segment_of(arc_lengths_[k] + t), k - 1);
                stepped = 0;
            } else {
                --k;
                stepped = -1;
            }
        } else if (t > usable) {
            if (k == last || stepped < 0) return false;
            if (t > 4.0 * segment_lengths_[k]) {
                k = std::clamp(segment_of(arc_lengths_[k] + t), k + 1, last);
                stepped = 0;
            } else {
                ++k;
                stepped = 1;
            }
        } else {
            found = true;
        }
    }
    if (!found) return false;
    double t;
    const double usable_k = k == last ? pre.last_length : segment_lengths_[k];
    const double delta2 = hierarchy_->segment_distance2(p, k, usable_k, &t);
    const Clearance& ck = clear[static_cast<std::size_t>(k)];
    double c = ck.all;
    if (delta2 > c * c) {
        // The back half's clearance, for p strictly (by 1e-9) on its side.
        const Vec3 w = p - vertices_.row(k).transpose() - t * directions_.row(k).transpose();
        if (!(w.dot(ck.normal) <= -1e-9 * std::sqrt(delta2))) return false;
        c = ck.back;
        if (!(delta2 <= c * c)) return false;
    }
    double best = delta2;
    for (Eigen::Index j = std::max<Eigen::Index>(0, k - 1); j <= std::min(last, k + 1); ++j) {
        if (j == k) continue;
        const double usable = j == last ? pre.last_length : segment_lengths_[j];
        best = std::min(best, hierarchy_->segment_distance2(p, j, usable, &t));
    }
    *d2_out = best;
    *hint = k;
    return true;
}

bool Polyline3::certified_distance2(const Vec3& p, double s_max, Eigen::Index* hint, double* d2) const {
    const Prefix pre = prepare(s_max);
    if (pre.last_segment + 1 <= kScanSegments) return false;
    return certified(p, pre, hint, d2);
}

void Polyline3::distances(const Prefix& pre, const Run* runs, int n_runs) const {
    if (n_runs < 0 || n_runs > kMaxRuns) throw std::invalid_argument("distances: 0 to kMaxRuns runs");
    if (planar_ && !plane_is_z_) {
        planar_runs(pre, runs, n_runs);
        return;
    }
    Polyline::Run flat[kMaxRuns];
    int n_flat = 0;
    for (int r = 0; r < n_runs; ++r) {
        const Run& run = runs[r];
        if (planar_) {
            bool in_plane = true;
            const double plane_z = plane_origin_.z();
            for (Eigen::Index j = 0; j < run.count && in_plane; ++j) in_plane = run.zs[j] == plane_z;
            if (in_plane) {
                flat[n_flat++] = {run.xs, run.ys, run.count, run.out, run.hint};
                continue;
            }
        }
        if (pre.last_segment + 1 <= kScanSegments) {
            scan(pre, run);
            continue;
        }
        const bool certify = distance_mode() == DistanceMode::Certified;
        Eigen::Index h = run.hint ? *run.hint : -1;
        for (Eigen::Index j = 0; j < run.count; ++j) {
            const Vec3 p(run.xs[j], run.ys[j], run.zs[j]);
            double d2;
            if (certify && h >= 0 && certified(p, pre, &h, &d2)) {
                run.out[j] = std::sqrt(d2);
            } else {
                const auto np = hierarchy_->nearest(p, pre.last_segment, pre.last_length, h);
                run.out[j] = std::sqrt(np.d2);
                h = np.segment;
            }
            if (j == 0 && run.hint) *run.hint = h;
        }
    }
    if (n_flat > 0) planar_->distances(pre.planar, flat, n_flat);
}

}  // namespace catsim
