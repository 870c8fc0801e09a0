// The body samples of one evaluate() call, laid out for the shape loops of
// the planar and 3D step evaluators (internal to the core).
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

#include "catsim/arc_chain.hpp"

namespace catsim::detail {

// Body samples sorted by arc length and grouped by section. Within a section,
// consecutive samples are reached by rotating the chord direction, which needs
// one sin/cos per gap; a uniform grid has one gap per section, so its samples
// cost a few multiplications each instead of three transcendental calls.
struct SampleLayout {
    struct Run {
        int section;
        Eigen::Index first, count;  // into `sigma` (sorted)
        double first_sigma;         // local arc length of the first sample of the run
        bool uniform;               // all gaps equal to `gap`
        double gap;
    };
    std::vector<double> sigma;      // local arc lengths, sorted
    std::vector<double> gaps;       // gap to the previous sample of the same run
    std::vector<Run> runs;
};

inline SampleLayout layout_samples(const ArcChain& chain, const Eigen::Ref<const Eigen::VectorXd>& samples) {
    std::vector<double> s(samples.data(), samples.data() + samples.size());
    std::sort(s.begin(), s.end());
    SampleLayout out;
    out.sigma.resize(s.size());
    out.gaps.assign(s.size(), 0.0);
    Eigen::Index j = 0;
    const auto n = static_cast<Eigen::Index>(s.size());
    while (j < n) {
        const int sec = chain.section_of(s[static_cast<std::size_t>(j)]);
        const double start = chain.section_starts()[static_cast<std::size_t>(sec)];
        SampleLayout::Run run{sec, j, 0, s[static_cast<std::size_t>(j)] - start, true, 0.0};
        Eigen::Index k = j;
        while (k < n && chain.section_of(s[static_cast<std::size_t>(k)]) == sec) {
            out.sigma[static_cast<std::size_t>(k)] = s[static_cast<std::size_t>(k)] - start;
            if (k > j) out.gaps[static_cast<std::size_t>(k)] = out.sigma[static_cast<std::size_t>(k)] - out.sigma[static_cast<std::size_t>(k - 1)];
            ++k;
        }
        run.count = k - j;
        if (run.count > 1) {
            run.gap = out.gaps[static_cast<std::size_t>(j + 1)];
            for (Eigen::Index q = j + 2; q < k; ++q)
                if (std::abs(out.gaps[static_cast<std::size_t>(q)] - run.gap) > 1e-15 * chain.length()) run.uniform = false;
        }
        out.runs.push_back(run);
        j = k;
    }
    return out;
}

}  // namespace catsim::detail
