// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// `seistet mesh` over the ranks of a communicator: rank 0 builds the surfaces, every rank meshes
// subdomains, and the ranks write one PUML HDF5 file together.

#include <mpi.h>

#include <functional>
#include <optional>
#include <string>

#include "core/grid.h"
#include "io/msh.h"
#include "pipeline/pipeline.h"

namespace seistet::mpi {

struct MeshJob {
  std::string model;   ///< as given: a .rsf path or builtin:NAME (for the report)
  std::string prefix;  ///< output prefix
  MeshOptions options;
  bool write_h5 = true;    ///< PREFIX.h5 + PREFIX.xdmf (PUML layout)
  bool write_vtu = false;  ///< PREFIX.vtu: gathers the whole mesh on rank 0 (small meshes)
  /// PREFIX.msh (Gmsh, 4.1 or 2.2): gathers the whole mesh on rank 0, as write_vtu.
  std::optional<io::MshVersion> write_msh;
  /// Every mesh file in z-up coordinates (depth negative), tets positive, tags on the same
  /// faces; report.json's positions stay model coordinates (z down).
  bool z_up = false;
};

/// Collective. Rank 0 loads the model (`load`, called on rank 0 only) and prepares the
/// subdomains; the volume stage runs on every rank (schedule); vertex ids come from an exclusive
/// scan over the canonical subdomain order, so the files do not depend on the rank count. All
/// outputs (PREFIX.h5, .xdmf, .vtu, .msh, .report.json) are written under temporary names and
/// renamed once every rank has succeeded. Returns the exit code, the same on every rank: 0 success,
/// 2 bad input or options, 3 meshing failed (a failing subdomain aborts the job with code 3).
/// Messages go to stderr from rank 0; the summary to stdout.
int run_mesh_job(MPI_Comm comm, const MeshJob& job, const std::function<Grid()>& load);

}  // namespace seistet::mpi
