// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// MPI start-up and the agreement of all ranks on success. The only place that calls MPI.

#include <mpi.h>

#include <string>

namespace seistet::mpi {

/// Initialises MPI for the lifetime of the object (funneled threads: worker threads never call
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

/// Collective: the largest `local_code` over the ranks of `comm` (0 = success), so every rank
/// leaves with the same exit code.
int agree_on_exit_code(MPI_Comm comm, int local_code);

}  // namespace seistet::mpi
