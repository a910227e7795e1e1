// SPDX-License-Identifier: AGPL-3.0-or-later
#include "mpi/puml_writer.h"

#include <fmt/format.h>
#include <hdf5.h>

#include <stdexcept>

namespace seistet::mpi {
namespace {

/// An HDF5 identifier closed on scope exit.
class Handle {
 public:
  Handle(hid_t id, herr_t (*close)(hid_t), const std::string& what) : id_(id), close_(close) {
    if (id_ < 0) throw std::runtime_error(what);
  }
  ~Handle() {
    if (id_ >= 0) close_(id_);
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  operator hid_t() const { return id_; }

 private:
  hid_t id_;
  herr_t (*close_)(hid_t);
};

void check(herr_t status, const std::string& what) {
  if (status < 0) throw std::runtime_error(what);
}

/// One dataset of `rows` x `columns`, written collectively from the pieces' rows: piece i starts
/// at global row firsts[i] and holds values[i] (row-major, `columns` per row).
template <typename T>
void write_dataset(hid_t file, const std::string& path, const char* name, hid_t type,
                   std::uint64_t rows, hsize_t columns, const std::vector<std::uint64_t>& firsts,
                   const std::vector<const std::vector<T>*>& values) {
  const std::string what = "cannot write /" + std::string(name) + " of " + path;
  const int rank = columns > 1 ? 2 : 1;
  const hsize_t dims[2] = {rows, columns};
  Handle file_space(H5Screate_simple(rank, dims, nullptr), H5Sclose, what);
  // No modification times in the object headers: the file depends only on the mesh.
  Handle creation(H5Pcreate(H5P_DATASET_CREATE), H5Pclose, what);
  check(H5Pset_obj_track_times(creation, 0), what);
  Handle dataset(H5Dcreate2(file, name, type, file_space, H5P_DEFAULT, creation, H5P_DEFAULT),
                 H5Dclose, what);
  std::vector<T> local;
  check(H5Sselect_none(file_space), what);
  for (std::size_t i = 0; i < firsts.size(); ++i) {
    const hsize_t n = values[i]->size() / columns;
    if (n == 0) continue;
    const hsize_t start[2] = {firsts[i], 0}, count[2] = {n, columns};
    check(H5Sselect_hyperslab(file_space, H5S_SELECT_OR, start, nullptr, count, nullptr), what);
    local.insert(local.end(), values[i]->begin(), values[i]->end());
  }
  const hsize_t local_dims[2] = {local.size() / columns, columns};
  Handle memory_space(H5Screate_simple(rank, local_dims, nullptr), H5Sclose, what);
  Handle transfer(H5Pcreate(H5P_DATASET_XFER), H5Pclose, what);
  check(H5Pset_dxpl_mpio(transfer, H5FD_MPIO_COLLECTIVE), what);
  check(H5Dwrite(dataset, type, memory_space, file_space, transfer, local.data()), what);
}

}  // namespace

void write_puml(MPI_Comm comm, const std::string& path, std::uint64_t total_tets,
                std::uint64_t total_vertices, const std::vector<TetPiece>& tets,
                const std::vector<VertexPiece>& vertices, ElasticData with) {
  const std::string what = "cannot create " + path;
  Handle access(H5Pcreate(H5P_FILE_ACCESS), H5Pclose, what);
  check(H5Pset_fapl_mpio(access, comm, MPI_INFO_NULL), what);
  Handle file(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, access), H5Fclose, what);

