// SPDX-License-Identifier: AGPL-3.0-or-later
#include "io/rsf.h"

#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <optional>
#include <sstream>

#include "core/errors.h"

namespace seistet::io {
namespace {

namespace fs = std::filesystem;

// Madagascar separates an in="stdin" header from its data by form feed, form feed, EOT.
constexpr char kDataMarker[] = "\014\014\004";
constexpr std::size_t kDataMarkerLength = 3;
// A header is a few kB; a file without the marker and this large is data, not a header.
constexpr std::size_t kMaxHeaderBytes = std::size_t{16} << 20;
constexpr std::uint64_t kMaxNodes = 4'000'000'000;
constexpr std::uint64_t kBytesPerValue = 4;
// Velocities of real models in m/s lie well inside these bounds.
constexpr float kKilometresPerSecondBound = 20.0f;
constexpr float kImplausiblyFastBound = 20000.0f;

[[noreturn]] void fail(const std::string& file, const std::string& message) {
  throw InputError(file + ": " + message);
}

struct HeaderFile {
  std::string text;
  /// Offset of the binary data in the header file when the data marker was found.
  std::optional<std::uint64_t> data_offset;
};

HeaderFile read_header_file(const std::string& path) {
  std::error_code error;
  if (!fs::is_regular_file(path, error)) fail(path, "RSF header file not found");
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(path, "cannot open RSF header file");
  HeaderFile header;
  std::istreambuf_iterator<char> it(in), end;
  for (; it != end; ++it) {
    header.text += *it;
    if (header.text.size() >= kDataMarkerLength &&
        header.text.compare(header.text.size() - kDataMarkerLength, kDataMarkerLength,
                            kDataMarker) == 0) {
      header.text.resize(header.text.size() - kDataMarkerLength);
      header.data_offset = header.text.size() + kDataMarkerLength;
      break;
    }
    if (header.text.size() > kMaxHeaderBytes) {
      fail(path, "not an RSF header (no end of header within " + std::to_string(kMaxHeaderBytes) +
                     " bytes)");
    }
  }
  if (in.bad()) fail(path, "read error in RSF header file");
  return header;
}

bool is_key(const std::string& word) {
  if (word.empty() || !std::isalpha(static_cast<unsigned char>(word[0]))) return false;
  return std::all_of(word.begin(), word.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_';
  });
}

/// key=value pairs anywhere in the text, later ones overriding earlier ones. Words are separated
/// by white space; a quoted part ("..." or '...', up to the end of its line) may contain spaces
/// and loses its quotes. Words that are not key=value (program names, paths) are ignored.
std::map<std::string, std::string> parse_fields(const std::string& text) {
  std::map<std::string, std::string> fields;
  const auto is_space = [](char c) { return std::isspace(static_cast<unsigned char>(c)) != 0; };
  std::size_t i = 0;
  while (i < text.size()) {
    while (i < text.size() && is_space(text[i])) ++i;
    std::string word;
    std::size_t equals = std::string::npos;
    while (i < text.size() && !is_space(text[i])) {
      const char c = text[i++];
      if (c == '"' || c == '\'') {
        while (i < text.size() && text[i] != c && text[i] != '\n') word += text[i++];
        if (i < text.size() && text[i] == c) ++i;
        continue;
      }
      if (c == '=' && equals == std::string::npos) equals = word.size();
      word += c;
    }
    if (equals == std::string::npos) continue;
    std::string key = word.substr(0, equals);
    if (is_key(key)) fields[std::move(key)] = word.substr(equals + 1);
  }
  return fields;
}

class Header {
 public:
  Header(std::string path, std::map<std::string, std::string> fields)
      : path_(std::move(path)), fields_(std::move(fields)) {}

  const std::string& path() const { return path_; }

  const std::string* find(const std::string& key) const {
    const auto it = fields_.find(key);
    return it == fields_.end() ? nullptr : &it->second;
  }

  [[noreturn]] void fail_field(const std::string& key, const std::string& problem) const {
    fail(path_, key + "=" + *find(key) + ": " + problem);
  }

  /// Axis length n<axis>; `fallback` when absent, or an error when there is none.
  std::int64_t axis_length(int axis, std::optional<std::int64_t> fallback) const {
    const std::string key = "n" + std::to_string(axis);
    const std::string* value = find(key);
    if (!value) {
      if (!fallback) fail(path_, "missing field " + key);
      return *fallback;
    }
    std::int64_t n = 0;
    const char* first = value->data();
    const char* last = first + value->size();
    const auto [end, error] = std::from_chars(first, last, n);
    if (error == std::errc::result_out_of_range) fail_field(key, "axis length out of range");
    if (error != std::errc() || end != last || n <= 0) {
      fail_field(key, "axis length must be a positive integer");
    }
    return n;
  }

