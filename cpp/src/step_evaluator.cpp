#include "catsim/step_evaluator.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <vector>

#include "parallel_chunks.hpp"
#include "sample_layout.hpp"

namespace catsim {

using detail::layout_samples;
using detail::SampleLayout;

Pose advance_base(const Polyline& path, const StepState& state, double dd, double target_arc,
                  BaseMotion motion) {
    if (motion == BaseMotion::Rail) return path.pose(state.depth + dd);
    const Vec2 p = state.base.point + dd * Vec2(std::cos(state.base.heading), std::sin(state.base.heading));
    const NearestPoint np = path.nearest(p, target_arc);
    return {p, path.heading(np.arc_length)};
}

ActionBounds action_bounds(const Eigen::Ref<const Eigen::VectorXd>& moments, double tip_to_target,
                           double moment_step_max, double moment_limit) {
    const Eigen::Index n = moments.size();
    ActionBounds b{Eigen::VectorXd(n + 1), Eigen::VectorXd(n + 1)};
    for (Eigen::Index i = 0; i < n; ++i) {
        const double m = std::abs(moments[i]);
        double lo = std::min(-moment_step_max, -m);
        double hi = std::max(moment_step_max, m);
        if (std::isfinite(moment_limit)) {
            lo = std::max(lo, -moment_limit - moments[i]);
            hi = std::min(hi, moment_limit - moments[i]);
        }
        b.lower[i] = lo;
        b.upper[i] = std::max(lo, hi);
    }
    b.lower[n] = 0.5 * tip_to_target;
    b.upper[n] = 2.0 * tip_to_target;
    return b;
}

StepEvaluator::StepEvaluator(ArcChain chain, std::shared_ptr<const Polyline> path, double gamma,
                             BaseMotion motion)
    : chain_(std::move(chain)), path_(std::move(path)), gamma_(gamma), motion_(motion) {
    if (!path_) throw std::invalid_argument("step evaluator needs a path");
    if (!std::isfinite(gamma_) || gamma_ < 0.0) throw std::invalid_argument("gamma must be finite and >= 0");
}

void StepEvaluator::set_wall_offset(double offset) {
    if (std::isnan(offset)) {
        wall_offset_ = offset;
        return;
    }
    if (!std::isfinite(offset) || offset < 0.0) throw std::invalid_argument("wall offset must be finite and >= 0");
    if (!path_->has_radii()) throw std::invalid_argument("a wall offset needs a path with radii");
    wall_offset_ = offset;
}

namespace {

// What every candidate of one evaluate() call shares.
struct StepInputs {
    const ArcChain& chain;
    const Polyline& path;
    const StepState& state;
    double target_arc;
    const Eigen::Ref<const RowMatrixXd>& actions;
    BaseMotion motion;
    double gamma;
    SampleLayout layout;
    Vec2 target;             // the target point on the path
    double inv_ei;           // 1 / EI
    double inv_s;            // 1 / S
    Polyline::Prefix prefix;  // the prefix [0, target_arc], prepared once for every candidate
    double wall_offset;       // NaN: no wall term
};

// The three steps of evaluate() for a block of up to kBodies candidates at a
// time: bodies (shapes at the body samples), distances (of every sample to the
// prefix, the block's searches interleaved: see Polyline::Run), reduce (the
// four outputs). Each worker thread owns one; every value is the same as one
// candidate at a time, in any block or thread split.
class CandidateBlock {
public:
    static constexpr int kBodies = 2;

    explicit CandidateBlock(const StepInputs& in)
        : in_(in),
          samples_(in.layout.sigma.size()),
          moments_(static_cast<std::size_t>(in.chain.n_sections())),
          poses_(static_cast<std::size_t>(in.chain.n_sections()) + 1),
          xs_(kBodies * samples_),
          ys_(kBodies * samples_),
          dist_(kBodies * samples_) {}

