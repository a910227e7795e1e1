// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// The stable time step of a mesh whose tets are spread over the ranks.

#include <mpi.h>

#include <cstdint>
#include <vector>

#include "quality/time_step.h"
#include "subdomain/task.h"

namespace seistet::mpi {

/// Where the ranks' tets sit in the whole mesh: the surface vertices (ids 0 .. S-1, the same
/// points on every rank, local coordinates), each subdomain's first interior vertex id, the
/// vertex count, and the box the mesh fills (local coordinates).
struct MeshLayout {
  const std::vector<double>* surface_points = nullptr;  ///< 3 per surface vertex
  const std::vector<std::uint64_t>* first_vertex = nullptr;
  std::uint64_t vertices = 0;
  std::array<double, 3> box_lo{0, 0, 0}, box_hi{0, 0, 0};
};

/// Collective: the time-step report of the mesh made of every rank's `results` (matvecs over
/// each rank's own tets, the surface vertices summed over the ranks), the same on every rank.
/// The mode position is in local coordinates. When a rank cannot build its part, every rank
/// throws MeshingError (after agreeing, so none is left waiting). `size_by_vs`: the mesh was
/// sized by the results' per-tet vs where vs > 0 (quality::TimeStepReport's ideal follows it).
/// Each rank's products run on `threads` threads (the report does not depend on their count).
quality::TimeStepReport measure_time_step(MPI_Comm comm,
                                          const std::vector<subdomain::SubdomainResult>& results,
                                          const MeshLayout& layout, double fmax, double epw,
                                          bool size_by_vs, int threads);

}  // namespace seistet::mpi