  std::optional<double> real(const std::string& key) const {
    const std::string* value = find(key);
    if (!value) return std::nullopt;
    char* end = nullptr;
    const double x = std::strtod(value->c_str(), &end);
    if (value->empty() || *end != '\0') fail_field(key, "not a number");
    if (!std::isfinite(x)) fail_field(key, "not a finite number");
    return x;
  }

  /// Spacing d<axis>: required where the axis has more than one node, 1 otherwise.
  double spacing(int axis, std::int64_t n) const {
    const std::string key = "d" + std::to_string(axis);
    const std::optional<double> d = real(key);
    if (!d) {
      if (n > 1)
        fail(path_, "missing field " + key + " (axis " + std::to_string(axis) + " has " +
                        std::to_string(n) + " nodes)");
      return 1.0;
    }
    if (*d <= 0) fail_field(key, "spacing must be positive");
    return *d;
  }

  double origin(int axis) const { return real("o" + std::to_string(axis)).value_or(0.0); }

 private:
  std::string path_;
  std::map<std::string, std::string> fields_;
};

bool host_is_big_endian() {
  const std::uint32_t one = 1;
  unsigned char first_byte = 0;
  std::memcpy(&first_byte, &one, 1);
  return first_byte == 0;
}

void swap_bytes(std::vector<float>& values) {
  for (float& value : values) {
    unsigned char bytes[4];
    std::memcpy(bytes, &value, 4);
    std::swap(bytes[0], bytes[3]);
    std::swap(bytes[1], bytes[2]);
    std::memcpy(&value, bytes, 4);
  }
}

/// True for xdr_float (big-endian), false for native_float.
bool data_is_big_endian(const Header& header) {
  if (const std::string* esize = header.find("esize"); esize && *esize != "4") {
    header.fail_field("esize", "only 4-byte floats are supported");
  }
  const std::string* format = header.find("data_format");
  if (!format || *format == "native_float") return host_is_big_endian();
  if (*format == "xdr_float") return true;
  header.fail_field("data_format", "unsupported (use native_float or xdr_float)");
}

std::uint64_t checked_node_count(const Header& header, const std::int64_t (&n)[3]) {
  std::uint64_t total = 1;
  for (const std::int64_t length : n) {
    const auto u = static_cast<std::uint64_t>(length);
    if (u > kMaxNodes / total) {
      fail(header.path(), "n1=" + std::to_string(n[0]) + " n2=" + std::to_string(n[1]) +
                              " n3=" + std::to_string(n[2]) + ": more than " +
                              std::to_string(kMaxNodes) + " nodes");
    }
    total *= u;
  }
  return total;
}

void reject_higher_dimensions(const Header& header) {
  for (int axis = 4; axis <= 9; ++axis) {
    if (header.axis_length(axis, 1) > 1) {
      header.fail_field("n" + std::to_string(axis), "only 3-D models are supported");
    }
  }
}

void read_values(const Header& header, const HeaderFile& file, std::vector<float>& values) {
  const std::string* in = header.find("in");
  if (!in) fail(header.path(), "missing field in (the data file)");
  std::string data_path;
  std::uint64_t offset = 0;
  if (*in == "stdin") {
    if (!file.data_offset) {
      fail(header.path(), "in=stdin but no data marker (\\014\\014\\004) after the header");
    }
    data_path = header.path();
    offset = *file.data_offset;
  } else {
    const fs::path in_path(*in);
    data_path = in_path.is_absolute() ? in_path.string()
                                      : (fs::path(header.path()).parent_path() / in_path).string();
  }
  std::error_code error;
  if (!fs::is_regular_file(data_path, error)) {
    fail(header.path(), "data file " + data_path + " (in=" + *in + ") not found");
  }
  const std::uint64_t size = fs::file_size(data_path, error);
  if (error) fail(header.path(), "cannot stat data file " + data_path);
  const std::uint64_t expected = values.size() * kBytesPerValue;
  const std::uint64_t available = size - std::min(size, offset);
  if (available < expected) {
    fail(header.path(), "data file " + data_path + " is too short: expected " +
                            std::to_string(expected) + " bytes, found " +
                            std::to_string(available));
  }
  std::ifstream data(data_path, std::ios::binary);
  data.seekg(static_cast<std::streamoff>(offset));
  data.read(reinterpret_cast<char*>(values.data()), static_cast<std::streamsize>(expected));
  if (!data || static_cast<std::uint64_t>(data.gcount()) != expected) {
    fail(header.path(), "read error in data file " + data_path);
  }
}

void check_velocities(const std::string& path, const std::vector<float>& values,
                      std::vector<std::string>* warnings) {
  float max_velocity = 0;
  for (const float v : values) {
    if (std::isinf(v)) fail(path, "infinite velocity in the data");
    if (!Grid::is_air(v)) max_velocity = std::max(max_velocity, v);
  }
  if (max_velocity == 0) fail(path, "every node is air (velocity <= 0 or NaN)");
  if (!warnings) return;
  std::ostringstream message;
  message << path << ": maximum velocity " << max_velocity;
  if (max_velocity < kKilometresPerSecondBound) {
    message << " looks like km/s; seistet expects m/s (multiply by 1000)";
    warnings->push_back(message.str());
  } else if (max_velocity > kImplausiblyFastBound) {
    message << " m/s is implausibly high for seismic velocities; check the units";
    warnings->push_back(message.str());
  }
}

std::string temporary_name(const std::string& path) {
  return path + ".tmp-" + std::to_string(::getpid());
}

/// Writes `bytes` to a temporary file and renames it to `path`, so that readers never see a
/// partial file. Leaves no temporary file behind on failure.
void write_atomically(const std::string& path, const char* bytes, std::size_t count) {
  const std::string temporary = temporary_name(path);
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    if (out) out.write(bytes, static_cast<std::streamsize>(count));
    out.close();
    if (!out) {
      std::error_code ignored;
      fs::remove(temporary, ignored);
      throw InputError(path + ": cannot write " + temporary);
    }
  }
  std::error_code error;
  fs::rename(temporary, path, error);
  if (error) {
    std::error_code ignored;
    fs::remove(temporary, ignored);
    throw InputError(path + ": cannot rename " + temporary + ": " + error.message());
  }
}

}  // namespace

