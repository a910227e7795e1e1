// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// Volume-meshing tasks over the ranks: largest expected cost first, to whichever rank is free.

#include <mpi.h>

#include <cstddef>
#include <functional>
#include <vector>

#include "subdomain/task.h"

namespace seistet::mpi {

/// Builds task s (root only; called from the root's main thread and its worker thread at once,
/// so it must be thread-safe).
using TaskMaker = std::function<subdomain::SubdomainTask(std::size_t s)>;
/// Runs a task where it landed.
using TaskRunner = std::function<subdomain::SubdomainResult(const subdomain::SubdomainTask&)>;

/// Collective. The root hands out the subdomains of `order` (root only) one at a time: to
/// `root_workers` threads of its own and to every other rank as each asks for work, so a rank
/// busy with a large subdomain is not waited for. Each rank returns the results it made, sorted by
/// id. A task that throws ends the whole job at once (abort_all, exit code 3) with one message
/// naming the rank and the subdomain; nothing has been written by then. On a single rank the
/// message is thrown as a MeshingError instead.
std::vector<subdomain::SubdomainResult> schedule(MPI_Comm comm, int root,
                                                 const std::vector<std::size_t>& order,
                                                 const TaskMaker& make, const TaskRunner& run,
                                                 int root_workers);

}  // namespace seistet::mpi
