// SPDX-License-Identifier: AGPL-3.0-or-later
// HDF5 models: a 3-D dataset and the geometry its attributes state.
#include <hdf5.h>

#include <cstring>
#include <filesystem>
#include <fstream>

#include "core/errors.h"
#include "io/array_layout.h"
#include "io/array_model.h"
#include "io/grid_checks.h"

namespace seistet::io {
namespace {

namespace fs = std::filesystem;

constexpr char kSignature[] = "\x89HDF\r\n\x1a\n";
constexpr std::size_t kSignatureLength = 8;

/// Closes an HDF5 handle with its own close function when it goes out of scope.
class Handle {
 public:
  Handle(hid_t id, herr_t (*close)(hid_t)) : id_(id), close_(close) {}
  ~Handle() {
    if (id_ >= 0) close_(id_);
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  hid_t get() const { return id_; }
  bool valid() const { return id_ >= 0; }

 private:
  hid_t id_;
  herr_t (*close_)(hid_t);
};

/// HDF5's error printing off while it lives: failures become messages here, not stack dumps.
class QuietErrors {
 public:
  QuietErrors() {
    H5Eget_auto2(H5E_DEFAULT, &print_, &data_);
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  }
  ~QuietErrors() { H5Eset_auto2(H5E_DEFAULT, print_, data_); }
  QuietErrors(const QuietErrors&) = delete;
  QuietErrors& operator=(const QuietErrors&) = delete;

