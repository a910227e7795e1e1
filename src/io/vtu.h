// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// VTK XML unstructured grid writer.

#include <string>

#include "core/tet_mesh.h"

namespace seistet::io {

/// Writes the mesh as VTK XML UnstructuredGrid 1.0, binary appended (raw, UInt64 header), model
/// coordinates (origin added) as Float64, connectivity and offsets Int64; the tets (VTK_TETRA),
/// then the tagged faces (TetMesh::boundary) as VTK_TRIANGLE cells, so that ParaView and meshio
/// keep the boundary; cell data Int32 "region", Float32 "velocity", "vs", "rho", "target_size"
/// (a triangle has its tet's) and Int32 "boundary" (0 for a tet, the face tag for a triangle),
/// each only when the mesh has it. Written
/// under `path + ".tmp-<pid>"` and renamed on success. Throws InputError naming the path on I/O
/// failure (nothing is left behind), std::invalid_argument for an inconsistent mesh (per-tet array
/// sizes, vertex indices).
void write_vtu(const TetMesh& mesh, const std::string& path);

}  // namespace seistet::io
