// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// The mesh in SeisSol's PUML HDF5 layout, written collectively: every rank writes its own rows.

#include <mpi.h>

#include <cstdint>
#include <string>
#include <vector>

namespace seistet::mpi {

/// Rows of the global arrays that one rank holds, by first row. Pieces of one rank are sorted by
/// offset and do not overlap those of other ranks; together they cover every row once.
struct TetPiece {
  std::uint64_t first_tet = 0;
  std::vector<std::uint64_t> connect;  ///< 4 global vertex ids per tet
  std::vector<std::int32_t> group;     ///< region per tet
  std::vector<std::int32_t> boundary;  ///< PUML "i32" face tags per tet
  std::vector<float> velocity;         ///< per tet
  std::vector<float> vs, rho;          ///< per tet, where the model has them
};
/// Which per-tet elastic properties a mesh file holds.
struct ElasticData {
  bool vs = false, rho = false;
};
struct VertexPiece {
  std::uint64_t first_vertex = 0;
  std::vector<double> geometry;  ///< 3 per vertex
};

/// Collective over `comm`: creates `path` (truncating it) and writes /connect uint64 (nTets, 4),
/// /geometry float64 (nVertices, 3), /group int32 (nTets), /boundary int32 (nTets) with root
/// attribute boundary-format = "i32", /velocity float32 (nTets), and /vs and /rho float32
/// (nTets) when `with.vs`, `with.rho`, by collective hyperslab writes (MPI-IO). `with` must be
/// the same on every rank. Throws std::runtime_error naming the file when HDF5 fails.
void write_puml(MPI_Comm comm, const std::string& path, std::uint64_t total_tets,
                std::uint64_t total_vertices, const std::vector<TetPiece>& tets,
                const std::vector<VertexPiece>& vertices, ElasticData with = {});

/// The XDMF text that lets ParaView open `h5_name` (a path relative to the XDMF file), with
/// the vs and rho attributes the file has.
std::string puml_xdmf(const std::string& h5_name, std::uint64_t total_tets,
                      std::uint64_t total_vertices, ElasticData with = {});

}  // namespace seistet::mpi
