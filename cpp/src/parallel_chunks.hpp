// Splitting a batch of K independent candidates over worker threads (internal).
//
// Both step evaluators (2D and 3D) evaluate candidates independently, so a batch
// is cut into at most n_threads contiguous chunks of at least 64 candidates, one
// per thread. Each chunk writes only its own rows of the output, hence the
// results do not depend on the number of threads, bit for bit.
#pragma once

#include <algorithm>
#include <thread>
#include <vector>

#include <Eigen/Core>

namespace catsim::detail {

// Calls run_chunk(begin, end) over [0, K) in contiguous chunks, on up to
// n_threads threads (the calling thread alone when one chunk suffices).
template <class RunChunk>
void for_each_chunk(Eigen::Index K, int n_threads, const RunChunk& run_chunk) {
    const Eigen::Index threads = std::clamp<Eigen::Index>(n_threads, 1, std::max<Eigen::Index>(1, K / 64));
    if (threads <= 1) {
        run_chunk(Eigen::Index{0}, K);
        return;
    }
    std::vector<std::thread> pool;
    const Eigen::Index chunk = (K + threads - 1) / threads;
    for (Eigen::Index t = 0; t < threads; ++t) {
        const Eigen::Index b = t * chunk, e = std::min(K, b + chunk);
        if (b < e) pool.emplace_back(run_chunk, b, e);
    }
    for (auto& th : pool) th.join();
}

}  // namespace catsim::detail
