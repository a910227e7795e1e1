// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// Independent tasks over the ranks: in a given order (largest first), to whichever rank is free.

#include <mpi.h>

#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace seistet::mpi {

/// How tasks are made, run and named. Every rank keeps the results it makes (the handlers store
/// them). The root calls `encode` from its main thread while its own workers call `run_local`,
/// so both must be thread-safe.
struct TaskHandlers {
  /// Root: item `item` as bytes for another rank.
  std::function<std::vector<std::uint8_t>(std::size_t item)> encode;
  /// Root: runs item `item` itself.
  std::function<void(std::size_t item)> run_local;
  /// Other ranks: runs a task as it arrived.
  std::function<void(const std::vector<std::uint8_t>& task)> run_encoded;
  /// What failed, for messages ("subdomain 4"): of an item on the root (from any of its
  /// threads), of a task elsewhere. Cheap, thread-safe, and they must not throw: they are called
  /// while handling a failure, also for a damaged task.
  std::function<std::string(std::size_t item)> name;
  std::function<std::string(const std::vector<std::uint8_t>& task)> name_encoded;
  /// Optional (root): the rank that should run `item` if it asks while the item is still open
  /// (it holds state that makes the item cheaper there), or -1. Any rank takes any item once
  /// nothing it prefers is left, so no rank idles while items wait.
  std::function<int(std::size_t item)> preferred_rank;
};

/// Collective. The root hands out the items of `order` (root only) one at a time: to
/// `root_workers` threads of its own and to every other rank as each asks for work, so a rank
/// busy with a large task is not waited for. A rank that asks gets the first open item it is
/// preferred for, else the first open item. A task that throws ends the whole job at once
/// (abort_all, exit code 3) with one message naming the rank and the task; on a single rank the
/// message is thrown as a MeshingError instead.
void schedule(MPI_Comm comm, int root, const std::vector<std::size_t>& order,
              const TaskHandlers& tasks, int root_workers);

}  // namespace seistet::mpi
