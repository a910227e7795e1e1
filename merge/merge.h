// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// Welding subdomain meshes into one conforming mesh, and the conformity checker.

#include <cstdint>
#include <string>
#include <vector>

#include "core/tet_mesh.h"
#include "subdomain/task.h"

namespace seistet::merge {

/// Global numbering: all boundary vertices first (ids of the sized complex), then each
/// subdomain's interior vertices in canonical order, by an exclusive scan of their counts.
/// Returns the first global id of each subdomain's interior vertices.
std::vector<std::uint64_t> interior_offsets(std::uint64_t boundary_count,
                                            const std::vector<std::uint64_t>& interior_counts);

/// Global vertex id of local vertex `v` of `result`, whose interior vertices start at `offset`.
inline std::uint64_t global_vertex(const subdomain::SubdomainResult& result, std::uint64_t offset,
                                   std::uint32_t v) {
  const std::size_t nb = result.boundary_ids.size();
  return v < nb ? result.boundary_ids[v] : offset + (v - nb);
}

/// Welds by id, never by tolerance: coordinates of boundary vertices come from
/// `boundary_points` (3 per global boundary vertex), results are taken in the given (canonical)
/// order. Tets keep their (positive) orientation; region, velocity, vs, rho, target size and
/// boundary tags are copied.
/// Throws MeshingError when a result refers to a boundary vertex that does not exist.
TetMesh merge_subdomains(const std::vector<double>& boundary_points,
                         const std::vector<subdomain::SubdomainResult>& results);

struct ConformityReport {
  std::uint64_t tets = 0;
  std::uint64_t non_positive_tets = 0;  ///< orientation not strictly positive (exact)
  std::uint64_t overshared_faces = 0;   ///< faces of more than two tets
  std::uint64_t hull_faces = 0;         ///< faces of exactly one tet
  std::uint64_t open_hull_edges = 0;    ///< hull edges not used by exactly two hull faces
  std::uint64_t duplicate_vertices = 0; ///< vertices with identical coordinates
  std::uint64_t unused_vertices = 0;
  /// With boundary tags (TetMesh::boundary): hull faces tagged 0, and interior face sides with a
  /// tag (PUML: every hull face is free surface or absorbing, no inner face is).
  std::uint64_t untagged_hull_faces = 0, tagged_interior_faces = 0;
  double volume = 0;                    ///< sum of tet volumes
  bool ok() const {
    return non_positive_tets == 0 && overshared_faces == 0 && open_hull_edges == 0 &&
           duplicate_vertices == 0 && unused_vertices == 0 && untagged_hull_faces == 0 &&
           tagged_interior_faces == 0;
  }
  std::string describe() const;
};

/// Checks the invariants of a volume mesh: every tet positively oriented, every face shared by at
/// most two tets, a closed hull, no duplicate or unused vertices, and where the mesh has boundary
/// tags every hull face tagged and no interior one.
ConformityReport check_conformity(const TetMesh& mesh);

}  // namespace seistet::merge
