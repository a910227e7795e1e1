// SPDX-License-Identifier: AGPL-3.0-or-later
#include "mpi/runtime.h"

namespace seistet::mpi {

Environment::Environment(int* argc, char*** argv) {
  int provided = 0;
  MPI_Init_thread(argc, argv, MPI_THREAD_FUNNELED, &provided);
}

Environment::~Environment() { MPI_Finalize(); }

int rank(MPI_Comm comm) {
  int r = 0;
  MPI_Comm_rank(comm, &r);
  return r;
}

int size(MPI_Comm comm) {
  int s = 1;
  MPI_Comm_size(comm, &s);
  return s;
}

int agree_on_exit_code(MPI_Comm comm, int local_code) {
  int code = local_code;
  MPI_Allreduce(&local_code, &code, 1, MPI_INT, MPI_MAX, comm);
  return code;
}

}  // namespace seistet::mpi
