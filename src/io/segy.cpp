// SPDX-License-Identifier: AGPL-3.0-or-later
#include "io/segy.h"

#include <segyio/segy.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>

#include "core/errors.h"
#include "io/grid_checks.h"

namespace seistet::io {
namespace {

namespace fs = std::filesystem;

constexpr long kHeadersSize = SEGY_TEXT_HEADER_SIZE + SEGY_BINARY_HEADER_SIZE;
constexpr int kFormatByte =
    SEGY_BIN_FORMAT - SEGY_TEXT_HEADER_SIZE - 1;  // 0-based, in the binary header
constexpr int kIbmFloat = SEGY_IBM_FLOAT_4_BYTE, kIeeeFloat = SEGY_IEEE_FLOAT_4_BYTE;
// CDP coordinates of a regular survey sit on their bin grid to the header's precision: within
// this share of the smaller bin size.
constexpr double kGridTolerance = 0.01;
// Inline and crossline directions closer to perpendicular than this cosine: a survey's bins.
constexpr double kPerpendicularCosine = 1e-3;

struct SegyCloser {
  void operator()(segy_file* fp) const { segy_close(fp); }
};
using SegyFile = std::unique_ptr<segy_file, SegyCloser>;

int big_endian_16(const char* bytes) {
  return (static_cast<unsigned char>(bytes[0]) << 8) | static_cast<unsigned char>(bytes[1]);
}

bool is_format_code(int code) { return code >= 1 && code <= 16; }

std::string format_name(int code) {
  switch (code) {
    case SEGY_SIGNED_INTEGER_4_BYTE:
      return "4-byte integers";
    case SEGY_SIGNED_SHORT_2_BYTE:
      return "2-byte integers";
    case SEGY_FIXED_POINT_WITH_GAIN_4_BYTE:
      return "fixed point with gain";
    case SEGY_SIGNED_CHAR_1_BYTE:
      return "1-byte integers";
    default:
      return "a format this reader does not know";
  }
}

/// One trace's place in the cube and its CDP position (scaled to metres).
struct TraceHeader {
  std::int32_t inline_number = 0, crossline_number = 0;
  double x = 0, y = 0;
};

std::int32_t field(const std::string& path, const char* header, int byte, int trace,
                   const char* what) {
  std::int32_t value = 0;
  if (segy_get_field(header, byte, &value) != SEGY_OK) {
    fail(path, "trace header byte " + std::to_string(byte) + " (" + what +
                   ") is not the start of a SEG-Y trace header field (trace " +
                   std::to_string(trace) + ")");
  }
  return value;
}

/// The index of `value` in the sorted, unique `values`.
std::size_t index_of(const std::vector<std::int32_t>& values, std::int32_t value) {
  return static_cast<std::size_t>(std::lower_bound(values.begin(), values.end(), value) -
                                  values.begin());
}

}  // namespace

bool looks_like_segy(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  char headers[kHeadersSize];
  if (!in.read(headers, kHeadersSize)) return false;
  const char* binary = headers + SEGY_TEXT_HEADER_SIZE;
  const int code = big_endian_16(binary + kFormatByte);
  const int swapped = ((code & 0xff) << 8) | (code >> 8);
  const bool starts_with_c = headers[0] == 'C' || static_cast<unsigned char>(headers[0]) == 0xC3;
  return starts_with_c && (is_format_code(code) || is_format_code(swapped));
}

Grid read_segy(const std::string& path, const SegyReadOptions& options,
               std::vector<std::string>* warnings) {
  std::error_code error;
  if (!fs::is_regular_file(path, error)) {
    fail(path, fs::exists(path, error) ? "not a regular file" : "no such file");
  }
  const auto file_size = static_cast<std::uintmax_t>(fs::file_size(path, error));
  if (error || file_size < static_cast<std::uintmax_t>(kHeadersSize)) {
    fail(path, "SEG-Y file of " + std::to_string(file_size) + " bytes, shorter than its " +
                   std::to_string(kHeadersSize) + " bytes of text and binary headers");
  }
  SegyFile fp(segy_open(path.c_str(), "rb"));
  if (!fp) fail(path, "cannot open");
  char binary[SEGY_BINARY_HEADER_SIZE];
  if (segy_binheader(fp.get(), binary) != SEGY_OK) fail(path, "cannot read the binary header");

  const int format = segy_format(binary);
  const int swapped = ((format & 0xff) << 8) | ((format >> 8) & 0xff);
  const std::string format_field =
      "binary header bytes 3225-3226 (sample format code) = " + std::to_string(format);
  if (!is_format_code(format) && (swapped == kIbmFloat || swapped == kIeeeFloat)) {
    fail(path, format_field + ": a little-endian SEG-Y file (the code reads " +
                   std::to_string(swapped) +
                   " byte-swapped); this reader takes big-endian SEG-Y, the standard's order");
  }
  if (format != kIbmFloat && format != kIeeeFloat) {
    fail(path, format_field + (is_format_code(format) ? " (" + format_name(format) + ")" : "") +
                   ": seistet reads 4-byte IBM (1) or IEEE (5) floats" +
                   (is_format_code(format) ? "" : " (corrupt, or not SEG-Y?)"));
  }
  segy_set_format(fp.get(), format);
  const int samples = segy_samples(binary);
  if (samples < 2) {
    fail(path, "binary header bytes 3221-3222 (samples per trace) = " + std::to_string(samples) +
                   (samples == 1 ? ": the grid is one node thick along z (samples); nothing "
                                   "three-dimensional to mesh"
                                 : ": no samples"));
  }
  const long trace0 = segy_trace0(binary);
  const int trace_size = segy_trsize(format, samples);
  int traces = 0;
  if (trace0 < kHeadersSize || segy_traces(fp.get(), &traces, trace0, trace_size) != SEGY_OK ||
      traces <= 0) {
    fail(path, std::to_string(file_size) + " bytes are not " + std::to_string(trace0) +
                   " bytes of headers and a whole number of traces of " +
                   std::to_string(SEGY_TRACE_HEADER_SIZE) + " + " + std::to_string(trace_size) +
                   " bytes (" + std::to_string(samples) +
                   " samples, binary header bytes 3221-3222): truncated, or not SEG-Y");
  }
  segy_mmap(fp.get());  // faster where it works; reading falls back to stdio otherwise

  // Every trace's header: where it sits in the cube and on the ground.
  std::vector<TraceHeader> headers(static_cast<std::size_t>(traces));
  char header[SEGY_TRACE_HEADER_SIZE];
  for (int t = 0; t < traces; ++t) {
    if (segy_traceheader(fp.get(), t, header, trace0, trace_size) != SEGY_OK) {
      fail(path, "cannot read the header of trace " + std::to_string(t));
    }
    TraceHeader& h = headers[static_cast<std::size_t>(t)];
    h.inline_number = field(path, header, options.inline_byte, t, "inline");
    h.crossline_number = field(path, header, options.crossline_byte, t, "crossline");
    const std::int32_t scalar = field(path, header, SEGY_TR_SOURCE_GROUP_SCALAR, t, "scalar");
    const double scale = scalar > 0 ? scalar : scalar < 0 ? -1.0 / scalar : 1.0;
    h.x = scale * field(path, header, SEGY_TR_CDP_X, t, "CDP X");
    h.y = scale * field(path, header, SEGY_TR_CDP_Y, t, "CDP Y");
  }
  std::vector<std::int32_t> inlines, crosslines;
  for (const TraceHeader& h : headers) {
    inlines.push_back(h.inline_number);
    crosslines.push_back(h.crossline_number);
  }
  for (auto* numbers : {&inlines, &crosslines}) {
    std::sort(numbers->begin(), numbers->end());
    numbers->erase(std::unique(numbers->begin(), numbers->end()), numbers->end());
  }
  const std::string line_bytes = "(inline numbers at trace header byte " +
                                 std::to_string(options.inline_byte) + ", crosslines at " +
                                 std::to_string(options.crossline_byte) + ")";
  if (inlines.size() * crosslines.size() != headers.size()) {
    fail(path, std::to_string(traces) + " traces for " + std::to_string(inlines.size()) +
                   " inlines x " + std::to_string(crosslines.size()) + " crosslines " + line_bytes +
                   ": not one trace per inline and crossline of a full 3-D cube (missing "
                   "traces, prestack gathers, or other header bytes?)");
  }
  Grid grid;
  grid.nx = static_cast<std::int64_t>(inlines.size());
  grid.ny = static_cast<std::int64_t>(crosslines.size());
  grid.nz = samples;
  check_node_count(path, grid.nx, grid.ny, grid.nz);
  if (grid.nx < 2 || grid.ny < 2) {
    fail(path, "the cube has " + std::to_string(grid.nx) + " inline(s) and " +
                   std::to_string(grid.ny) + " crossline(s) " + line_bytes +
                   ": one node thick, nothing three-dimensional to mesh");
  }
  // The trace of each node column, and each column's trace (every one exactly once).
  std::vector<int> column_trace(static_cast<std::size_t>(grid.nx * grid.ny), -1);
  for (int t = 0; t < traces; ++t) {
    const TraceHeader& h = headers[static_cast<std::size_t>(t)];
    const std::size_t column =
        index_of(inlines, h.inline_number) +
        static_cast<std::size_t>(grid.nx) * index_of(crosslines, h.crossline_number);
    if (column_trace[column] >= 0) {
      fail(path, "traces " + std::to_string(column_trace[column]) + " and " + std::to_string(t) +
                     " are both inline " + std::to_string(h.inline_number) + ", crossline " +
                     std::to_string(h.crossline_number) + " " + line_bytes);
    }
    column_trace[column] = t;
  }
  const auto at = [&](std::int64_t ix, std::int64_t iy) -> const TraceHeader& {
    return headers[static_cast<std::size_t>(
        column_trace[static_cast<std::size_t>(ix + grid.nx * iy)])];
  };

  // Geometry: the bins from the corner traces' CDP positions, checked on every trace.
  if (options.dz <= 0) {
    std::int32_t interval = 0;
    segy_get_bfield(binary, SEGY_BIN_INTERVAL, &interval);
    fail(path, "SEG-Y gives its sample interval as time (" + std::to_string(interval & 0xffff) +
                   " at binary header bytes 3217-3218, in microseconds), not as depth: give the "
                   "depth spacing with --dz M");
  }
  grid.dz = options.dz;
  const TraceHeader& first = at(0, 0);
  const double ux = (at(grid.nx - 1, 0).x - first.x) / static_cast<double>(grid.nx - 1);
  const double uy = (at(grid.nx - 1, 0).y - first.y) / static_cast<double>(grid.nx - 1);
  const double vx = (at(0, grid.ny - 1).x - first.x) / static_cast<double>(grid.ny - 1);
  const double vy = (at(0, grid.ny - 1).y - first.y) / static_cast<double>(grid.ny - 1);
  const double du = std::hypot(ux, uy), dv = std::hypot(vx, vy);
  const bool given_bins = options.dx > 0 || options.dy > 0;
  if (given_bins && !(options.dx > 0 && options.dy > 0)) {
    fail(path, "--dx and --dy go together: give both bin sizes or neither");
  }
  if (du > 0 && dv > 0) {
    // The CDPs place the cube (and, without --dx --dy, size its bins): they must be regular.
    const double cosine = (ux * vx + uy * vy) / (du * dv);
    if (std::abs(cosine) > kPerpendicularCosine) {
      fail(path, "the inline and crossline directions of the CDP X/Y are " +
                     format_number(std::acos(cosine) * 180 / M_PI) +
                     " degrees apart, not perpendicular: not a regular 3-D grid");
    }
    const double tolerance = kGridTolerance * std::min(du, dv);
    for (std::int64_t iy = 0; iy < grid.ny; ++iy) {
      for (std::int64_t ix = 0; ix < grid.nx; ++ix) {
        const TraceHeader& h = at(ix, iy);
        const double off =
            std::hypot(h.x - (first.x + ix * ux + iy * vx), h.y - (first.y + ix * uy + iy * vy));
        if (off > tolerance) {
          fail(path, "inline " + std::to_string(h.inline_number) + ", crossline " +
                         std::to_string(h.crossline_number) + " lies at CDP (" +
                         format_number(h.x) + ", " + format_number(h.y) + "), " +
                         format_number(off) +
                         " m off the regular grid its corner traces span: not a regular cube");
        }
      }
    }
    const bool world_axes = std::abs(uy) <= kPerpendicularCosine * du && ux > 0 &&
                            std::abs(vx) <= kPerpendicularCosine * dv && vy > 0;
    if (world_axes) {
      grid.ox = first.x;
      grid.oy = first.y;
    } else {
      grid.frame = Grid::Frame{{first.x, first.y}, {ux / du, uy / du}, {vx / dv, vy / dv}};
    }
  } else if (!given_bins) {
    const std::string how = du > 0 ? "do not change along the crosslines"
                            : dv > 0
                                ? "do not change along the inlines"
                                : "are the same in the corner traces (" + format_number(first.x) +
                                      ", " + format_number(first.y) + ")";
    fail(path, "the CDP X/Y (trace header bytes 181, 185) " + how +
                   ": give the bin sizes with --dx and --dy (m)");
  }
  grid.dx = given_bins ? options.dx : du;
  grid.dy = given_bins ? options.dy : dv;
  if (given_bins && warnings && du > 0 && dv > 0) {
    warnings->push_back(path + ": bin sizes from --dx and --dy (" + format_number(grid.dx) + ", " +
                        format_number(grid.dy) + " m), not from the CDP X/Y (" + format_number(du) +
                        ", " + format_number(dv) + " m)");
  }
  check_axis(path, "x (inlines)", grid.nx, grid.dx, grid.ox);
  check_axis(path, "y (crosslines)", grid.ny, grid.dy, grid.oy);
  check_axis(path, "z (samples)", grid.nz, grid.dz, grid.oz);
  if (grid.frame) {
    check_axis(path, "world X of the first trace", 2, grid.dx, grid.frame->origin[0]);
    check_axis(path, "world Y of the first trace", 2, grid.dy, grid.frame->origin[1]);
  }

  // The samples, trace by trace into their node columns.
  grid.velocity.resize(grid.node_count());
  std::vector<float> trace(static_cast<std::size_t>(samples));
  for (std::int64_t iy = 0; iy < grid.ny; ++iy) {
    for (std::int64_t ix = 0; ix < grid.nx; ++ix) {
      const int t = column_trace[static_cast<std::size_t>(ix + grid.nx * iy)];
      if (segy_readtrace(fp.get(), t, trace.data(), trace0, trace_size) != SEGY_OK) {
        fail(path, "cannot read trace " + std::to_string(t));
      }
      segy_to_native(format, samples, trace.data());
      std::copy(trace.begin(), trace.end(), grid.velocity.begin() + grid.index(ix, iy, 0));
    }
  }
  if (options.velocities) {
    check_velocities(path, grid, [&](const Grid& g, std::size_t i) {
      const auto [ix, iy, iz] = g.node_of(i);
      return "inline " + std::to_string(inlines[static_cast<std::size_t>(ix)]) + ", crossline " +
             std::to_string(crosslines[static_cast<std::size_t>(iy)]) + ", sample " +
             std::to_string(iz);
    });
  }
  return grid;
}

void write_segy(const Grid& grid, const std::string& path, const SegyWriteOptions& options) {
  if (grid.velocity.size() != grid.node_count() || grid.nx < 1 || grid.ny < 1 || grid.nz < 1) {
    fail(path, "the grid has " + std::to_string(grid.velocity.size()) + " samples for " +
                   std::to_string(grid.nx) + " x " + std::to_string(grid.ny) + " x " +
                   std::to_string(grid.nz) + " nodes");
  }
  // segyio reads the samples field as signed 16 bits.
  if (grid.nz > 32767) fail(path, "this writer puts at most 32767 samples in a trace");
  const int format = options.ibm_float ? kIbmFloat : kIeeeFloat;
  // CDP X/Y in centimetres must fit the 32-bit fields.
  constexpr double kCentimetres = 100;
  const auto world = [&](std::int64_t ix, std::int64_t iy) -> std::array<double, 2> {
    const double x = ix * grid.dx, y = iy * grid.dy;
    if (!grid.frame) return {grid.ox + x, grid.oy + y};
    const Grid::Frame& f = *grid.frame;
    return {f.origin[0] + x * f.x_axis[0] + y * f.y_axis[0],
            f.origin[1] + x * f.x_axis[1] + y * f.y_axis[1]};
  };
  const std::string temporary = path + ".tmp-" + std::to_string(::getpid());
  {
    SegyFile fp(segy_open(temporary.c_str(), "w+b"));
    if (!fp) fail(path, "cannot write " + temporary);
    const auto check = [&](int code, const char* what) {
      if (code == SEGY_OK) return;
      fp.reset();
      std::error_code ignored;
      fs::remove(temporary, ignored);
      fail(path, std::string("cannot write the ") + what);
    };
    char text[SEGY_TEXT_HEADER_SIZE + 1];
    std::memset(text, ' ', SEGY_TEXT_HEADER_SIZE);
    text[SEGY_TEXT_HEADER_SIZE] = '\0';
    const char* lines[] = {"C 1 velocity model written by seistet (m/s)",
                           "C 2 inline byte 189, crossline byte 193, CDP X/Y in cm (scalar -100)",
                           "C 3 depth samples; the sample interval field holds the spacing in mm"};
    for (int l = 0; l < 40; ++l) {
      char line[81];
      std::snprintf(line, sizeof line, "%-80s",
                    l < 3 ? lines[l] : ("C" + std::to_string(l + 1)).c_str());
      std::memcpy(text + 80 * l, line, 80);
    }
    check(segy_write_textheader(fp.get(), 0, text), "text header");
    char binary[SEGY_BINARY_HEADER_SIZE] = {};
    const double millimetres = std::round(grid.dz * 1000);
    segy_set_bfield(binary, SEGY_BIN_INTERVAL,
                    millimetres <= 32767 ? static_cast<int>(millimetres) : 0);
    segy_set_bfield(binary, SEGY_BIN_SAMPLES, static_cast<int>(grid.nz));
    segy_set_bfield(binary, SEGY_BIN_FORMAT, format);
    segy_set_bfield(binary, SEGY_BIN_MEASUREMENT_SYSTEM, 1);  // metres
    check(segy_write_binheader(fp.get(), binary), "binary header");
    segy_set_format(fp.get(), format);
    const int samples = static_cast<int>(grid.nz);
    const int trace_size = segy_trsize(format, samples);
    std::vector<float> trace(static_cast<std::size_t>(samples));
    const std::int64_t outer = options.crossline_sorted ? grid.ny : grid.nx;
    const std::int64_t inner = options.crossline_sorted ? grid.nx : grid.ny;
    int t = 0;
    for (std::int64_t a = 0; a < outer; ++a) {
      for (std::int64_t b = 0; b < inner; ++b, ++t) {
        const std::int64_t ix = options.crossline_sorted ? b : a;
        const std::int64_t iy = options.crossline_sorted ? a : b;
        const auto [x, y] = world(ix, iy);
        if (!(std::abs(x * kCentimetres) < 2.1e9 && std::abs(y * kCentimetres) < 2.1e9)) {
          check(SEGY_INVALID_ARGS, "CDP X/Y: beyond 21000 km in centimetres");
        }
        char header[SEGY_TRACE_HEADER_SIZE] = {};
        segy_set_field(header, SEGY_TR_SEQ_LINE, t + 1);
        segy_set_field(header, SEGY_TR_INLINE, static_cast<int>(ix + 1));
        segy_set_field(header, SEGY_TR_CROSSLINE, static_cast<int>(iy + 1));
        segy_set_field(header, SEGY_TR_SOURCE_GROUP_SCALAR, -static_cast<int>(kCentimetres));
        segy_set_field(header, SEGY_TR_CDP_X, static_cast<int>(std::lround(x * kCentimetres)));
        segy_set_field(header, SEGY_TR_CDP_Y, static_cast<int>(std::lround(y * kCentimetres)));
        segy_set_field(header, SEGY_TR_SAMPLE_COUNT, samples);
        check(segy_write_traceheader(fp.get(), t, header, kHeadersSize, trace_size),
              "trace header");
        const auto column =
            grid.velocity.begin() + static_cast<std::ptrdiff_t>(grid.index(ix, iy, 0));
        std::copy(column, column + samples, trace.begin());
        segy_from_native(format, samples, trace.data());
        check(segy_writetrace(fp.get(), t, trace.data(), kHeadersSize, trace_size), "traces");
      }
    }
  }
  std::error_code error;
  fs::rename(temporary, path, error);
  if (error) {
    std::error_code ignored;
    fs::remove(temporary, ignored);
    fail(path, "cannot rename " + temporary + ": " + error.message());
  }
}

}  // namespace seistet::io
