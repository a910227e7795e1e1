// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// A minimal parallel loop for independent jobs whose results land by index.

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace seistet {

/// Runs job(i) for every i in `order` (taken in that order) on `threads` threads, the calling
/// thread included. After the first exception no new job starts; it is rethrown once all
/// threads have stopped. Results must not depend on which thread ran a job.
template <typename Job>
void run_parallel(const std::vector<std::size_t>& order, int threads, Job job) {
  std::atomic<std::size_t> next{0};
  std::mutex error_mutex;
  std::exception_ptr error;
  auto worker = [&]() {
    for (std::size_t k; (k = next.fetch_add(1)) < order.size();) {
      try {
        job(order[k]);
      } catch (...) {
        std::lock_guard<std::mutex> lock(error_mutex);
        if (!error) error = std::current_exception();
        next = order.size();
      }
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < std::max(1, threads); ++t) pool.emplace_back(worker);
  worker();
  for (auto& th : pool) th.join();
  if (error) std::rethrow_exception(error);
}

/// Runs range(first, last) over [0, count) in contiguous chunks on `threads` threads. For loops
/// whose iterations are independent (none reads what another writes), so the result does not
/// depend on the chunking or the thread count.
template <typename Range>
void run_parallel_ranges(std::int64_t count, int threads, Range range) {
  const std::int64_t chunk = std::max<std::int64_t>(1, count / (8 * std::max(1, threads)));
  std::vector<std::size_t> chunks(static_cast<std::size_t>((count + chunk - 1) / chunk));
  for (std::size_t c = 0; c < chunks.size(); ++c) chunks[c] = c;
  run_parallel(chunks, threads, [&](std::size_t c) {
    const auto first = static_cast<std::int64_t>(c) * chunk;
    range(first, std::min(count, first + chunk));
  });
}

}  // namespace seistet
