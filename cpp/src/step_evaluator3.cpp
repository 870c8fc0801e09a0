#include "catsim/step_evaluator3.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include "parallel_chunks.hpp"
#include "sample_layout.hpp"

namespace catsim {

using detail::layout_samples;
using detail::SampleLayout;

Pose3 advance_base3(const Polyline3& path, const StepState3& state, double dd, double droll, double target_arc,
                    BaseMotion motion) {
    const double roll = state.roll + droll;
    if (motion == BaseMotion::Rail) {
        Pose3 p = path.pose(state.depth + dd);
        p.frame = rolled(p.frame, roll);
        return p;
    }
    const Vec3 p = state.base.point + dd * state.base.frame.col(2);
    const NearestPoint np = path.nearest(p, target_arc);
    return {p, rolled(path.frame(np.arc_length), roll)};
}

ActionBounds action_bounds3(const Eigen::Ref<const Eigen::VectorXd>& moments, double tip_to_target,
                            double moment_step_max, double moment_limit, double roll_step_max) {
    ActionBounds planar = action_bounds(moments, tip_to_target, moment_step_max, moment_limit);
    if (!std::isfinite(roll_step_max)) return planar;
    const Eigen::Index m = planar.lower.size();
    ActionBounds b{Eigen::VectorXd(m + 1), Eigen::VectorXd(m + 1)};
    b.lower.head(m) = planar.lower;
    b.upper.head(m) = planar.upper;
    b.lower[m] = -roll_step_max;
    b.upper[m] = roll_step_max;
    return b;
}

StepEvaluator3::StepEvaluator3(ArcChain chain, std::shared_ptr<const Polyline3> path, double gamma,
                               BaseMotion motion, bool roll)
    : chain_(std::move(chain)), path_(std::move(path)), gamma_(gamma), motion_(motion), roll_(roll) {
    if (!path_) throw std::invalid_argument("step evaluator needs a path");
    if (!std::isfinite(gamma_) || gamma_ < 0.0) throw std::invalid_argument("gamma must be finite and >= 0");
}

void StepEvaluator3::set_wall_offset(double offset) {
    if (std::isnan(offset)) {
        wall_offset_ = offset;
        return;
    }
    if (!std::isfinite(offset) || offset < 0.0) throw std::invalid_argument("wall offset must be finite and >= 0");
    if (!path_->has_radii()) throw std::invalid_argument("a wall offset needs a path with radii");
    wall_offset_ = offset;
}

namespace {

struct StepInputs3 {
    const ArcChain& chain;
    const Polyline3& path;
    const StepState3& state;
    double target_arc;
    const Eigen::Ref<const RowMatrixXd>& actions;
    BaseMotion motion;
    bool roll;
    double gamma;
    SampleLayout layout;
    Vec3 target;
    double inv_ei;
    double inv_s;
    Polyline3::Prefix prefix;
    double wall_offset;  // NaN: no wall term
    // A path in a tilted plane: bodies are built in the plane's coordinates
    // q = R (p - c) (the base pose moved once per candidate; the chain and the
    // distances are invariant under the rigid motion), so that its distances
    // skip rotating every sample. `target` is then in those coordinates too.
    bool in_plane;
};

Vec3 to_plane(const Polyline3& path, const Vec3& p) {
    return path.plane_rotation() * (p - path.plane_origin());
}

// As the planar CandidateBlock (step_evaluator.cpp): bodies, distances, reduce,
// for up to kBodies candidates at a time.
class CandidateBlock3 {
public:
    static constexpr int kBodies = 2;

    explicit CandidateBlock3(const StepInputs3& in)
        : in_(in),
          samples_(in.layout.sigma.size()),
          moments_(static_cast<std::size_t>(in.chain.n_sections())),
          poses_(static_cast<std::size_t>(in.chain.n_sections()) + 1),
          xs_(kBodies * samples_),
          ys_(kBodies * samples_),
          zs_(kBodies * samples_),
          dist_(kBodies * samples_) {}

