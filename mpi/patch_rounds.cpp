// SPDX-License-Identifier: AGPL-3.0-or-later
#include "mpi/patch_rounds.h"

#include <cstdlib>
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

/// A patch task on the wire: its index in the round (u64), then the encoded PatchTask.
std::vector<std::uint8_t> encode_task(std::uint64_t k, const interfaces::PatchTask& task) {
  ByteWriter out;
  out.put(k);
  interfaces::encode(task, out);
  return out.take();
}

/// A test hook: SEISTET_INJECT_PATCH_FAILURE=<patch index> makes that patch's task fail, to
/// exercise the failure path of the surface stage on whichever rank it lands.
void maybe_inject_failure(std::uint32_t patch) {
  const char* value = std::getenv("SEISTET_INJECT_PATCH_FAILURE");
  if (value && std::to_string(patch) == value) {
    throw MeshingError("injected failure (SEISTET_INJECT_PATCH_FAILURE=" + std::string(value) +
                       ")");
  }
}

std::string patch_name(std::uint32_t patch, interfaces::SidePair sides) {
  return "interface patch " + std::to_string(patch) + " (between " + std::to_string(sides.below) +
         " and " + std::to_string(sides.above) + ")";
}

/// The handlers of one round on a rank other than the root: results kept with their index.
TaskHandlers worker_handlers(std::vector<std::pair<std::uint64_t, interfaces::PatchResult>>& mine) {
  TaskHandlers tasks;
  tasks.run_encoded = [&mine](const std::vector<std::uint8_t>& bytes) {
    ByteReader in(bytes);
    const auto k = in.get<std::uint64_t>();
    const interfaces::PatchTask task = interfaces::decode_patch_task(in);
    maybe_inject_failure(task.patch);
    mine.emplace_back(k, interfaces::remesh_patch(task));
  };
  tasks.name_encoded = [](const std::vector<std::uint8_t>& bytes) {
    ByteReader in(bytes);
    in.get<std::uint64_t>();
    const interfaces::PatchTask task = interfaces::decode_patch_task(in);
    return patch_name(task.patch, task.sides);
  };
  return tasks;
}

std::vector<std::uint8_t> encode_results(
    const std::vector<std::pair<std::uint64_t, interfaces::PatchResult>>& mine) {
  ByteWriter out;
  out.put<std::uint64_t>(mine.size());
  for (const auto& [k, result] : mine) {
    out.put(k);
    interfaces::encode(result, out);
  }
  return out.take();
}

}  // namespace

interfaces::PatchRunner patch_runner(MPI_Comm comm, int root, int threads) {
  return [comm, root, threads](std::size_t count,
                               const std::function<interfaces::PatchTask(std::size_t)>& make_task) {
    for (int r = 0; r < size(comm); ++r) {
      if (r != root) MPI_Send(nullptr, 0, MPI_BYTE, r, kRound, comm);
    }
    std::vector<interfaces::PatchResult> results(count);
    std::vector<std::size_t> order(count);
    for (std::size_t k = 0; k < count; ++k) order[k] = k;
    TaskHandlers tasks;
    tasks.encode = [&](std::size_t k) { return encode_task(k, make_task(k)); };
    tasks.run_local = [&](std::size_t k) {
      const interfaces::PatchTask task = make_task(k);
      maybe_inject_failure(task.patch);
      results[k] = interfaces::remesh_patch(task);
    };
    tasks.name = [&](std::size_t k) {
      const interfaces::PatchTask task = make_task(k);
      return patch_name(task.patch, task.sides);
    };
    schedule(comm, root, order, tasks, threads);
    // The other ranks' results, each in the slot of its task.
    const auto parts = gather(comm, root, encode_results({}));
    for (std::size_t r = 0; r < parts.size(); ++r) {
      if (static_cast<int>(r) == root) continue;
      ByteReader in(parts[r]);
      for (auto n = in.get<std::uint64_t>(); n > 0; --n) {
        const auto k = in.get<std::uint64_t>();
        if (k >= count) throw MeshingError("surface remeshing: rank " + std::to_string(r) +
                                           " returned a patch outside the round");
        results[k] = interfaces::decode_patch_result(in);
      }
    }
    return results;
  };
}

void end_patch_rounds(MPI_Comm comm, int root) {
  for (int r = 0; r < size(comm); ++r) {
    if (r != root) MPI_Send(nullptr, 0, MPI_BYTE, r, kRoundsOver, comm);
  }
}

void serve_patch_rounds(MPI_Comm comm, int root) {
  for (;;) {
    const MPI_Status status = wait_for_message(comm, root);
    receive(comm, status);
    if (status.MPI_TAG == kRoundsOver) return;
    if (status.MPI_TAG != kRound) {
      abort_all(comm, "rank " + std::to_string(rank(comm)) + ": unexpected message (tag " +
                          std::to_string(status.MPI_TAG) + ") while waiting for surface work",
                3);
    }
    std::vector<std::pair<std::uint64_t, interfaces::PatchResult>> mine;
    schedule(comm, root, {}, worker_handlers(mine), 0);
    gather(comm, root, encode_results(mine));
  }
}

}  // namespace seistet::mpi