 private:
  H5E_auto2_t print_ = nullptr;
  void* data_ = nullptr;
};

bool starts_with_signature(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  char bytes[kSignatureLength];
  return in.read(bytes, kSignatureLength) && std::memcmp(bytes, kSignature, kSignatureLength) == 0;
}

/// The 3-D datasets at the root of `file`, by name.
std::vector<std::string> root_volumes(hid_t file) {
  std::vector<std::string> names;
  H5Literate(
      file, H5_INDEX_NAME, H5_ITER_INC, nullptr,
      [](hid_t group, const char* name, const H5L_info_t*, void* data) -> herr_t {
        const Handle set(H5Dopen2(group, name, H5P_DEFAULT), H5Dclose);  // fails for a group
        if (!set.valid()) return 0;
        const Handle space(H5Dget_space(set.get()), H5Sclose);
        if (H5Sget_simple_extent_ndims(space.get()) == 3) {
          static_cast<std::vector<std::string>*>(data)->push_back(std::string("/") + name);
        }
        return 0;
      },
      &names);
  return names;
}

/// Attribute `name` of `object` as 3 numbers, if it exists.
std::optional<std::array<double, 3>> triple(const std::string& where, hid_t object,
                                            const char* name) {
  if (H5Aexists(object, name) <= 0) return std::nullopt;
  const Handle attribute(H5Aopen(object, name, H5P_DEFAULT), H5Aclose);
  const Handle space(H5Aget_space(attribute.get()), H5Sclose);
  const Handle type(H5Aget_type(attribute.get()), H5Tclose);
  const H5T_class_t type_class = H5Tget_class(type.get());
  if (H5Sget_simple_extent_npoints(space.get()) != 3 ||
      (type_class != H5T_FLOAT && type_class != H5T_INTEGER)) {
    fail(where, std::string("attribute '") + name + "' must be 3 numbers (x, y, z in m)");
  }
  std::array<double, 3> values{};
  if (H5Aread(attribute.get(), H5T_NATIVE_DOUBLE, values.data()) < 0) {
    fail(where, std::string("cannot read attribute '") + name + "'");
  }
  return values;
}

/// Attribute `name` of `object` as a string ("" when it does not exist).
std::string text(const std::string& where, hid_t object, const char* name) {
  if (H5Aexists(object, name) <= 0) return "";
  const Handle attribute(H5Aopen(object, name, H5P_DEFAULT), H5Aclose);
  const Handle type(H5Aget_type(attribute.get()), H5Tclose);
  const Handle space(H5Aget_space(attribute.get()), H5Sclose);
  if (H5Tget_class(type.get()) != H5T_STRING || H5Sget_simple_extent_npoints(space.get()) != 1) {
    fail(where, std::string("attribute '") + name + "' must be one string such as \"xyz\"");
  }
  if (H5Tis_variable_str(type.get()) > 0) {
    const Handle memory(H5Tcopy(H5T_C_S1), H5Tclose);
    H5Tset_size(memory.get(), H5T_VARIABLE);
    H5Tset_cset(memory.get(), H5Tget_cset(type.get()));  // h5py writes UTF-8
    char* value = nullptr;
    if (H5Aread(attribute.get(), memory.get(), &value) < 0 || !value) {
      fail(where, std::string("cannot read attribute '") + name + "'");
    }
    std::string result(value);
    H5free_memory(value);
    return result;
  }
  // Room for a terminator: a fixed-length string of n bytes may use all n.
  const std::size_t size = H5Tget_size(type.get()) + 1;
  std::string value(size, '\0');
  const Handle memory(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(memory.get(), size);
  H5Tset_strpad(memory.get(), H5T_STR_NULLTERM);
  H5Tset_cset(memory.get(), H5Tget_cset(type.get()));
  if (H5Aread(attribute.get(), memory.get(), value.data()) < 0) {
    fail(where, std::string("cannot read attribute '") + name + "'");
  }
  return value.substr(0, value.find('\0'));
}

}  // namespace

std::string hdf5_file_of(const std::string& spec) {
  // The file is the longest prefix before a ':' that is an HDF5 file (paths may hold ':').
  for (std::size_t colon = spec.size();;) {
    const std::string file = spec.substr(0, colon);
    std::error_code error;
    if (fs::is_regular_file(file, error) && starts_with_signature(file)) return file;
    if (colon == 0) return "";
    colon = spec.rfind(':', colon - 1);
    if (colon == std::string::npos) return "";
  }
}

Grid read_hdf5_model(const std::string& spec, const ArrayReadOptions& options,
                     std::vector<std::string>* warnings) {
  const std::string file = hdf5_file_of(spec);
  if (file.empty()) {
    const std::string path = spec.substr(0, spec.find(':'));
    std::error_code error;
    fail(path, fs::exists(path, error) ? "not an HDF5 file (no HDF5 signature at its start)"
                                       : "no such file");
  }
  const QuietErrors quiet;
  const Handle h5(H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  if (!h5.valid()) fail(file, "cannot open as HDF5 (damaged or truncated?)");
  std::string dataset = spec.size() > file.size() ? spec.substr(file.size() + 1) : "";
  if (dataset.empty()) {
    const std::vector<std::string> volumes = root_volumes(h5.get());
    if (volumes.size() != 1) {
      std::string listed;
      for (const auto& v : volumes) listed += (listed.empty() ? "" : ", ") + v;
      fail(file, std::to_string(volumes.size()) + " 3-D datasets at the root" +
                     (listed.empty() ? "" : " (" + listed + ")") +
                     ": name the model's as FILE.h5:/DATASET");
    }
    dataset = volumes.front();
  }
  const std::string where = file + ":" + dataset;
  if (H5Lexists(h5.get(), dataset.c_str(), H5P_DEFAULT) <= 0) {
    std::string listed;
    for (const auto& v : root_volumes(h5.get())) listed += (listed.empty() ? "" : ", ") + v;
    fail(where, "no such dataset" + (listed.empty() ? std::string() : "; 3-D datasets: " + listed));
  }
  const Handle set(H5Dopen2(h5.get(), dataset.c_str(), H5P_DEFAULT), H5Dclose);
  if (!set.valid()) fail(where, "not a dataset");
  const Handle space(H5Dget_space(set.get()), H5Sclose);
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank != 3) {
    fail(where, std::to_string(rank) + " dimensions; a velocity model is a 3-D array");
  }
  hsize_t dims[3];
  H5Sget_simple_extent_dims(space.get(), dims, nullptr);
  const Handle type(H5Dget_type(set.get()), H5Tclose);
  const H5T_class_t type_class = H5Tget_class(type.get());
  if (type_class != H5T_FLOAT && type_class != H5T_INTEGER) {
    fail(where, "not a numeric dataset (seistet reads float and integer arrays)");
  }
  detail::StatedGeometry stated;
  stated.spacing = triple(where, set.get(), "spacing");
  stated.origin = triple(where, set.get(), "origin");
  stated.axes = text(where, set.get(), "axes");
  detail::ArrayLayout layout;
  for (int k = 0; k < 3; ++k) {
    layout.shape[k] =
        dims[k] > (hsize_t{1} << 40) ? std::int64_t{1} << 40 : static_cast<std::int64_t>(dims[k]);
  }
  detail::check_layout(where, layout, !options.axes.empty() ? options.axes : stated.axes);
  std::vector<float> values(
      static_cast<std::size_t>(layout.shape[0] * layout.shape[1] * layout.shape[2]));
  if (H5Dread(set.get(), H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()) < 0) {
    fail(where, "cannot read the data (damaged or truncated file?)");
  }
  (void)warnings;
  return detail::grid_of_array(where, values, layout, options, stated);
}

}  // namespace seistet::io