    // Candidates [first, first + count), count <= kBodies, into `out`.
    void evaluate(Eigen::Index first, int count, StepEvaluation& out) {
        for (int r = 0; r < count; ++r) build_body(first + r, r);
        distances(count);
        for (int r = 0; r < count; ++r) reduce(first + r, r, out);
    }

private:
    // Step 1: the shape of candidate k at the body samples, into slot r; its tip
    // and a hint for the distance search.
    void build_body(Eigen::Index k, int r) {
        const int n = in_.chain.n_sections();
        const auto& actions = in_.actions;
        for (int i = 0; i < n; ++i) moments_[static_cast<std::size_t>(i)] = in_.state.moments[i] + actions(k, i);
        const Pose base = advance_base(in_.path, in_.state, actions(k, n), in_.target_arc, in_.motion);
        in_.chain.section_poses(moments_.data(), base, poses_.data());

        double* bx = xs_.data() + r * samples_;
        double* by = ys_.data() + r * samples_;
        std::size_t j = 0;
        for (const auto& run : in_.layout.runs) {
            const Pose& start = poses_[static_cast<std::size_t>(run.section)];
            const double kappa = moments_[static_cast<std::size_t>(run.section)] * in_.inv_ei;
            // First sample of the run directly (sinc form), then chord steps.
            Vec2 p = arc_point(start.point, start.heading, kappa, run.first_sigma);
            double heading = start.heading + kappa * run.first_sigma;
            double step_c = 0.0, step_s = 0.0, chord = 0.0;
            if (run.uniform && run.count > 1) {
                step_c = std::cos(kappa * run.gap);
                step_s = std::sin(kappa * run.gap);
                chord = run.gap * sinc(0.5 * kappa * run.gap);
            }
            // Unit vector of the chord from one sample to the next.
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
                bx[j] = p.x();
                by[j] = p.y();
                ++j;
            }
        }
        tips_[r] = poses_.back().point;
        // A body lying along the path has its first sample near arc length
        // depth + sigma: start the search there (a hint: values unchanged).
        hints_[r] = in_.path.segment_of(in_.state.depth + actions(k, n) + in_.layout.sigma.front());
    }

    // Step 2: distances of the block's body samples to the prefix, searched together.
    void distances(int count) {
        Polyline::Run runs[kBodies];
        const auto S = static_cast<Eigen::Index>(samples_);
        for (int r = 0; r < count; ++r)
            runs[r] = {xs_.data() + r * samples_, ys_.data() + r * samples_, S, dist_.data() + r * samples_,
                       &hints_[r]};
        in_.path.distances(in_.prefix, runs, count);
    }

    // Step 3: the outputs of candidate k from slot r.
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
        const double* d = dist_.data() + r * samples_;
        Eigen::Index h = hints_[r];
        double worst = -std::numeric_limits<double>::infinity();
        Vec2 previous = Vec2::Zero();
        double previous_arc = 0.0;
        for (std::size_t q = 0; q < samples_; ++q) {
            const Vec2 p(x[q], y[q]);
            if (q > 0) h = in_.path.segment_of(std::min(previous_arc + (p - previous).norm(), in_.prefix.s_max));
            NearestPoint np;
            if (!in_.path.nearest_in_window(in_.prefix, p, d[q], h, &np)) np = in_.path.nearest(p, in_.target_arc, h);
            previous = p;
            previous_arc = np.arc_length;
            worst = std::max(worst, d[q] + in_.wall_offset - in_.path.radius_on(np.segment, np.arc_length));
        }
        return worst;
    }

    const StepInputs& in_;
    std::size_t samples_;
    std::vector<double> moments_;
    std::vector<Pose> poses_;
    std::vector<double> xs_, ys_, dist_;  // kBodies slots of S samples each
    Eigen::Index hints_[kBodies] = {};
    Vec2 tips_[kBodies];
};

}  // namespace

StepEvaluation StepEvaluator::evaluate(const StepState& state, double target_arc,
                                       const Eigen::Ref<const Eigen::VectorXd>& body_samples,
                                       const Eigen::Ref<const RowMatrixXd>& actions, int n_threads) const {
    const int n = chain_.n_sections();
    if (state.moments.size() != n) throw std::invalid_argument("state has the wrong number of moments");
    if (actions.cols() != n + 1) throw std::invalid_argument("actions need n + 1 columns");
    if (body_samples.size() < 1) throw std::invalid_argument("need at least one body sample");

    const Eigen::Index K = actions.rows();
    StepEvaluation out{Eigen::VectorXd(K), Eigen::VectorXd(K), Eigen::VectorXd(K), Eigen::VectorXd(K),
                       Eigen::VectorXd(has_wall() ? K : 0)};
    // Preparing the prefix builds the path's clearance index on its first
    // dense query (once, std::call_once), here, before any worker thread starts.
    const StepInputs in{chain_,
                        *path_,
                        state,
                        target_arc,
                        actions,
                        motion_,
                        gamma_,
                        layout_samples(chain_, body_samples),
                        path_->point(target_arc),
                        1.0 / chain_.bending_stiffness(),
                        1.0 / static_cast<double>(body_samples.size()),
                        path_->prepare(target_arc),
                         wall_offset_};

    auto run_chunk = [&](Eigen::Index begin, Eigen::Index end) {
        CandidateBlock block(in);
        for (Eigen::Index k = begin; k < end; k += CandidateBlock::kBodies)
            block.evaluate(k, static_cast<int>(std::min<Eigen::Index>(CandidateBlock::kBodies, end - k)), out);
    };

    detail::for_each_chunk(K, n_threads, run_chunk);
    return out;
}

}  // namespace catsim
