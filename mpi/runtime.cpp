// SPDX-License-Identifier: AGPL-3.0-or-later
#include "mpi/runtime.h"

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <thread>

#include "core/errors.h"

namespace seistet::mpi {

Environment::Environment(int* argc, char*** argv) {
  int provided = 0;
  MPI_Init_thread(argc, argv, MPI_THREAD_FUNNELED, &provided);
  if (provided < MPI_THREAD_FUNNELED) {
    std::fprintf(stderr,
                 "warning: the MPI library does not allow threads beside MPI calls "
                 "(MPI_THREAD_FUNNELED); seistet may misbehave\n");
  }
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

void wait_politely(MPI_Request& request) {
  for (int done = 0;;) {
    MPI_Test(&request, &done, MPI_STATUS_IGNORE);
    if (done) return;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
}

MPI_Status wait_for_message(MPI_Comm comm, int source) {
  for (;;) {
    int flag = 0;
    MPI_Status status;
    MPI_Iprobe(source, MPI_ANY_TAG, comm, &flag, &status);
    if (flag) return status;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
}

std::vector<std::uint8_t> receive(MPI_Comm comm, const MPI_Status& status) {
  int n = 0;
  MPI_Get_count(&status, MPI_BYTE, &n);
  std::vector<std::uint8_t> bytes(n);
  MPI_Recv(bytes.data(), n, MPI_BYTE, status.MPI_SOURCE, status.MPI_TAG, comm, MPI_STATUS_IGNORE);
  return bytes;
}

std::vector<std::uint8_t> broadcast(MPI_Comm comm, int root, std::vector<std::uint8_t> bytes) {
  std::uint64_t n = bytes.size();
  MPI_Request request;
  MPI_Ibcast(&n, 1, MPI_UINT64_T, root, comm, &request);
  wait_politely(request);
  bytes.resize(n);
  MPI_Ibcast(bytes.data(), static_cast<int>(n), MPI_BYTE, root, comm, &request);
  wait_politely(request);
  return bytes;
}

std::vector<std::vector<std::uint8_t>> gather(MPI_Comm comm, int root,
                                              const std::vector<std::uint8_t>& bytes,
                                              const std::string& what) {
  const int ranks = size(comm), me = rank(comm);
  if (bytes.size() > static_cast<std::size_t>(std::numeric_limits<int>::max())) {
    abort_all(comm,
              "error: rank " + std::to_string(me) + " would send " +
                  std::to_string(bytes.size() >> 20) + " MiB of " + what +
                  " in one message, above MPI's 2 GiB",
              kExitMeshingFailed);
  }
  const int n = static_cast<int>(bytes.size());
  std::vector<int> counts(me == root ? ranks : 0), offsets(counts.size(), 0);
  MPI_Request request;
  MPI_Igather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, root, comm, &request);
  wait_politely(request);
  std::vector<std::uint8_t> all;
  if (me == root) {
    std::int64_t total = 0;
    for (const int c : counts) total += c;
    if (total > std::numeric_limits<int>::max()) {
      abort_all(comm,
                "error: gathering " + std::to_string(total >> 20) + " MiB of " + what +
                    " on rank 0 exceeds MPI's 2 GiB",
                kExitMeshingFailed);
    }
    for (int r = 1; r < ranks; ++r) offsets[r] = offsets[r - 1] + counts[r - 1];
    all.resize(static_cast<std::size_t>(offsets.back()) + counts.back());
  }
  MPI_Igatherv(bytes.data(), n, MPI_BYTE, all.data(), counts.data(), offsets.data(), MPI_BYTE, root,
               comm, &request);
  wait_politely(request);
  std::vector<std::vector<std::uint8_t>> out;
  for (int r = 0; r < static_cast<int>(counts.size()); ++r) {
    out.emplace_back(all.begin() + offsets[r], all.begin() + offsets[r] + counts[r]);
  }
  return out;
}

int agree_on_exit_code(MPI_Comm comm, int local_code) {
  int code = local_code;
  MPI_Request request;
  MPI_Iallreduce(&local_code, &code, 1, MPI_INT, MPI_MAX, comm, &request);
  wait_politely(request);
  return code;
}

void inject_failure_if_asked(const char* variable, std::size_t item, int rank) {
  const char* value = std::getenv(variable);
  if (!value) return;
  const std::string spec = value;
  const std::size_t at = spec.find('@');
  const std::string which = spec.substr(0, at);
  const bool item_matches = which == "*" || which == std::to_string(item);
  const bool rank_matches = at == std::string::npos || spec.substr(at + 1) == std::to_string(rank);
  if (item_matches && rank_matches) {
    throw MeshingError("injected failure (" + std::string(variable) + "=" + spec + ")");
  }
}

void abort_all(MPI_Comm comm, const std::string& message, int exit_code) {
  std::fprintf(stderr, "%s\n", message.c_str());
  std::fflush(stderr);
  MPI_Abort(comm, exit_code);
  std::abort();  // MPI_Abort does not return; this keeps the [[noreturn]] promise
}

}  // namespace seistet::mpi