Grid read_rsf(const std::string& header_path, std::vector<std::string>* warnings) {
  const HeaderFile file = read_header_file(header_path);
  const Header header(header_path, parse_fields(file.text));

  const std::int64_t n[3] = {header.axis_length(1, std::nullopt), header.axis_length(2, 1),
                             header.axis_length(3, 1)};
  reject_higher_dimensions(header);
  const std::uint64_t node_count = checked_node_count(header, n);
  const bool big_endian = data_is_big_endian(header);

  Grid grid;
  grid.nz = n[0];
  grid.nx = n[1];
  grid.ny = n[2];
  grid.dz = header.spacing(1, n[0]);
  grid.dx = header.spacing(2, n[1]);
  grid.dy = header.spacing(3, n[2]);
  grid.oz = header.origin(1);
  grid.ox = header.origin(2);
  grid.oy = header.origin(3);
  grid.velocity.resize(node_count);
  read_values(header, file, grid.velocity);
  if (big_endian != host_is_big_endian()) swap_bytes(grid.velocity);
  check_velocities(header_path, grid.velocity, warnings);
  return grid;
}

void write_rsf(const Grid& grid, const std::string& header_path) {
  if (grid.nx <= 0 || grid.ny <= 0 || grid.nz <= 0 || grid.velocity.size() != grid.node_count()) {
    throw InputError(header_path + ": grid has " + std::to_string(grid.velocity.size()) +
                     " values for " + std::to_string(grid.nx) + " x " + std::to_string(grid.ny) +
                     " x " + std::to_string(grid.nz) + " nodes");
  }
  const std::string data_path = header_path + "@";
  // Relative to the header's directory, so the pair can be moved together.
  const std::string data_name = fs::path(data_path).filename().string();

  std::ostringstream text;
  text.precision(std::numeric_limits<double>::max_digits10);
  text << "seistet write_rsf\n"
       << "\tn1=" << grid.nz << " n2=" << grid.nx << " n3=" << grid.ny << "\n"
       << "\td1=" << grid.dz << " d2=" << grid.dx << " d3=" << grid.dy << "\n"
       << "\to1=" << grid.oz << " o2=" << grid.ox << " o3=" << grid.oy << "\n"
       << "\tlabel1=\"z\" label2=\"x\" label3=\"y\" unit1=\"m\" unit2=\"m\" unit3=\"m\"\n"
       << "\tesize=4 data_format=\"native_float\"\n"
       << "\tin=\"" << data_name << "\"\n";
  const std::string header = text.str();

  // Data first: a header on disk always points to complete data.
  write_atomically(data_path, reinterpret_cast<const char*>(grid.velocity.data()),
                   grid.velocity.size() * sizeof(float));
  write_atomically(header_path, header.data(), header.size());
}

}  // namespace seistet::io
