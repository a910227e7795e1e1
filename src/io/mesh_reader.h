// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// Reading tetrahedral meshes back: what seistet writes, and Gmsh files of other tools.

#include <string>

#include "core/tet_mesh.h"

namespace seistet::io {

/// Reads a mesh by its extension: a PUML HDF5 file (.h5: /connect, /geometry, /group,
/// /boundary, optional /velocity, /vs, /rho), a VTU file as write_vtu writes it (.vtu: tets
/// and tagged triangles, appended raw data), or Gmsh ASCII MSH 2.2 or 4.1 (.msh, any writer:
/// tets with their physical tag as region, seistet's own "region_R" volumes back to R, triangles
/// of physical tag 1 or 5 as free-surface or absorbing faces of the tets they bound, element
/// data "velocity", "vs", "rho"). Coordinates as the file has them (origin 0). Throws
/// InputError naming the file and what is wrong for a missing, truncated, foreign or
/// inconsistent file (indices past the nodes, unknown element types of a tet mesh, no tets).
TetMesh read_mesh(const std::string& path);

}  // namespace seistet::io
