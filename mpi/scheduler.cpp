// SPDX-License-Identifier: AGPL-3.0-or-later
#include "mpi/scheduler.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <exception>
#include <limits>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "core/errors.h"
#include "mpi/runtime.h"

namespace seistet::mpi {
namespace {

enum Tag : int { kRequest = 101, kTask = 102, kDone = 103, kFailed = 104 };

std::string failure(int rank, const std::string& task, const std::string& what) {
  return "rank " + std::to_string(rank) + ", " + task + ": " + what;
}

/// Ends the job: alone, by an exception the caller reports; with other ranks, at once for all.
[[noreturn]] void fail(MPI_Comm comm, const std::string& failure) {
  if (size(comm) == 1) throw MeshingError(failure);
  abort_all(comm, "meshing failed on " + failure, kExitMeshingFailed);
}

/// The open items of `order`, handed to whoever asks (thread-safe): the first one the asking rank
/// is preferred for, else the first one.
class Queue {
 public:
  Queue(const std::vector<std::size_t>& order, const TaskHandlers& tasks) : order_(order) {
    if (tasks.preferred_rank) {
      for (std::size_t item : order) preferred_.push_back(tasks.preferred_rank(item));
    }
    taken_.assign(order.size(), 0);
  }

  /// The next item for `asking`, or nothing when every item is taken.
  std::optional<std::size_t> take(int asking) {
    std::lock_guard<std::mutex> lock(mutex_);
    while (first_open_ < order_.size() && taken_[first_open_]) ++first_open_;
    std::size_t k = first_open_;
    if (k == order_.size()) return std::nullopt;
    if (!preferred_.empty()) {
      for (std::size_t j = first_open_; j < order_.size(); ++j) {
        if (!taken_[j] && preferred_[j] == asking) {
          k = j;
          break;
        }
      }
    }
    taken_[k] = 1;
    return order_[k];
  }

  void close() {
    std::lock_guard<std::mutex> lock(mutex_);
    std::fill(taken_.begin(), taken_.end(), 1);
  }

 private:
  const std::vector<std::size_t>& order_;
  std::vector<int> preferred_;
  std::vector<char> taken_;
  std::size_t first_open_ = 0;
  std::mutex mutex_;
};

void serve(MPI_Comm comm, const std::vector<std::size_t>& order, const TaskHandlers& tasks,
           int root_workers) {
  const int me = rank(comm);
  Queue queue(order, tasks);
  std::mutex mutex;  // guards local_failure
  std::string local_failure;
  std::atomic<int> local_running{std::max(1, root_workers)};
  // The root's own workers: MPI-free, so the main thread can keep answering requests.
  std::vector<std::thread> workers;
  for (int w = 0; w < std::max(1, root_workers); ++w) {
    workers.emplace_back([&] {
      for (std::optional<std::size_t> item; (item = queue.take(me));) {
        try {
          tasks.run_local(*item);
        } catch (const std::exception& e) {
          const std::string text = failure(me, tasks.name(*item), e.what());
          std::lock_guard<std::mutex> lock(mutex);
          if (local_failure.empty()) local_failure = text;
          break;
        }
      }
      --local_running;
    });
  }
  int working = size(comm) - 1;
  while (working > 0 || local_running > 0) {
    std::string failed;
    {
      std::lock_guard<std::mutex> lock(mutex);
      failed = local_failure;
    }
    if (!failed.empty()) {
      if (size(comm) > 1) fail(comm, failed);
      queue.close();  // alone: no new task starts; the running ones end, then report
      break;
    }
    int flag = 0;
    MPI_Status status;
    MPI_Iprobe(MPI_ANY_SOURCE, MPI_ANY_TAG, comm, &flag, &status);
    if (!flag) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
      continue;
    }
    const std::vector<std::uint8_t> message = receive(comm, status);
    if (status.MPI_TAG == kFailed) {
      fail(comm, std::string(message.begin(), message.end()));
    }
    const std::optional<std::size_t> item = queue.take(status.MPI_SOURCE);
    if (!item) {
      MPI_Send(nullptr, 0, MPI_BYTE, status.MPI_SOURCE, kDone, comm);
      --working;
      continue;
    }
    std::vector<std::uint8_t> task;
    try {
      task = tasks.encode(*item);
      if (task.size() > static_cast<std::size_t>(std::numeric_limits<int>::max())) {
        throw MeshingError("its task is " + std::to_string(task.size() >> 20) +
                           " MiB, above the 2 GiB of one MPI message");
      }
    } catch (const std::exception& e) {
      fail(comm, failure(me, tasks.name(*item), e.what()));
    }
    MPI_Send(task.data(), static_cast<int>(task.size()), MPI_BYTE, status.MPI_SOURCE, kTask, comm);
  }
  for (auto& w : workers) w.join();
  // Also a failure after the loop's last look (the worker's count reached zero just after).
  if (!local_failure.empty()) fail(comm, local_failure);
}

void work(MPI_Comm comm, int root, const TaskHandlers& tasks) {
  const int me = rank(comm);
  for (;;) {
    MPI_Send(nullptr, 0, MPI_BYTE, root, kRequest, comm);
    const MPI_Status status = wait_for_message(comm, root);
    const std::vector<std::uint8_t> bytes = receive(comm, status);
    if (status.MPI_TAG == kDone) return;
    if (status.MPI_TAG != kTask) {
      abort_all(comm,
                "rank " + std::to_string(me) + ": unexpected message (tag " +
                    std::to_string(status.MPI_TAG) + ") from rank " + std::to_string(root) +
                    " while waiting for a task",
                kExitMeshingFailed);
    }
    try {
      tasks.run_encoded(bytes);
    } catch (const std::exception& e) {
      const std::string text = failure(me, tasks.name_encoded(bytes), e.what());
      MPI_Send(text.data(), static_cast<int>(text.size()), MPI_BYTE, root, kFailed, comm);
      // The root aborts the job on receipt; wait for that rather than race it.
      for (;;) std::this_thread::sleep_for(std::chrono::seconds(1));
    }
  }
}

}  // namespace

void schedule(MPI_Comm comm, int root, const std::vector<std::size_t>& order,
              const TaskHandlers& tasks, int root_workers) {
  if (rank(comm) == root) {
    serve(comm, order, tasks, root_workers);
  } else {
    work(comm, root, tasks);
  }
}

}  // namespace seistet::mpi
