// SPDX-License-Identifier: AGPL-3.0-or-later
// NumPy .npy and HDF5 models: layouts (axis orders, C and Fortran order, dtypes, byte orders),
// the geometry from options or attributes, and broken files.
#include <gtest/gtest.h>
#include <hdf5.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "core/errors.h"
#include "io/array_model.h"
#include "io/mesh_reader.h"

namespace seistet::io {
namespace {

namespace fs = std::filesystem;

std::string test_directory() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const fs::path dir = fs::path(SEISTET_TEST_TMP) / (std::string("arrays_") + info->name());
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir.string();
}

constexpr std::int64_t kNx = 4, kNy = 3, kNz = 5;

/// A distinct velocity per node.
float velocity(std::int64_t ix, std::int64_t iy, std::int64_t iz) {
  return static_cast<float>(1500 + 100 * iz + 10 * ix + iy);
}

/// A .npy file of `data` (raw element bytes) with the given header fields.
std::string npy_bytes(const std::string& descr, bool fortran, const std::string& shape,
                      const std::string& data, int version = 1) {
  std::string header = "{'descr': '" + descr +
                       "', 'fortran_order': " + (fortran ? "True" : "False") +
                       ", 'shape': " + shape + ", }";
  const std::size_t preamble = version == 1 ? 10 : 12;
  while ((preamble + header.size() + 1) % 64 != 0) header += ' ';
  header += '\n';
  std::string out = "\x93NUMPY";
  out += static_cast<char>(version);
  out += '\0';
  const std::size_t n = header.size();
  out += static_cast<char>(n & 0xff);
  out += static_cast<char>((n >> 8) & 0xff);
  if (version != 1) out += std::string(2, '\0');
  return out + header + data;
}

/// The test cube as elements of type T in the order `axes` (first index first) names, C order,
/// bytes reversed when `swap`.
template <typename T>
std::string elements(const std::string& axes, bool swap = false) {
  const std::int64_t n[3] = {kNx, kNy, kNz};
  int axis[3];
  for (int k = 0; k < 3; ++k) axis[k] = static_cast<int>(std::string("xyz").find(axes[k]));
  std::string out;
  std::int64_t i[3];
  for (i[0] = 0; i[0] < n[axis[0]]; ++i[0]) {
    for (i[1] = 0; i[1] < n[axis[1]]; ++i[1]) {
      for (i[2] = 0; i[2] < n[axis[2]]; ++i[2]) {
        std::int64_t at[3];
        for (int k = 0; k < 3; ++k) at[axis[k]] = i[k];
        const T value = static_cast<T>(velocity(at[0], at[1], at[2]));
        char bytes[sizeof(T)];
        std::memcpy(bytes, &value, sizeof(T));
        if (swap) std::reverse(bytes, bytes + sizeof(T));
        out.append(bytes, sizeof(T));
      }
    }
  }
  return out;
}

std::string shape_of(const std::string& axes) {
  const std::int64_t n[3] = {kNx, kNy, kNz};
  std::string s = "(";
  for (int k = 0; k < 3; ++k) {
    s += std::to_string(n[std::string("xyz").find(axes[k])]) + (k < 2 ? ", " : ")");
  }
  return s;
}

void write(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
}

ArrayReadOptions spaced(const std::string& axes = "") {
  ArrayReadOptions o;
  o.axes = axes;
  o.dx = 10;
  o.dy = 20;
  o.dz = 5;
  return o;
}

void expect_test_cube(const Grid& g) {
  ASSERT_EQ(g.nx, kNx);
  ASSERT_EQ(g.ny, kNy);
  ASSERT_EQ(g.nz, kNz);
  for (std::int64_t iy = 0; iy < kNy; ++iy) {
    for (std::int64_t ix = 0; ix < kNx; ++ix) {
      for (std::int64_t iz = 0; iz < kNz; ++iz) {
        EXPECT_EQ(g.velocity[g.index(ix, iy, iz)], velocity(ix, iy, iz)) << ix << iy << iz;
      }
    }
  }
}

std::string error_of(const std::function<void()>& read) {
  try {
    read();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(Npy, EveryLayoutGivesTheSameGrid) {
  const std::string dir = test_directory();
  struct Case {
    std::string name, descr, axes, data;
    bool fortran = false;
    int version = 1;
  };
  const std::vector<Case> cases = {
      {"xyz_f4", "<f4", "xyz", elements<float>("xyz")},
      {"zyx_f8_big", ">f8", "zyx", elements<double>("zyx", true)},
      // Fortran order of an (x, y, z) array stores x fastest: the C order of its reverse.
      {"xyz_fortran", "<f4", "xyz", elements<float>("zyx"), true},
      {"yxz_i2", "<i2", "yxz", elements<std::int16_t>("yxz")},
      {"zxy_u4_v2", "<u4", "zxy", elements<std::uint32_t>("zxy"), false, 2},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    const std::string path = dir + "/" + c.name + ".npy";
    write(path, npy_bytes(c.descr, c.fortran, shape_of(c.axes), c.data, c.version));
    EXPECT_TRUE(looks_like_npy(path));
    const Grid g = read_npy(path, spaced(c.axes));
    expect_test_cube(g);
    EXPECT_EQ(g.dx, 10);
    EXPECT_EQ(g.dy, 20);
    EXPECT_EQ(g.dz, 5);
  }
}

TEST(Npy, BrokenFilesAreRejectedNamingTheCause) {
  const std::string dir = test_directory();
  const std::string good = npy_bytes("<f4", false, shape_of("xyz"), elements<float>("xyz"));
  const auto expect_error = [&](const std::string& name, const std::string& bytes,
                                const std::string& words, const ArrayReadOptions& options) {
    const std::string path = dir + "/" + name + ".npy";
    if (!bytes.empty()) write(path, bytes);
    const std::string message = error_of([&] { read_npy(path, options); });
    EXPECT_NE(message.find(path), std::string::npos) << name << ": " << message;
    EXPECT_NE(message.find(words), std::string::npos)
        << name << ": expected '" << words << "' in: " << message;
  };
  expect_error("missing", "", "no such file", spaced());
  expect_error("magic", "\x93NUMPX" + good.substr(6), "not a NumPy .npy file", spaced());
  expect_error("short", good.substr(0, 40), "runs past the end", spaced());
  expect_error("truncated", good.substr(0, good.size() - 4), "shorter than the", spaced());
  expect_error("complex", npy_bytes("<c8", false, shape_of("xyz"), elements<double>("xyz")),
               "dtype '<c8'", spaced());
  expect_error("two_d", npy_bytes("<f4", false, "(12, 5)", elements<float>("xyz")), "2 dimensions",
               spaced());
  expect_error("thin", npy_bytes("<f4", false, "(4, 1, 5)", elements<float>("xyz")),
               "one node thick", spaced());
  expect_error("no_spacing", good, "give --dx, --dy and --dz", ArrayReadOptions{});
  expect_error("axes", good, "axes 'xxz'", spaced("xxz"));
  {
    std::string nan = elements<float>("xyz");
    const float value = std::nanf("");
    for (std::size_t i = 0; i < nan.size(); i += 4) std::memcpy(&nan[i], &value, 4);
    expect_error("air", npy_bytes("<f4", false, shape_of("xyz"), nan), "every node is air",
                 spaced());
  }
  {
    std::string fast = elements<float>("xyz");
    const float value = 1e9f;
    std::memcpy(&fast[8], &value, 4);
    expect_error("fast", npy_bytes("<f4", false, shape_of("xyz"), fast), "implausible velocity",
                 spaced());
  }
  ArrayReadOptions huge = spaced();
  huge.dx = 1e308;
  expect_error("huge_spacing", good, "spacing along x", huge);
  // Trailing bytes are read past with a warning.
  const std::string path = dir + "/trailing.npy";
  write(path, good + "junk");
  std::vector<std::string> warnings;
  expect_test_cube(read_npy(path, spaced(), &warnings));
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("4 bytes after"), std::string::npos) << warnings[0];
}

TEST(Npy, FuzzedFilesAreReadOrRejectedWithInputError) {
  const std::string dir = test_directory();
  const std::string good = npy_bytes("<f4", false, shape_of("xyz"), elements<float>("xyz"));
  std::mt19937 random(1221);
  int accepted = 0, rejected = 0;
  const std::string path = dir + "/fuzzed.npy";
  for (int round = 0; round < 300; ++round) {
    std::string bytes = good;
    for (int k = 1 + static_cast<int>(random() % 3); k > 0; --k) {
      if (random() % 4 == 0) {
        bytes.resize(random() % (bytes.size() + 40));
      } else if (!bytes.empty()) {
        bytes[random() % std::min<std::size_t>(bytes.size(), 140)] = static_cast<char>(random());
      }
    }
    write(path, bytes);
    try {
      const Grid g = read_npy(path, spaced());
      EXPECT_EQ(g.velocity.size(), g.node_count());
      ++accepted;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
      ++rejected;
    } catch (const std::exception& e) {
      ADD_FAILURE() << "round " << round << ": " << e.what();
    }
  }
  EXPECT_GT(accepted, 20);
  EXPECT_GT(rejected, 100);
}

/// An HDF5 file with a float dataset of the test cube in `axes` order at `name`, and the given
/// attributes (spacing/origin as 3 doubles when non-empty, axes as a string when non-empty).
void write_hdf5(const std::string& path, const std::string& name, const std::string& axes,
                const std::vector<double>& spacing, const std::vector<double>& origin,
                const std::string& axes_attribute) {
  const hid_t file = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  ASSERT_GE(file, 0);
  const std::int64_t n[3] = {kNx, kNy, kNz};
  hsize_t dims[3];
  for (int k = 0; k < 3; ++k) dims[k] = static_cast<hsize_t>(n[std::string("xyz").find(axes[k])]);
  const hid_t space = H5Screate_simple(3, dims, nullptr);
  const hid_t lcpl = H5Pcreate(H5P_LINK_CREATE);
  H5Pset_create_intermediate_group(lcpl, 1);
  const hid_t set =
      H5Dcreate2(file, name.c_str(), H5T_IEEE_F64LE, space, lcpl, H5P_DEFAULT, H5P_DEFAULT);
  const std::string data = elements<float>(axes);
  H5Dwrite(set, H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, data.data());
  const auto numbers = [&](const char* attribute, const std::vector<double>& values) {
    if (values.empty()) return;
    const hsize_t count = values.size();
    const hid_t a_space = H5Screate_simple(1, &count, nullptr);
    const hid_t a = H5Acreate2(set, attribute, H5T_IEEE_F64LE, a_space, H5P_DEFAULT, H5P_DEFAULT);
    H5Awrite(a, H5T_NATIVE_DOUBLE, values.data());
    H5Aclose(a);
    H5Sclose(a_space);
  };
  numbers("spacing", spacing);
  numbers("origin", origin);
  if (!axes_attribute.empty()) {
    const hid_t type = H5Tcopy(H5T_C_S1);
    H5Tset_size(type, axes_attribute.size());
    const hid_t a_space = H5Screate(H5S_SCALAR);
    const hid_t a = H5Acreate2(set, "axes", type, a_space, H5P_DEFAULT, H5P_DEFAULT);
    H5Awrite(a, type, axes_attribute.data());
    H5Aclose(a);
    H5Sclose(a_space);
    H5Tclose(type);
  }
  H5Dclose(set);
  H5Pclose(lcpl);
  H5Sclose(space);
  H5Fclose(file);
}

TEST(Hdf5Model, GeometryComesFromTheAttributesUnlessTheOptionsGiveIt) {
  const std::string dir = test_directory();
  const std::string path = dir + "/model.h5";
  write_hdf5(path, "/velocity/vp", "zyx", {10, 20, 5}, {-100, 200, 50}, "zyx");
  const Grid g = read_hdf5_model(path + ":/velocity/vp", {});
  expect_test_cube(g);
  EXPECT_EQ(g.dx, 10);
  EXPECT_EQ(g.dy, 20);
  EXPECT_EQ(g.dz, 5);
  EXPECT_EQ(g.ox, -100);
  EXPECT_EQ(g.oy, 200);
  EXPECT_EQ(g.oz, 50);
  ArrayReadOptions options;
  options.dx = options.dy = options.dz = 25;
  options.origin_given = {true, true, true};
  const Grid h = read_hdf5_model(path + ":velocity/vp", options);
  EXPECT_EQ(h.dx, 25);
  EXPECT_EQ(h.ox, 0);
  expect_test_cube(h);
  // One 3-D dataset at the root needs no name.
  const std::string single = dir + "/single.h5";
  write_hdf5(single, "/vp", "xyz", {10, 20, 5}, {}, "");
  EXPECT_EQ(hdf5_file_of(single), single);
  EXPECT_EQ(hdf5_file_of(single + ":/vp"), single);
  expect_test_cube(read_hdf5_model(single, {}));
}

TEST(Hdf5Model, BrokenFilesAreRejectedNamingTheCause) {
  const std::string dir = test_directory();
  const std::string path = dir + "/model.h5";
  write_hdf5(path, "/vp", "xyz", {10, 20}, {}, "");
  const auto expect_error = [&](const std::string& spec, const std::string& words,
                                const ArrayReadOptions& options = {}) {
    const std::string message = error_of([&] { read_hdf5_model(spec, options); });
    EXPECT_NE(message.find(spec.substr(0, spec.find(':'))), std::string::npos) << message;
    EXPECT_NE(message.find(words), std::string::npos)
        << spec << ": expected '" << words << "' in: " << message;
  };
  expect_error(dir + "/missing.h5:/vp", "no such file");
  write(dir + "/text.h5", "not hdf5 at all");
  expect_error(dir + "/text.h5", "not an HDF5 file");
  expect_error(path + ":/nope", "no such dataset; 3-D datasets: /vp");
  expect_error(path + ":/vp", "attribute 'spacing' must be 3 numbers");
  {
    std::ifstream in(path, std::ios::binary);
    const std::string bytes{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
    write(dir + "/cut.h5", bytes.substr(0, 1000));
  }
  expect_error(dir + "/cut.h5:/vp", "cannot open as HDF5");
  // An empty float dataset `name` of `dims` added to the HDF5 file at `file_path`.
  const auto add_dataset = [](const std::string& file_path, const char* name,
                              const std::vector<hsize_t>& dims) {
    const hid_t file = H5Fopen(file_path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    const hid_t space = H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr);
    H5Dclose(H5Dcreate2(file, name, H5T_IEEE_F32LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
    H5Sclose(space);
    H5Fclose(file);
  };
  const std::string two = dir + "/two.h5";
  write_hdf5(two, "/a", "xyz", {10, 20, 5}, {}, "");
  add_dataset(two, "/flat", {4, 4});
  expect_error(two + ":/flat", "2 dimensions");
  write_hdf5(dir + "/c.h5", "/b", "xyz", {10, 20, 5}, {}, "");
  add_dataset(dir + "/c.h5", "/other", {2, 2, 2});
  expect_error(dir + "/c.h5", "2 3-D datasets at the root (/b, /other)");
}

// HDF5 inputs whose shapes would overrun a fixed buffer: an `axes` attribute of two strings, a
// PUML /connect of three dimensions; both InputError.
TEST(Hdf5Model, OversizedAttributesAndDatasetsAreRejected) {
  const std::string dir = test_directory();
  const std::string model = dir + "/model.h5";
  write_hdf5(model, "/vp", "xyz", {10, 20, 5}, {}, "");
  {
    const hid_t file = H5Fopen(model.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    const hid_t set = H5Dopen2(file, "/vp", H5P_DEFAULT);
    const hid_t type = H5Tcopy(H5T_C_S1);
    H5Tset_size(type, 3);
    const hsize_t two = 2;
    const hid_t space = H5Screate_simple(1, &two, nullptr);
    const hid_t attribute = H5Acreate2(set, "axes", type, space, H5P_DEFAULT, H5P_DEFAULT);
    H5Awrite(attribute, type, "xyzzyx");
    H5Aclose(attribute);
    H5Sclose(space);
    H5Tclose(type);
    H5Dclose(set);
    H5Fclose(file);
  }
  EXPECT_NE(error_of([&] { read_hdf5_model(model + ":/vp", {}); }).find("must be one string"),
            std::string::npos);
  const std::string mesh = dir + "/mesh.h5";
  {
    const hid_t file = H5Fcreate(mesh.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    const hsize_t dims[3] = {2, 4, 3};
    const hid_t space = H5Screate_simple(3, dims, nullptr);
    H5Dclose(
        H5Dcreate2(file, "/connect", H5T_STD_U64LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
    H5Sclose(space);
    H5Fclose(file);
  }
  EXPECT_NE(error_of([&] { read_mesh(mesh); }).find("/connect is not (n, 4)"), std::string::npos)
      << error_of([&] { read_mesh(mesh); });
}

}  // namespace
}  // namespace seistet::io
