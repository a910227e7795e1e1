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
/// Throws InputError naming the file and the field for every malformed input.
/// Appends human-readable warnings (e.g. velocities that look like km/s) to `warnings`.
Grid read_rsf(const std::string& header_path, std::vector<std::string>* warnings = nullptr);

/// Writes `header_path` and its binary data next to it (`<header_path>@`, native_float),
/// each under a temporary name renamed on success. Throws InputError on I/O failure.
void write_rsf(const Grid& grid, const std::string& header_path);

}  // namespace seistet::io
