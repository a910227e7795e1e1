// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// Velocity model on a regular grid of nodes, stored in Madagascar RSF order.

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace seistet {

/// Samples at nodes `origin + i * spacing`. Axis naming follows the mesh, not RSF:
/// x = RSF axis 2, y = RSF axis 3, z = RSF axis 1 (depth, positive down, fastest in memory).
struct Grid {
  std::int64_t nx = 0, ny = 0, nz = 0;
  double dx = 1, dy = 1, dz = 1;
  double ox = 0, oy = 0, oz = 0;
  /// Velocity in m/s, size nx*ny*nz, element (ix, iy, iz) at index(ix, iy, iz).
  /// Values <= 0 or NaN mark air (outside the domain).
  std::vector<float> velocity;
  /// Optional elastic properties on the same nodes (empty when not given): S-wave velocity in
  /// m/s (0 in a fluid, water) and density in kg/m^3.
  std::vector<float> vs, rho;
  /// Optional material label per node (a --labels volume): when given, the regions are its
  /// materials (connected parts of one label) instead of the velocity jumps; < 0 is air.
  std::vector<std::int32_t> material;
  /// The name of each material id (index = id) where a material table gave them, else empty.
  std::vector<std::string> material_names;
  /// Where a grid whose axes are not the world's lies (a rotated SEG-Y survey, meshed in its
  /// own inline, crossline, depth frame): the point x, y metres from the first node along the
  /// grid's x and y axes is world (X, Y) = origin + x * x_axis + y * y_axis (unit vectors).
  /// Unset when the axes are the world's; ox, oy then place the grid.
  struct Frame {
    std::array<double, 2> origin{0, 0}, x_axis{1, 0}, y_axis{0, 1};
  };
  std::optional<Frame> frame;

  std::size_t node_count() const { return static_cast<std::size_t>(nx * ny * nz); }
  std::size_t index(std::int64_t ix, std::int64_t iy, std::int64_t iz) const {
    return static_cast<std::size_t>(iz + nz * (ix + nx * iy));
  }
  /// Inverse of index(): {ix, iy, iz}.
  std::array<std::int64_t, 3> node_of(std::size_t i) const {
    const auto s = static_cast<std::int64_t>(i);
    return {(s / nz) % nx, s / (nz * nx), s % nz};
  }
  static bool is_air(float v) { return !(v > 0.0f); }  // also true for NaN
  /// Extent of the node box in local coordinates (origin at the first node).
  std::array<double, 3> extent() const {
    return {(nx - 1) * dx, (ny - 1) * dy, (nz - 1) * dz};
  }
};

}  // namespace seistet
