// SPDX-License-Identifier: AGPL-3.0-or-later
// NumPy .npy models, and how any 3-D array becomes a grid.
#include "io/array_model.h"

#include <algorithm>
#include <cctype>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <regex>

#include "core/errors.h"
#include "io/array_layout.h"
#include "io/grid_checks.h"

namespace seistet::io {
namespace detail {
namespace {

/// For each array axis (first index first), the grid axis it is: 0 = x, 1 = y, 2 = z.
std::array<int, 3> axis_order(const std::string& file, const std::string& axes) {
  const std::string names = axes.empty() ? "xyz" : axes;
  std::array<int, 3> order{-1, -1, -1};
  bool valid = names.size() == 3;
  for (std::size_t k = 0; valid && k < 3; ++k) {
    const char c = static_cast<char>(std::tolower(static_cast<unsigned char>(names[k])));
    const std::size_t axis = std::string("xyz").find(c);
    valid = axis != std::string::npos &&
            std::find(order.begin(), order.end(), static_cast<int>(axis)) == order.end();
    if (valid) order[k] = static_cast<int>(axis);
  }
  if (!valid) {
    fail(file, "axes '" + axes +
                   "': must name x, y and z once each, first index first (e.g. "
                   "xyz for v[ix][iy][iz], zyx for v[iz][iy][ix])");
  }
  return order;
}

}  // namespace

void check_layout(const std::string& file, const ArrayLayout& layout, const std::string& axes) {
  const std::array<int, 3> order = axis_order(file, axes);
  std::array<std::int64_t, 3> n{0, 0, 0};
  for (int k = 0; k < 3; ++k) n[order[k]] = layout.shape[k];
  for (int k = 0; k < 3; ++k) {
    if (layout.shape[k] < 2) {
      fail(file, "array axis " + std::to_string(k) + " (" + "xyz"[order[k]] + ") has " +
                     std::to_string(layout.shape[k]) +
                     " node(s): the grid is one node thick, nothing three-dimensional to mesh");
    }
  }
  check_node_count(file, n[0], n[1], n[2]);
}

Grid grid_of_array(const std::string& file, const std::vector<float>& values,
                   const ArrayLayout& layout, const ArrayReadOptions& options,
                   const StatedGeometry& stated) {
  const std::string axes = !options.axes.empty() ? options.axes : stated.axes;
  check_layout(file, layout, axes);
  const std::array<int, 3> order = axis_order(file, axes);
  Grid grid;
  std::array<std::int64_t, 3> n{0, 0, 0};
  for (int k = 0; k < 3; ++k) n[order[k]] = layout.shape[k];
  grid.nx = n[0];
  grid.ny = n[1];
  grid.nz = n[2];
  const std::array<double, 3> given{options.dx, options.dy, options.dz};
  std::array<double, 3> spacing{0, 0, 0}, origin{0, 0, 0};
  for (int k = 0; k < 3; ++k) {
    spacing[k] = given[k] > 0 ? given[k] : stated.spacing ? (*stated.spacing)[k] : 0;
    if (!(spacing[k] > 0) && !(given[k] > 0) && !stated.spacing) {
      fail(file, std::string("no spacing along ") + "xyz"[k] +
                     ": an array carries none; give --dx, --dy and --dz (m)");
    }
  }
  const std::array<double, 3> given_origin{options.ox, options.oy, options.oz};
  for (int k = 0; k < 3; ++k) {
    origin[k] = options.origin_given[k] ? given_origin[k] : stated.origin ? (*stated.origin)[k] : 0;
  }
  grid.dx = spacing[0];
  grid.dy = spacing[1];
  grid.dz = spacing[2];
  grid.ox = origin[0];
  grid.oy = origin[1];
  grid.oz = origin[2];
  check_axis(file, "x", grid.nx, grid.dx, grid.ox);
  check_axis(file, "y", grid.ny, grid.dy, grid.oy);
  check_axis(file, "z", grid.nz, grid.dz, grid.oz);

  // Storage strides of the array axes, then each grid node's element.
  std::array<std::int64_t, 3> stride{1, 1, 1};
  if (layout.fortran_order) {
    for (int k = 1; k < 3; ++k) stride[k] = stride[k - 1] * layout.shape[k - 1];
  } else {
    for (int k = 1; k >= 0; --k) stride[k] = stride[k + 1] * layout.shape[k + 1];
  }
  std::array<std::int64_t, 3> grid_stride{0, 0, 0};  // per grid axis x, y, z
  for (int k = 0; k < 3; ++k) grid_stride[order[k]] = stride[k];
  grid.velocity.resize(grid.node_count());
  for (std::int64_t iy = 0; iy < grid.ny; ++iy) {
    for (std::int64_t ix = 0; ix < grid.nx; ++ix) {
      const std::int64_t column = ix * grid_stride[0] + iy * grid_stride[1];
      float* out = &grid.velocity[grid.index(ix, iy, 0)];
      for (std::int64_t iz = 0; iz < grid.nz; ++iz) {
        out[iz] = values[static_cast<std::size_t>(column + iz * grid_stride[2])];
      }
    }
  }
  if (options.velocities) check_velocities(file, grid);
  return grid;
}

}  // namespace detail

namespace {

namespace fs = std::filesystem;

constexpr char kNpyMagic[] = "\x93NUMPY";
constexpr std::size_t kNpyMagicLength = 6;

/// The value of `key` in a .npy header dict ("'key': VALUE,"), as written.
std::string dict_value(const std::string& path, const std::string& header, const std::string& key) {
  const std::regex pattern("['\"]" + key + "['\"]\\s*:\\s*(\\([^)]*\\)|'[^']*'|\"[^\"]*\"|\\w+)");
  std::smatch match;
  if (!std::regex_search(header, match, pattern)) {
    fail(path, ".npy header has no '" + key + "': " + header);
  }
  return match[1].str();
}

/// Element kind of a NumPy dtype string ('<f4', '>i2', '|u1', ...).
struct Dtype {
  char kind = 'f';  ///< f, i or u
  int size = 4;
  bool big_endian = false;
};

bool host_is_big_endian() {
  const std::uint16_t one = 1;
  unsigned char first = 0;
  std::memcpy(&first, &one, 1);
  return first == 0;
}

Dtype parse_dtype(const std::string& path, std::string descr) {
  descr = descr.substr(1, descr.size() - 2);  // the quotes
  Dtype d;
  bool valid = descr.size() == 3 && std::string("<>|=").find(descr[0]) != std::string::npos;
  if (valid) {
    d.big_endian = descr[0] == '>' || (descr[0] == '=' && host_is_big_endian());
    d.kind = descr[1];
    d.size = descr[2] - '0';
    valid = (d.kind == 'f' && (d.size == 4 || d.size == 8)) ||
            ((d.kind == 'i' || d.kind == 'u') &&
             (d.size == 1 || d.size == 2 || d.size == 4 || d.size == 8));
  }
  if (!valid) {
    fail(path, "dtype '" + descr +
                   "': seistet reads float32, float64 and integer arrays (as '<f4', '>f8', '<i4' "
                   "...)");
  }
  return d;
}

/// The element at `bytes` as a float.
template <typename T>
float as_float(const unsigned char* host_order) {
  T value;
  std::memcpy(&value, host_order, sizeof(T));
  return static_cast<float>(value);
}

float element(const unsigned char* bytes, const Dtype& d, bool swap) {
  unsigned char b[8];
  std::copy(bytes, bytes + d.size, b);
  if (swap) std::reverse(b, b + d.size);
  if (d.kind == 'f') return d.size == 4 ? as_float<float>(b) : as_float<double>(b);
  if (d.kind == 'i') {
    switch (d.size) {
      case 1:
        return as_float<std::int8_t>(b);
      case 2:
        return as_float<std::int16_t>(b);
      case 4:
        return as_float<std::int32_t>(b);
      default:
        return as_float<std::int64_t>(b);
    }
  }
  switch (d.size) {
    case 1:
      return as_float<std::uint8_t>(b);
    case 2:
      return as_float<std::uint16_t>(b);
    case 4:
      return as_float<std::uint32_t>(b);
    default:
      return as_float<std::uint64_t>(b);
  }
}

}  // namespace

bool looks_like_npy(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  char magic[kNpyMagicLength];
  return in.read(magic, kNpyMagicLength) && std::memcmp(magic, kNpyMagic, kNpyMagicLength) == 0;
}

Grid read_npy(const std::string& path, const ArrayReadOptions& options,
              std::vector<std::string>* warnings) {
  std::error_code error;
  if (!fs::is_regular_file(path, error)) {
    fail(path, fs::exists(path, error) ? "not a regular file" : "no such file");
  }
  const std::uintmax_t file_size = fs::file_size(path, error);
  std::ifstream in(path, std::ios::binary);
  unsigned char preamble[12] = {};
  in.read(reinterpret_cast<char*>(preamble), 10);
  if (!in || std::memcmp(preamble, kNpyMagic, kNpyMagicLength) != 0) {
    fail(path, "not a NumPy .npy file (no \\x93NUMPY magic at its start)");
  }
  const int major = preamble[6];
  std::uint64_t header_length = preamble[8] | (preamble[9] << 8);
  std::uint64_t data_offset = 10;
  if (major == 2 || major == 3) {
    in.read(reinterpret_cast<char*>(preamble + 10), 2);
    header_length = preamble[8] | (preamble[9] << 8) | (std::uint64_t{preamble[10]} << 16) |
                    (std::uint64_t{preamble[11]} << 24);
    data_offset = 12;
  } else if (major != 1) {
    fail(path, ".npy format version " + std::to_string(major) + " (seistet reads 1, 2 and 3)");
  }
  // NumPy itself refuses headers above 10000 bytes unless told otherwise; a longer one is corrupt.
  constexpr std::uint64_t kMaxHeaderLength = 10000;
  if (header_length > kMaxHeaderLength) {
    fail(path, ".npy header of " + std::to_string(header_length) + " bytes, more than " +
                   std::to_string(kMaxHeaderLength));
  }
  if (!in || data_offset + header_length > file_size) {
    fail(path, ".npy header of " + std::to_string(header_length) +
                   " bytes runs past the end of the " + std::to_string(file_size) + "-byte file");
  }
  std::string header(static_cast<std::size_t>(header_length), '\0');
  in.read(header.data(), static_cast<std::streamsize>(header_length));
  data_offset += header_length;
  const Dtype dtype = parse_dtype(path, dict_value(path, header, "descr"));
  const std::string order = dict_value(path, header, "fortran_order");
  if (order != "True" && order != "False") {
    fail(path, ".npy header fortran_order=" + order + ": not True or False");
  }
  detail::ArrayLayout layout;
  layout.fortran_order = order == "True";
  const std::string shape_text = dict_value(path, header, "shape");
  std::vector<std::int64_t> shape;
  {
    const std::regex number("\\d+");
    for (auto it = std::sregex_iterator(shape_text.begin(), shape_text.end(), number);
         it != std::sregex_iterator(); ++it) {
      const std::string digits = it->str();
      shape.push_back(digits.size() > 12 ? std::int64_t{1} << 40 : std::stoll(digits));
    }
  }
  if (shape.size() != 3) {
    fail(path, ".npy shape " + shape_text + ": " + std::to_string(shape.size()) +
                   " dimensions; a velocity model is a 3-D array");
  }
  std::copy(shape.begin(), shape.end(), layout.shape.begin());
  detail::check_layout(path, layout, options.axes);
  const std::uint64_t count =
      static_cast<std::uint64_t>(layout.shape[0] * layout.shape[1] * layout.shape[2]);
  const std::uint64_t bytes = count * static_cast<std::uint64_t>(dtype.size);
  if (file_size - data_offset < bytes) {
    fail(path, "data of " + std::to_string(file_size - data_offset) + " bytes, shorter than the " +
                   std::to_string(bytes) + " of shape " + shape_text);
  }
  if (file_size - data_offset > bytes && warnings) {
    warnings->push_back(path + ": " + std::to_string(file_size - data_offset - bytes) +
                        " bytes after the array's data are ignored");
  }
  std::vector<unsigned char> raw(static_cast<std::size_t>(bytes));
  in.read(reinterpret_cast<char*>(raw.data()), static_cast<std::streamsize>(bytes));
  if (!in) fail(path, "cannot read the array's data");
  std::vector<float> values(static_cast<std::size_t>(count));
  const bool swap = dtype.size > 1 && dtype.big_endian != host_is_big_endian();
  for (std::size_t i = 0; i < values.size(); ++i) {
    values[i] = element(&raw[i * static_cast<std::size_t>(dtype.size)], dtype, swap);
  }
  return detail::grid_of_array(path, values, layout, options, {});
}

}  // namespace seistet::io
