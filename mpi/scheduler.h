// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// Volume-meshing tasks over the ranks: largest expected cost first, to whichever rank is free.

#include <mpi.h>

#include <cstddef>
#include <functional>
#include <vector>

#include "subdomain/task.h"

namespace seistet::mpi {

/// How tasks are made and run. The root calls `encode` from its main thread while its own
/// workers call `run_local`, so both must be thread-safe.
struct TaskHandlers {
  /// Root: task s as bytes for another rank (subdomain::encode of the task).
  std::function<std::vector<std::uint8_t>(std::size_t s)> encode;
  /// Root: meshes task s itself.
  std::function<subdomain::SubdomainResult(std::size_t s)> run_local;
  /// Other ranks: meshes a task as it arrived.
  std::function<subdomain::SubdomainResult(const std::vector<std::uint8_t>& task)> run_encoded;
};

/// Collective. The root hands out the subdomains of `order` (root only) one at a time: to
/// `root_workers` threads of its own and to every other rank as each asks for work, so a rank
/// busy with a large subdomain is not waited for. Each rank returns the results it made, sorted by
/// id. A task that throws ends the whole job at once (abort_all, exit code 3) with one message
/// naming the rank and the subdomain; nothing has been written by then. On a single rank the
/// message is thrown as a MeshingError instead.
std::vector<subdomain::SubdomainResult> schedule(MPI_Comm comm, int root,
                                                 const std::vector<std::size_t>& order,
                                                 const TaskHandlers& tasks, int root_workers);

}  // namespace seistet::mpi
