// SPDX-License-Identifier: AGPL-3.0-or-later
#include "io/vtu.h"

#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <vector>

#include "core/errors.h"
#include "io/temp_file.h"

namespace seistet::io {

namespace {

// The appended data are the in-memory bytes, declared LittleEndian in the header.
static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "the VTU writer assumes little endian");

constexpr std::uint8_t kVtkTetra = 10, kVtkTriangle = 5;

// One appended DataArray: its XML element and the size of its raw block.
struct ArrayLayout {
  const char* vtk_type;
  const char* name;
  int components;
  std::size_t values;
  std::size_t value_bytes;
};

std::size_t block_bytes(const ArrayLayout& array) {
  return sizeof(std::uint64_t) + array.values * array.value_bytes;
}

std::string data_array_xml(const ArrayLayout& array, std::size_t offset) {
  std::string xml =
      "        <DataArray type=\"" + std::string(array.vtk_type) + "\" Name=\"" + array.name + "\"";
  if (array.components > 1)
    xml += " NumberOfComponents=\"" + std::to_string(array.components) + "\"";
  return xml + " format=\"appended\" offset=\"" + std::to_string(offset) + "\"/>\n";
}

// Block prefix: the byte count of the data that follows (header_type="UInt64").
void write_block_size(TempFile& file, const ArrayLayout& array) {
  file.write_value<std::uint64_t>(array.values * array.value_bytes);
}

void check_per_tet_size(std::size_t size, std::size_t tets, const char* name) {
  if (size != 0 && size != tets)
    throw std::invalid_argument(std::string("TetMesh::") + name + " has " + std::to_string(size) +
                                " entries for " + std::to_string(tets) + " tets");
}

}  // namespace

