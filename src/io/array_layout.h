// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// Internal to seistet_io: a 3-D array's samples placed on a grid, for the array readers.

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/grid.h"
#include "io/array_model.h"

namespace seistet::io::detail {

/// A stored 3-D array: its shape (first index first) and element order.
struct ArrayLayout {
  std::array<std::int64_t, 3> shape{0, 0, 0};
  bool fortran_order = false;  ///< the first index varies fastest (else the last)
};

/// The geometry a file itself states (HDF5 attributes), x y z order.
struct StatedGeometry {
  std::optional<std::array<double, 3>> spacing, origin;
  std::string axes;
};

/// Checks the shape (3 axes, each of at least 2 nodes, at most kMaxNodes in all), naming the
/// array's axes as `axes` says (default "xyz").
void check_layout(const std::string& file, const ArrayLayout& layout, const std::string& axes);

/// The grid of `values` (the array's elements in storage order) laid out as `layout`, with
/// axes, spacing and origin from `options`, else from `stated`; checked as every reader's.
Grid grid_of_array(const std::string& file, const std::vector<float>& values,
                   const ArrayLayout& layout, const ArrayReadOptions& options,
                   const StatedGeometry& stated);

}  // namespace seistet::io::detail