  std::vector<std::uint64_t> tet_firsts, vertex_firsts;
  std::vector<const std::vector<std::uint64_t>*> connect;
  std::vector<const std::vector<std::int32_t>*> group, boundary;
  std::vector<const std::vector<float>*> velocity, vs, rho;
  std::vector<const std::vector<double>*> geometry;
  for (const TetPiece& p : tets) {
    tet_firsts.push_back(p.first_tet);
    connect.push_back(&p.connect);
    group.push_back(&p.group);
    boundary.push_back(&p.boundary);
    velocity.push_back(&p.velocity);
    vs.push_back(&p.vs);
    rho.push_back(&p.rho);
  }
  for (const VertexPiece& p : vertices) {
    vertex_firsts.push_back(p.first_vertex);
    geometry.push_back(&p.geometry);
  }
  write_dataset(file, path, "connect", H5T_STD_U64LE, total_tets, 4, tet_firsts, connect);
  write_dataset(file, path, "geometry", H5T_IEEE_F64LE, total_vertices, 3, vertex_firsts, geometry);
  write_dataset(file, path, "group", H5T_STD_I32LE, total_tets, 1, tet_firsts, group);
  write_dataset(file, path, "boundary", H5T_STD_I32LE, total_tets, 1, tet_firsts, boundary);
  write_dataset(file, path, "velocity", H5T_IEEE_F32LE, total_tets, 1, tet_firsts, velocity);
  if (with.vs) write_dataset(file, path, "vs", H5T_IEEE_F32LE, total_tets, 1, tet_firsts, vs);
  if (with.rho) write_dataset(file, path, "rho", H5T_IEEE_F32LE, total_tets, 1, tet_firsts, rho);

  // As PUMGen writes it: a scalar, variable-length ASCII string.
  Handle string_type(H5Tcopy(H5T_C_S1), H5Tclose, what);
  check(H5Tset_size(string_type, H5T_VARIABLE), what);
  Handle scalar(H5Screate(H5S_SCALAR), H5Sclose, what);
  Handle attribute(
      H5Acreate2(file, "boundary-format", string_type, scalar, H5P_DEFAULT, H5P_DEFAULT), H5Aclose,
      what);
  const char* format = "i32";
  check(H5Awrite(attribute, string_type, &format), what);
}

std::string puml_xdmf(const std::string& h5_name, std::uint64_t total_tets,
                      std::uint64_t total_vertices, ElasticData with) {
  std::string elastic_attributes;
  for (const auto& [name, present] : {std::pair{"vs", with.vs}, std::pair{"rho", with.rho}}) {
    if (!present) continue;
    elastic_attributes += fmt::format(
        R"(   <Attribute Name="{1}" Center="Cell">
    <DataItem NumberType="Float" Precision="4" Format="HDF" Dimensions="{0}">{2}:/{1}</DataItem>
   </Attribute>
)",
        total_tets, name, h5_name);
  }
  return fmt::format(
      R"(<?xml version="1.0" ?>
<!DOCTYPE Xdmf SYSTEM "Xdmf.dtd" []>
<Xdmf Version="2.0">
 <Domain>
  <Grid Name="seistet mesh" GridType="Uniform">
   <Topology TopologyType="Tetrahedron" NumberOfElements="{0}">
    <DataItem NumberType="Int" Precision="8" Format="HDF" Dimensions="{0} 4">{2}:/connect</DataItem>
   </Topology>
   <Geometry name="geo" GeometryType="XYZ" NumberOfElements="{1}">
    <DataItem NumberType="Float" Precision="8" Format="HDF" Dimensions="{1} 3">{2}:/geometry</DataItem>
   </Geometry>
   <Attribute Name="group" Center="Cell">
    <DataItem NumberType="Int" Precision="4" Format="HDF" Dimensions="{0}">{2}:/group</DataItem>
   </Attribute>
   <Attribute Name="boundary" Center="Cell">
    <DataItem NumberType="Int" Precision="4" Format="HDF" Dimensions="{0}">{2}:/boundary</DataItem>
   </Attribute>
   <Attribute Name="velocity" Center="Cell">
    <DataItem NumberType="Float" Precision="4" Format="HDF" Dimensions="{0}">{2}:/velocity</DataItem>
   </Attribute>
{3}  </Grid>
 </Domain>
</Xdmf>
)",
      total_tets, total_vertices, h5_name, elastic_attributes);
}

}  // namespace seistet::mpi