void write_vtu(const TetMesh& mesh, const std::string& path) {
  const std::size_t vertex_count = mesh.vertex_count();
  const std::size_t tet_count = mesh.tet_count();
  check_per_tet_size(mesh.region.size(), tet_count, "region");
  check_per_tet_size(mesh.velocity.size(), tet_count, "velocity");
  check_per_tet_size(mesh.target_size.size(), tet_count, "target_size");
  check_per_tet_size(mesh.boundary.size(), tet_count, "boundary");
  check_per_tet_size(mesh.vs.size(), tet_count, "vs");
  check_per_tet_size(mesh.rho.size(), tet_count, "rho");
  // The tagged faces follow the tets as triangles, each with its tet's cell data.
  const std::vector<TaggedFace> faces = tagged_faces(mesh);
  const std::size_t cell_count = tet_count + faces.size();

  const ArrayLayout points{"Float64", "Points", 3, 3 * vertex_count, sizeof(double)};
  const ArrayLayout connectivity{"Int64", "connectivity", 1, 4 * tet_count + 3 * faces.size(),
                                 sizeof(std::int64_t)};
  const ArrayLayout offsets{"Int64", "offsets", 1, cell_count, sizeof(std::int64_t)};
  const ArrayLayout types{"UInt8", "types", 1, cell_count, sizeof(std::uint8_t)};
  const ArrayLayout region{"Int32", "region", 1, cell_count, sizeof(std::int32_t)};
  const ArrayLayout velocity{"Float32", "velocity", 1, cell_count, sizeof(float)};
  const ArrayLayout target_size{"Float32", "target_size", 1, cell_count, sizeof(float)};
  const ArrayLayout vs{"Float32", "vs", 1, cell_count, sizeof(float)};
  const ArrayLayout rho{"Float32", "rho", 1, cell_count, sizeof(float)};
  const ArrayLayout boundary{"Int32", "boundary", 1, cell_count, sizeof(std::int32_t)};

  std::vector<const ArrayLayout*> cell_data;
  if (!mesh.region.empty()) cell_data.push_back(&region);
  if (!mesh.velocity.empty()) cell_data.push_back(&velocity);
  if (!mesh.target_size.empty()) cell_data.push_back(&target_size);
  if (!mesh.vs.empty()) cell_data.push_back(&vs);
  if (!mesh.rho.empty()) cell_data.push_back(&rho);
  if (!mesh.boundary.empty()) cell_data.push_back(&boundary);

  std::string header =
      "<?xml version=\"1.0\"?>\n"
      "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" "
      "header_type=\"UInt64\">\n"
      "  <UnstructuredGrid>\n"
      "    <Piece NumberOfPoints=\"" +
      std::to_string(vertex_count) + "\" NumberOfCells=\"" + std::to_string(cell_count) + "\">\n";
  // Blocks follow each other in the order their elements appear; one statement per array keeps
  // that order (operands of a + chain may be evaluated in any order).
  std::size_t offset = 0;
  auto append_array = [&header, &offset](const ArrayLayout& array) {
    header += data_array_xml(array, offset);
    offset += block_bytes(array);
  };
  header += "      <Points>\n";
  append_array(points);
  header += "      </Points>\n      <Cells>\n";
  append_array(connectivity);
  append_array(offsets);
  append_array(types);
  header += "      </Cells>\n";
  if (!cell_data.empty()) {
    header += "      <CellData Scalars=\"" + std::string(cell_data.front()->name) + "\">\n";
    for (const ArrayLayout* array : cell_data) append_array(*array);
    header += "      </CellData>\n";
  }
  header +=
      "    </Piece>\n"
      "  </UnstructuredGrid>\n"
      "  <AppendedData encoding=\"raw\">\n"
      "   _";

  TempFile file(path, "VTU");
  file.write(header.data(), header.size());

  write_block_size(file, points);
  for (std::size_t v = 0; v < vertex_count; ++v)
    for (int axis = 0; axis < 3; ++axis)
      file.write_value(mesh.coords[3 * v + axis] + mesh.origin[axis]);

  write_block_size(file, connectivity);
  for (const std::uint64_t vertex : mesh.tets) {
    // A bad index would make readers crash or index out of bounds; refuse it here.
    if (vertex >= vertex_count)
      throw std::invalid_argument("tet vertex index " + std::to_string(vertex) + " of " +
                                  std::to_string(vertex_count) + " vertices");
    file.write_value(static_cast<std::int64_t>(vertex));
  }
  for (const TaggedFace& f : faces)
    for (const std::uint64_t vertex : f.vertices)
      file.write_value(static_cast<std::int64_t>(vertex));

  write_block_size(file, offsets);
  for (std::size_t t = 1; t <= tet_count; ++t) file.write_value(static_cast<std::int64_t>(4 * t));
  for (std::size_t k = 1; k <= faces.size(); ++k)
    file.write_value(static_cast<std::int64_t>(4 * tet_count + 3 * k));

  write_block_size(file, types);
  for (std::size_t t = 0; t < tet_count; ++t) file.write_value(kVtkTetra);
  for (std::size_t k = 0; k < faces.size(); ++k) file.write_value(kVtkTriangle);

  // A per-tet array, then its values at the faces' tets.
  const auto per_cell = [&](const ArrayLayout& layout, const auto& values) {
    if (values.empty()) return;
    write_block_size(file, layout);
    file.write(values.data(), values.size() * sizeof(values[0]));
    for (const TaggedFace& f : faces) file.write_value(values[f.tet]);
  };
  per_cell(region, mesh.region);
  per_cell(velocity, mesh.velocity);
  per_cell(target_size, mesh.target_size);
  per_cell(vs, mesh.vs);
  per_cell(rho, mesh.rho);
  if (!mesh.boundary.empty()) {
    write_block_size(file, boundary);
    for (std::size_t t = 0; t < tet_count; ++t) file.write_value(std::int32_t{0});
    for (const TaggedFace& f : faces) file.write_value(static_cast<std::int32_t>(f.tag));
  }

  const std::string footer = "\n  </AppendedData>\n</VTKFile>\n";
  file.write(footer.data(), footer.size());
  file.commit();
}

}  // namespace seistet::io
