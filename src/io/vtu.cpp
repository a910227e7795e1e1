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

namespace seistet::io {

namespace {

// The appended data are the in-memory bytes, declared LittleEndian in the header.
static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "the VTU writer assumes little endian");

constexpr std::uint8_t kVtkTetra = 10;
constexpr std::size_t kBufferBytes = std::size_t{8} << 20;

// Output under a temporary name next to the target, renamed by commit(). Until then the
// destructor removes it, so a failure (or any exception while writing) leaves nothing behind.
class TempFile {
 public:
  explicit TempFile(const std::string& path)
      : path_(path), temp_path_(path + ".tmp-" + std::to_string(::getpid())) {
    file_ = std::fopen(temp_path_.c_str(), "wb");
    if (file_ == nullptr) fail();
  }
  TempFile(const TempFile&) = delete;
  TempFile& operator=(const TempFile&) = delete;
  ~TempFile() {
    if (committed_) return;
    if (file_ != nullptr) std::fclose(file_);
    std::remove(temp_path_.c_str());
  }

  void write(const void* data, std::size_t bytes) {
    if (used_ + bytes > buffer_.size()) flush();
    if (bytes >= buffer_.size()) {
      write_through(data, bytes);
    } else {
      std::memcpy(buffer_.data() + used_, data, bytes);
      used_ += bytes;
    }
  }
  template <typename T>
  void write_value(T value) {
    write(&value, sizeof value);
  }

  void commit() {
    flush();
    std::FILE* file = file_;
    file_ = nullptr;
    if (std::fclose(file) != 0) fail();
    if (std::rename(temp_path_.c_str(), path_.c_str()) != 0) fail();
    committed_ = true;
  }

 private:
  void flush() {
    write_through(buffer_.data(), used_);
    used_ = 0;
  }
  void write_through(const void* data, std::size_t bytes) {
    if (bytes > 0 && std::fwrite(data, 1, bytes, file_) != bytes) fail();
  }
  [[noreturn]] void fail() const {
    throw InputError("cannot write VTU file '" + path_ + "': " + std::strerror(errno));
  }

  std::string path_, temp_path_;
  std::FILE* file_ = nullptr;
  std::vector<char> buffer_ = std::vector<char>(kBufferBytes);
  std::size_t used_ = 0;
  bool committed_ = false;
};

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

  const ArrayLayout points{"Float64", "Points", 3, 3 * vertex_count, sizeof(double)};
  const ArrayLayout connectivity{"Int64", "connectivity", 1, 4 * tet_count, sizeof(std::int64_t)};
  const ArrayLayout offsets{"Int64", "offsets", 1, tet_count, sizeof(std::int64_t)};
  const ArrayLayout types{"UInt8", "types", 1, tet_count, sizeof(std::uint8_t)};
  const ArrayLayout region{"Int32", "region", 1, tet_count, sizeof(std::int32_t)};
  const ArrayLayout velocity{"Float32", "velocity", 1, tet_count, sizeof(float)};
  const ArrayLayout target_size{"Float32", "target_size", 1, tet_count, sizeof(float)};

  std::vector<const ArrayLayout*> cell_data;
  if (!mesh.region.empty()) cell_data.push_back(&region);
  if (!mesh.velocity.empty()) cell_data.push_back(&velocity);
  if (!mesh.target_size.empty()) cell_data.push_back(&target_size);

  std::string header =
      "<?xml version=\"1.0\"?>\n"
      "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" "
      "header_type=\"UInt64\">\n"
      "  <UnstructuredGrid>\n"
      "    <Piece NumberOfPoints=\"" +
      std::to_string(vertex_count) + "\" NumberOfCells=\"" + std::to_string(tet_count) + "\">\n";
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

  TempFile file(path);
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

  write_block_size(file, offsets);
  for (std::size_t t = 1; t <= tet_count; ++t) file.write_value(static_cast<std::int64_t>(4 * t));

  write_block_size(file, types);
  for (std::size_t t = 0; t < tet_count; ++t) file.write_value(kVtkTetra);

  if (!mesh.region.empty()) {
    write_block_size(file, region);
    file.write(mesh.region.data(), mesh.region.size() * sizeof(std::int32_t));
  }
  if (!mesh.velocity.empty()) {
    write_block_size(file, velocity);
    file.write(mesh.velocity.data(), mesh.velocity.size() * sizeof(float));
  }
  if (!mesh.target_size.empty()) {
    write_block_size(file, target_size);
    file.write(mesh.target_size.data(), mesh.target_size.size() * sizeof(float));
  }

  const std::string footer = "\n  </AppendedData>\n</VTKFile>\n";
  file.write(footer.data(), footer.size());
  file.commit();
}

}  // namespace seistet::io
