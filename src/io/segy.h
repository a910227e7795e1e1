// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// SEG-Y velocity cubes (3-D post-stack, one trace per inline and crossline), through segyio.

#include <string>
#include <vector>

#include "core/grid.h"

namespace seistet::io {

struct SegyReadOptions {
  int inline_byte = 189;     ///< trace header byte of the inline number (SEG-Y rev 1: 189)
  int crossline_byte = 193;  ///< trace header byte of the crossline number (rev 1: 193)
  /// Depth spacing of the samples (m). Required: SEG-Y stores a time interval, and depth-domain
  /// writers disagree on the unit they put there.
  double dz = 0;
  /// Spacing between inlines (dx) and between crosslines (dy), m; 0 takes them from the CDP X/Y
  /// of the traces (bytes 181, 185, with the coordinate scalar of byte 71). The CDPs, where they
  /// move, place the cube either way.
  double dx = 0, dy = 0;
  /// Check the samples as velocities in m/s (check_velocities); off to read other cubes.
  bool velocities = true;
};

/// Reads a SEG-Y cube: big- or little-endian (told by the binary header's format code), IBM
/// (1) or IEEE (5) 4-byte floats, traces in any order (inline- or crossline-sorted). The grid's
/// x axis runs along increasing inline numbers, y along increasing crossline numbers, z along
/// the samples (depth, down). Spacing and origin come from the CDP coordinates, which must lie
/// on a regular grid of perpendicular bins; a survey whose inlines do not run along world x is
/// meshed in its own frame and `Grid::frame` places it (ox = oy = 0). Throws InputError naming
/// the file and the header byte, trace or value for: a file shorter than the 3600 bytes of
/// headers, a format code that is not IBM or IEEE float, fewer than 2 samples, a size that is
/// not a whole number of traces, traces that are not one per (inline, crossline) of a full
/// cube, CDP coordinates off a regular grid (or all zero, without dx and dy), dz missing, the
/// bounds of grid_checks.h.
Grid read_segy(const std::string& path, const SegyReadOptions& options,
               std::vector<std::string>* warnings = nullptr);

/// True when the file begins the way SEG-Y does: at least 3600 bytes, a text header that starts
/// with 'C' (EBCDIC or ASCII), and a binary header whose sample format code is one that SEG-Y
/// defines, in either byte order.
bool looks_like_segy(const std::string& path);

struct SegyWriteOptions {
  bool ibm_float = false;         ///< IBM floats (format 1) instead of IEEE (5)
  bool crossline_sorted = false;  ///< traces by crossline, then inline
};

/// Writes `grid` as a big-endian SEG-Y rev 1 cube: inline 1 + ix, crossline 1 + iy, CDP X/Y of
/// each node column (ox + ix dx, oy + iy dy; placed by `grid.frame` when it is set) in
/// centimetres (scalar -100), the depth spacing in the sample interval field as mm (0 above
/// 32767 mm), the measurement system metres. Under a
/// temporary name renamed on success. Throws InputError on I/O failure or coordinates that do
/// not fit the 32-bit header fields.
void write_segy(const Grid& grid, const std::string& path, const SegyWriteOptions& options = {});

}  // namespace seistet::io
