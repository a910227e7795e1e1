// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// MPI start-up, waiting without spinning, and small collectives. MPI is called only in mpi/.

#include <mpi.h>

#include <cstdint>
#include <string>
#include <vector>

namespace seistet::mpi {

/// The exit code of a job whose meshing failed on some rank (2 is bad input or options).
inline constexpr int kExitMeshingFailed = 3;

/// Initialises MPI for the lifetime of the object (funneled threads: only the main thread calls
/// MPI) and finalises it afterwards.
class Environment {
 public:
  Environment(int* argc, char*** argv);
  ~Environment();
  Environment(const Environment&) = delete;
  Environment& operator=(const Environment&) = delete;
};

int rank(MPI_Comm comm);
int size(MPI_Comm comm);

/// Waits for `request` by testing it every millisecond: a blocking MPI wait spins a core, which
/// on a node shared by several ranks slows down the rank doing the work.
void wait_politely(MPI_Request& request);

/// Waits (testing every millisecond) for a message from `source` (or MPI_ANY_SOURCE) with any
/// tag, and returns its envelope; receive() then takes it.
MPI_Status wait_for_message(MPI_Comm comm, int source);

/// Receives the message `status` announced (source and tag known), any length.
std::vector<std::uint8_t> receive(MPI_Comm comm, const MPI_Status& status);

/// Collective: `bytes` of `root`, on every rank (waits politely).
std::vector<std::uint8_t> broadcast(MPI_Comm comm, int root, std::vector<std::uint8_t> bytes);

/// Collective: the `bytes` of every rank, on `root` in rank order (empty elsewhere). Above 2 GiB
/// in all it aborts the job with a message naming `what` is gathered.
std::vector<std::vector<std::uint8_t>> gather(MPI_Comm comm, int root,
                                              const std::vector<std::uint8_t>& bytes,
                                              const std::string& what);

/// Collective: the largest `local_code` over the ranks of `comm` (0 = success), so every rank
/// leaves with the same exit code.
int agree_on_exit_code(MPI_Comm comm, int local_code);

/// A test hook for the failure paths: throws MeshingError when the environment variable
/// `variable` is "ITEM" (fails that item on whichever rank runs it) or "ITEM@RANK" (only on that
/// rank), where ITEM may be "*" (every item).
void inject_failure_if_asked(const char* variable, std::size_t item, int rank);

/// Ends every rank of `comm` at once: prints `message` on stderr and aborts with `exit_code`.
[[noreturn]] void abort_all(MPI_Comm comm, const std::string& message, int exit_code);

}  // namespace seistet::mpi
