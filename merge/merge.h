// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// Welding subdomain meshes into one conforming mesh, and the conformity checker.

#include <cstdint>
#include <string>
#include <vector>

#include "core/tet_mesh.h"
#include "subdomain/subdomain.h"

namespace seistet::merge {

/// Welds by id, never by tolerance: boundary vertex i of subdomain s is global vertex
/// inputs[s].vertex_ids[i] (coordinates from `boundary_points`, 3 per global boundary vertex);
/// interior vertices follow all boundary vertices, numbered by an exclusive scan over the
/// subdomains in the given (canonical) order. Tets are made positively oriented (exact
/// orientation predicate; a flat tet throws MeshingError). `region` is set; velocity and
/// target_size are left empty.
TetMesh merge_subdomains(const std::vector<double>& boundary_points,
                         const std::vector<subdomain::SubdomainInput>& inputs,
                         const std::vector<subdomain::SubdomainMesh>& meshes);

struct ConformityReport {
  std::uint64_t tets = 0;
  std::uint64_t non_positive_tets = 0;  ///< orientation not strictly positive (exact)
  std::uint64_t overshared_faces = 0;   ///< faces of more than two tets
  std::uint64_t hull_faces = 0;         ///< faces of exactly one tet
  std::uint64_t open_hull_edges = 0;    ///< hull edges not used by exactly two hull faces
  std::uint64_t duplicate_vertices = 0; ///< vertices with identical coordinates
  std::uint64_t unused_vertices = 0;
  double volume = 0;                    ///< sum of tet volumes
  bool ok() const {
    return non_positive_tets == 0 && overshared_faces == 0 && open_hull_edges == 0 &&
           duplicate_vertices == 0 && unused_vertices == 0;
  }
  std::string describe() const;
};

/// Checks the invariants of a volume mesh: every tet positively oriented, every face shared by at
/// most two tets, a closed hull, no duplicate or unused vertices.
ConformityReport check_conformity(const TetMesh& mesh);

}  // namespace seistet::merge
