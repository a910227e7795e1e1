// SPDX-License-Identifier: AGPL-3.0-or-later
#include "io/grid_checks.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <utility>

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

void attach_property(const std::string& file, const Grid& property, Property kind, Grid& grid) {
  const char* name = kind == Property::kVs ? "vs" : "density";
  if (property.nx != grid.nx || property.ny != grid.ny || property.nz != grid.nz ||
      property.dx != grid.dx || property.dy != grid.dy || property.dz != grid.dz ||
      property.ox != grid.ox || property.oy != grid.oy || property.oz != grid.oz) {
    fail(file, std::string("the ") + name + " grid (" + std::to_string(property.nx) + " x " +
                   std::to_string(property.ny) + " x " + std::to_string(property.nz) + " nodes, " +
                   format_number(property.dx) + " x " + format_number(property.dy) + " x " +
                   format_number(property.dz) + " m) is not the velocity model's (" +
                   std::to_string(grid.nx) + " x " + std::to_string(grid.ny) + " x " +
                   std::to_string(grid.nz) + ", " + format_number(grid.dx) + " x " +
                   format_number(grid.dy) + " x " + format_number(grid.dz) +
                   " m, the same origin)");
  }
  std::vector<float> values = property.velocity;
  float largest = 0;
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (Grid::is_air(grid.velocity[i])) {
      values[i] = 0;
      continue;
    }
    const float v = values[i];
    const std::string at = " at " + xyz_node_name(grid, i);
    if (!std::isfinite(v)) fail(file, std::string("non-finite ") + name + at);
    if (kind == Property::kVs) {
      if (v < 0) fail(file, "negative vs " + format_number(v) + at);
      if (v >= grid.velocity[i]) {
        fail(file, "vs " + format_number(v) + " m/s is not below vp " +
                       format_number(grid.velocity[i]) + at + " (vs and vp swapped?)");
      }
    } else if (v > kMaxDensity) {
      fail(file, "implausible density " + format_number(v) + " kg/m^3" + at);
    }
    largest = std::max(largest, v);
  }
  if (largest > 0 && largest < kKilometresPerSecondBound) {
    fail(file, std::string("largest ") + name + " " + format_number(largest) +
                   (kind == Property::kVs ? ": looks like km/s; seistet expects m/s"
                                          : ": looks like g/cm^3; seistet expects kg/m^3") +
                   " (multiply the data by 1000)");
  }
  if (kind == Property::kDensity) {
    for (std::size_t i = 0; i < values.size(); ++i) {
      if (!Grid::is_air(grid.velocity[i]) && values[i] < kMinDensity) {
        fail(file, "implausible density " + format_number(values[i]) + " kg/m^3 at " +
                       xyz_node_name(grid, i) + ": below " + format_number(kMinDensity));
      }
    }
  }
  (kind == Property::kVs ? grid.vs : grid.rho) = std::move(values);
}

}  // namespace seistet::io