    void evaluate(Eigen::Index first, int count, StepEvaluation& out) {
        for (int r = 0; r < count; ++r) build_body(first + r, r);
        distances(count);
        for (int r = 0; r < count; ++r) reduce(first + r, r, out);
    }

private:
    void build_body(Eigen::Index k, int r) {
        const int n = in_.chain.n_sections();
        const auto& actions = in_.actions;
        for (int i = 0; i < n; ++i) moments_[static_cast<std::size_t>(i)] = in_.state.moments[i] + actions(k, i);
        const double dd = actions(k, n);
        const double droll = in_.roll ? actions(k, n + 1) : 0.0;
        Pose3 base = advance_base3(in_.path, in_.state, dd, droll, in_.target_arc, in_.motion);
        if (in_.in_plane) base = {to_plane(in_.path, base.point), in_.path.plane_rotation() * base.frame};
        in_.chain.section_poses3(moments_.data(), base, poses_.data());

        double* bx = xs_.data() + r * samples_;
        double* by = ys_.data() + r * samples_;
        double* bz = zs_.data() + r * samples_;
        std::size_t j = 0;
        for (const auto& run : in_.layout.runs) {
            const auto sec = static_cast<std::size_t>(run.section);
            const Pose3& start = poses_[sec];
            const double kappa = moments_[sec] * in_.inv_ei;
            // The section is a planar arc in the plane of its tangent t and
            // bending direction b: the planar loop in coordinates (along t,
            // along b) from heading 0, then mapped to R^3.
            const Vec3 t = start.frame.col(2);
            const Vec3 b = bending_vector(start.frame, in_.chain.bending_directions()[sec]);
            Vec2 p = arc_point(Vec2(0.0, 0.0), 0.0, kappa, run.first_sigma);
            double heading = kappa * run.first_sigma;
            double step_c = 0.0, step_s = 0.0, chord = 0.0;
            if (run.uniform && run.count > 1) {
                step_c = std::cos(kappa * run.gap);
                step_s = std::sin(kappa * run.gap);
                chord = run.gap * sinc(0.5 * kappa * run.gap);
            }
            double ux = 0.0, uy = 0.0;
            for (Eigen::Index q = 0; q < run.count; ++q) {
                if (q > 0) {
                    if (run.uniform) {
                        p.x() += chord * ux;
                        p.y() += chord * uy;
                        const double nx = ux * step_c - uy * step_s;
                        uy = ux * step_s + uy * step_c;
                        ux = nx;
                    } else {
                        const double gap = in_.layout.gaps[static_cast<std::size_t>(run.first + q)];
                        p = arc_point(p, heading, kappa, gap);
                        heading += kappa * gap;
                    }
                } else if (run.uniform && run.count > 1) {
                    const double mid = heading + 0.5 * kappa * run.gap;
                    ux = std::cos(mid);
                    uy = std::sin(mid);
                }
                bx[j] = start.point.x() + p.x() * t.x() + p.y() * b.x();
                by[j] = start.point.y() + p.x() * t.y() + p.y() * b.y();
                bz[j] = start.point.z() + p.x() * t.z() + p.y() * b.z();
                ++j;
            }
        }
        tips_[r] = poses_.back().point;
        hints_[r] = in_.path.segment_of(in_.state.depth + dd + in_.layout.sigma.front());
    }

    void distances(int count) {
        Polyline3::Run runs[kBodies];
        const auto S = static_cast<Eigen::Index>(samples_);
        for (int r = 0; r < count; ++r)
            runs[r] = {xs_.data() + r * samples_, ys_.data() + r * samples_, zs_.data() + r * samples_, S,
                       dist_.data() + r * samples_, &hints_[r]};
        if (in_.in_plane)
            in_.path.plane_distances(in_.prefix, runs, count);
        else
            in_.path.distances(in_.prefix, runs, count);
    }

    void reduce(Eigen::Index k, int r, StepEvaluation& out) const {
        const double* d = dist_.data() + r * samples_;
        double sum = 0.0, worst = 0.0;
        for (std::size_t q = 0; q < samples_; ++q) {
            sum += d[q];
            worst = std::max(worst, d[q]);
        }
        const double tip = (tips_[r] - in_.target).norm();
        const double mean = sum * in_.inv_s;
        out.tip_distance[k] = tip;
        out.body_mean[k] = mean;
        out.body_max[k] = worst;
        out.objective[k] = tip + in_.gamma * mean;
        if (!std::isnan(in_.wall_offset)) out.wall_excess[k] = wall_excess(r);
    }

