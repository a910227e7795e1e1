// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// Madagascar RSF velocity models.

#include <string>
#include <vector>

#include "core/grid.h"

namespace seistet::io {

/// Reads an RSF header and its data. Header: key=value pairs, several per line, quoted values,
/// last value wins; n1..n3, d1..d3, o1..o3, esize=4, data_format=native_float | xdr_float;
/// in= a path relative to the header's directory or absolute, or "stdin" with the data after
/// the \014\014\004 marker in the header file. Axis 1 = z, 2 = x, 3 = y.
/// Throws InputError naming the file and the field (or byte offset, or node) for every
/// malformed or implausible input:
/// - a header with binary bytes (control characters other than tab, CR, LF);
/// - n1..n3 missing (n2, n3 default to 1), not a positive integer, or 1: a grid one node thick
///   has nothing three-dimensional to mesh; n4..n9 other than 1; more than 4e9 nodes;
/// - d1..d3 missing, non-finite or outside [1e-3, 1e5] m; an axis spanning (n-1)*d > 1e7 m;
///   o1..o3 non-finite or |o| > 1e8 m; unit1..unit3 = km (seistet works in metres);
/// - esize other than 4, data_format other than native_float or xdr_float;
/// - in= missing, or naming a file that is absent, a directory or shorter than n1*n2*n3
///   samples;
/// - samples in the other byte order than data_format says (most finite nonzero samples
///   outside [1e-3, 1e7] in magnitude as declared, and inside it swapped);
/// - an infinite velocity, or one above 20000 m/s (no rock is faster); every node air
///   (velocity <= 0 or NaN, which mark air); a maximum velocity below 20, i.e. km/s; a
///   positive velocity below 1 m/s.
/// Appends human-readable warnings (trailing bytes after the samples) to `warnings`.
/// What an RSF file holds: velocities (checked to be plausible m/s) or material labels
/// (integer ids stored as floats, negative = air; read_labels checks them).
enum class RsfContent { kVelocity, kLabels };

Grid read_rsf(const std::string& header_path, std::vector<std::string>* warnings = nullptr,
              RsfContent content = RsfContent::kVelocity);

/// Reads a label volume for `grid` (same n, d, o) into grid.material and makes its air
/// (labels < 0) air in grid.velocity. Throws InputError naming the file, key or node when the
/// grids differ, a label is not an integer, or a non-air label has no positive velocity.
void read_labels(const std::string& header_path, Grid& grid,
                 std::vector<std::string>* warnings = nullptr);

/// Writes `header_path` and its binary data next to it (`<header_path>@`, native_float),
/// each under a temporary name renamed on success. Throws InputError on I/O failure.
void write_rsf(const Grid& grid, const std::string& header_path);

}  // namespace seistet::io
