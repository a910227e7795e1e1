// SPDX-License-Identifier: AGPL-3.0-or-later
#include "mpi/patch_rounds.h"

#include <exception>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "core/bytes.h"
#include "core/errors.h"
#include "mpi/runtime.h"
#include "mpi/scheduler.h"

namespace seistet::mpi {
namespace {

// Root to the other ranks, between the scheduler's own messages (tags 101-104).
enum Tag : int { kRound = 111, kRoundsOver = 112 };

constexpr const char* kInjectVariable = "SEISTET_INJECT_PATCH_FAILURE";

/// A patch task on the wire: its index in the round and its name (readable on their own, for
/// messages), then the encoded PatchTask.
std::vector<std::uint8_t> encode_task(std::uint64_t k, const std::string& name,
                                      const interfaces::PatchTask& task) {
  ByteWriter out;
  out.put(k);
  out.put_string(name);
  interfaces::encode(task, out);
  return out.take();
}

std::string name_of_encoded(const std::vector<std::uint8_t>& bytes) {
  try {
    ByteReader in(bytes);
    in.get<std::uint64_t>();
    return in.get_string();
  } catch (const std::exception&) {
    return "a damaged interface patch task";
  }
}

/// One round on a rank other than the root: its results, kept with their index.
using Results = std::vector<std::pair<std::uint64_t, interfaces::PatchResult>>;

TaskHandlers worker_handlers(int me, Results& mine, interfaces::PatchSnapshots& snapshots) {
  TaskHandlers tasks;
  tasks.run_encoded = [me, &mine, &snapshots](const std::vector<std::uint8_t>& bytes) {
    ByteReader in(bytes);
    const auto k = in.get<std::uint64_t>();
    in.get_string();
    const interfaces::PatchTask task = interfaces::decode_patch_task(in);
    if (!in.at_end()) throw MeshingError("the patch task has trailing bytes");
    inject_failure_if_asked(kInjectVariable, task.patch, me);
    mine.emplace_back(k, interfaces::remesh_patch(task, &snapshots));
  };
  tasks.name_encoded = name_of_encoded;
  return tasks;
}

std::vector<std::uint8_t> encode_results(const Results& mine) {
  ByteWriter out;
  out.put<std::uint64_t>(mine.size());
  for (const auto& [k, result] : mine) {
    out.put(k);
    interfaces::encode(result, out);
  }
  return out.take();
}

/// Which rank last remeshed each patch: it holds the patch's snapshot (PatchSnapshots).
using Owners = std::map<std::uint32_t, int>;

/// The root's part of one round: its own threads and the other ranks, then every result in the
/// slot of its task. A patch goes preferably to the rank that ran it before. Throws on a result
/// that is missing, doubled or cannot be read.
std::vector<interfaces::PatchResult> run_round(MPI_Comm comm, int root, int threads,
                                               const interfaces::PatchRound& round,
                                               Owners& owners) {
  std::vector<interfaces::PatchResult> results(round.count);
  std::vector<char> filled(round.count, 0);
  std::vector<std::size_t> order(round.count);
  for (std::size_t k = 0; k < round.count; ++k) order[k] = k;
  TaskHandlers tasks;
  tasks.encode = [&](std::size_t k) { return encode_task(k, round.name(k), round.make_task(k)); };
  tasks.run_local = [&](std::size_t k) {
    const interfaces::PatchTask task = round.make_task(k);
    inject_failure_if_asked(kInjectVariable, task.patch, root);
    results[k] = interfaces::remesh_patch(task, round.snapshots);
    filled[k] = 1;  // each k runs once: no two threads write one slot
  };
  tasks.name = round.name;
  tasks.preferred_rank = [&](std::size_t k) {
    const auto it = owners.find(round.patches[k]);
    return it == owners.end() ? -1 : it->second;
  };
  schedule(comm, root, order, tasks, threads);
  for (std::size_t k = 0; k < round.count; ++k) {
    if (filled[k]) owners[round.patches[k]] = root;
  }
  const auto parts = gather(comm, root, encode_results({}), "surface patch results");
  for (std::size_t r = 0; r < parts.size(); ++r) {
    if (static_cast<int>(r) == root) continue;
    try {
      ByteReader in(parts[r]);
      for (auto n = in.get<std::uint64_t>(); n > 0; --n) {
        const auto k = in.get<std::uint64_t>();
        if (k >= round.count || filled[k]) {
          throw MeshingError("task " + std::to_string(k) + " is outside the round or was done twice");
        }
        results[k] = interfaces::decode_patch_result(in);
        filled[k] = 1;
        owners[round.patches[k]] = static_cast<int>(r);
      }
    } catch (const std::exception& e) {
      throw MeshingError("the surface patch results of rank " + std::to_string(r) +
                         " cannot be used: " + e.what());
    }
  }
  for (std::size_t k = 0; k < round.count; ++k) {
    if (!filled[k]) throw MeshingError("no result came back for " + round.name(k));
  }
  return results;
}

}  // namespace

interfaces::PatchRunner patch_runner(MPI_Comm comm, int root, int threads) {
  auto owners = std::make_shared<Owners>();  // across the rounds of one remesh_complex call
  return [comm, root, threads, owners](const interfaces::PatchRound& round) {
    for (int r = 0; r < size(comm); ++r) {
      if (r != root) MPI_Send(nullptr, 0, MPI_BYTE, r, kRound, comm);
    }
    // The other ranks are in this round now: whatever fails here must end them too, or they
    // would wait for tasks that never come.
    try {
      return run_round(comm, root, threads, round, *owners);
    } catch (const std::exception& e) {
      abort_all(comm, "meshing failed on rank " + std::to_string(root) + ", surface stage: " + e.what(),
                kExitMeshingFailed);
    }
  };
}

void end_patch_rounds(MPI_Comm comm, int root) {
  for (int r = 0; r < size(comm); ++r) {
    if (r != root) MPI_Send(nullptr, 0, MPI_BYTE, r, kRoundsOver, comm);
  }
}

void serve_patch_rounds(MPI_Comm comm, int root) {
  const int me = rank(comm);
  interfaces::PatchSnapshots snapshots;  // of the patches this rank ran, for later rounds
  for (;;) {
    const MPI_Status status = wait_for_message(comm, root);
    receive(comm, status);
    if (status.MPI_TAG == kRoundsOver) return;
    if (status.MPI_TAG != kRound) {
      abort_all(comm, "rank " + std::to_string(me) + ": unexpected message (tag " +
                          std::to_string(status.MPI_TAG) + ") while waiting for surface work",
                kExitMeshingFailed);
    }
    Results mine;
    schedule(comm, root, {}, worker_handlers(me, mine, snapshots), 0);
    gather(comm, root, encode_results(mine), "surface patch results");
  }
}

}  // namespace seistet::mpi
