// SPDX-License-Identifier: AGPL-3.0-or-later
#include "io/grid_checks.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "core/errors.h"

namespace seistet::io {

void fail(const std::string& file, const std::string& message) {
  throw InputError(file + ": " + message);
}

std::string format_number(double x) {
  std::ostringstream out;
  out << x;
  return out.str();
}

void check_axis(const std::string& file, const std::string& axis, std::int64_t nodes,
                double spacing, double origin) {
  if (nodes < 2) {
    fail(file, "the grid is " + std::to_string(nodes) + " node" + (nodes == 1 ? "" : "s") +
                   " thick along " + axis + "; nothing three-dimensional to mesh");
  }
  if (!std::isfinite(spacing) || spacing <= 0) {
    fail(file, "spacing along " + axis + " is " + format_number(spacing) + ": must be positive");
  }
  if (spacing < kMinSpacing || spacing > kMaxSpacing) {
    fail(file, "spacing along " + axis + " is " + format_number(spacing) + " m, outside [" +
                   format_number(kMinSpacing) + ", " + format_number(kMaxSpacing) +
                   "] m (another unit, or a corrupt file?)");
  }
  const double extent = static_cast<double>(nodes - 1) * spacing;
  if (extent > kMaxExtent) {
    fail(file, std::to_string(nodes) + " nodes " + format_number(spacing) + " m apart along " +
                   axis + " span " + format_number(extent) + " m, more than " +
                   format_number(kMaxExtent) + " m");
  }
  if (!std::isfinite(origin) || std::abs(origin) > kMaxOrigin) {
    fail(file, "origin along " + axis + " is " + format_number(origin) + ": beyond " +
                   format_number(kMaxOrigin) + " m from 0 (another unit, or a corrupt file?)");
  }
}

void check_node_count(const std::string& file, std::int64_t nx, std::int64_t ny, std::int64_t nz) {
  std::uint64_t total = 1;
  for (const std::int64_t n : {nx, ny, nz}) {
    const auto u = static_cast<std::uint64_t>(std::max<std::int64_t>(n, 1));
    if (u > kMaxNodes / total) {
      fail(file, std::to_string(nx) + " x " + std::to_string(ny) + " x " + std::to_string(nz) +
                     " nodes: more than " + std::to_string(kMaxNodes));
    }
    total *= u;
  }
}

std::string xyz_node_name(const Grid& grid, std::size_t i) {
  const auto [ix, iy, iz] = grid.node_of(i);
  return "node (ix,iy,iz) = (" + std::to_string(ix) + "," + std::to_string(iy) + "," +
         std::to_string(iz) + ")";
}

void check_velocities(const std::string& file, const Grid& grid, const NodeName& node_name) {
  float max_velocity = 0;
  for (std::size_t i = 0; i < grid.velocity.size(); ++i) {
    const float v = grid.velocity[i];
    if (std::isinf(v)) {
      fail(file, "infinite velocity " + format_number(v) + " at " + node_name(grid, i));
    }
    if (v > kMaxVelocity) {
      fail(file, "implausible velocity " + format_number(v) + " m/s at " + node_name(grid, i) +
                     ": no rock is faster than " + format_number(kMaxVelocity) +
                     " m/s (wrong units or corrupt data?)");
    }
    if (!Grid::is_air(v)) max_velocity = std::max(max_velocity, v);
  }
  if (max_velocity == 0) fail(file, "every node is air (velocity <= 0 or NaN)");
  if (max_velocity < kKilometresPerSecondBound) {
    fail(file, "maximum velocity " + format_number(max_velocity) +
                   ": the velocities look like km/s; seistet expects m/s (multiply the data by "
                   "1000)");
  }
  for (std::size_t i = 0; i < grid.velocity.size(); ++i) {
    const float v = grid.velocity[i];
    if (v > 0 && v < kMinVelocity) {
      fail(file, "implausible velocity " + format_number(v) + " m/s at " + node_name(grid, i) +
                     ": below " + format_number(kMinVelocity) +
                     " m/s (air is marked by velocity <= 0 or NaN)");
    }
  }
}

}  // namespace seistet::io