    // Lumen clearance of slot r: max_j (b_j + offset - rho(s*_j)), b_j the
    // distances above. s*_j: where a short walk along the path from the previous
    // sample's foot (moved on by the gap between the samples) ends on a segment at
    // exactly b_j (Polyline::nearest_in_window), else nearest()'s (the
    // lowest-index nearest segment). Either is a nearest point of the prefix.
    double wall_excess(int r) const {
        const double* x = xs_.data() + r * samples_;
        const double* y = ys_.data() + r * samples_;
        const double* z = zs_.data() + r * samples_;
        const double* d = dist_.data() + r * samples_;
        Eigen::Index h = hints_[r];
        double worst = -std::numeric_limits<double>::infinity();
        Vec3 previous = Vec3::Zero();
        double previous_arc = 0.0;
        for (std::size_t q = 0; q < samples_; ++q) {
            Vec3 p(x[q], y[q], z[q]);
            if (in_.in_plane) p = in_.path.plane_rotation().transpose() * p + in_.path.plane_origin();
            if (q > 0) h = in_.path.segment_of(std::min(previous_arc + (p - previous).norm(), in_.prefix.s_max));
            NearestPoint np;
            if (!in_.path.nearest_in_window(in_.prefix, p, d[q], h, &np)) np = in_.path.nearest(p, in_.target_arc, h);
            previous = p;
            previous_arc = np.arc_length;
            worst = std::max(worst, d[q] + in_.wall_offset - in_.path.radius_on(np.segment, np.arc_length));
        }
        return worst;
    }

    const StepInputs3& in_;
    std::size_t samples_;
    std::vector<double> moments_;
    std::vector<Pose3> poses_;
    std::vector<double> xs_, ys_, zs_, dist_;
    Eigen::Index hints_[kBodies] = {};
    Vec3 tips_[kBodies];
};

}  // namespace

StepEvaluation StepEvaluator3::evaluate(const StepState3& state, double target_arc,
                                        const Eigen::Ref<const Eigen::VectorXd>& body_samples,
                                        const Eigen::Ref<const RowMatrixXd>& actions, int n_threads) const {
    const int n = chain_.n_sections();
    if (state.moments.size() != n) throw std::invalid_argument("state has the wrong number of moments");
    if (actions.cols() != n_variables()) throw std::invalid_argument("actions need n_variables columns");
    if (body_samples.size() < 1) throw std::invalid_argument("need at least one body sample");

    const Eigen::Index K = actions.rows();
    StepEvaluation out{Eigen::VectorXd(K), Eigen::VectorXd(K), Eigen::VectorXd(K), Eigen::VectorXd(K),
                       Eigen::VectorXd(has_wall() ? K : 0)};
    // Preparing the prefix builds a planar path's clearance index on its first
    // dense query (once), here, before any worker thread starts.
    const bool in_plane = path_->is_tilted_plane();
    const Vec3 target = path_->point(target_arc);
    const StepInputs3 in{chain_,
                         *path_,
                         state,
                         target_arc,
                         actions,
                         motion_,
                         roll_,
                         gamma_,
                         layout_samples(chain_, body_samples),
                         in_plane ? to_plane(*path_, target) : target,
                         1.0 / chain_.bending_stiffness(),
                         1.0 / static_cast<double>(body_samples.size()),
                         path_->prepare(target_arc),
                         wall_offset_,
                         in_plane};

    auto run_chunk = [&](Eigen::Index begin, Eigen::Index end) {
        CandidateBlock3 block(in);
        for (Eigen::Index k = begin; k < end; k += CandidateBlock3::kBodies)
            block.evaluate(k, static_cast<int>(std::min<Eigen::Index>(CandidateBlock3::kBodies, end - k)), out);
    };

    detail::for_each_chunk(K, n_threads, run_chunk);
    return out;
}

}  // namespace catsim
