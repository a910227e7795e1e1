// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// The part of the model one subdomain needs: sizes, velocities and membership on a box of nodes.

#include <array>
#include <cstdint>
#include <vector>

#include "core/bytes.h"
#include "core/grid.h"
#include "interfaces/size_field.h"

namespace seistet::interfaces {

/// Nodes [first, first + count) of a model grid of `grid_count` nodes. A worker meshing one
/// subdomain holds this instead of the whole grid; sampling a point whose grid cell lies in the
/// window gives exactly what sampling the whole grid would.
struct ModelWindow {
  std::array<std::int64_t, 3> grid_count{0, 0, 0};  ///< nodes of the whole grid, x y z
  std::array<std::int64_t, 3> first{0, 0, 0};       ///< first window node, x y z
  std::array<std::int64_t, 3> count{0, 0, 0};       ///< window nodes, x y z
  std::array<double, 3> spacing{1, 1, 1};
  /// Per window node, in Grid::index order over the window (z fastest, then x, then y).
  std::vector<float> size;           ///< graded target edge length, m
  std::vector<float> velocity;       ///< model velocity, m/s
  /// 1 where the node belongs to the subdomain's label and carries a velocity (not air)
  std::vector<std::uint8_t> member;
  double mean_velocity = 0;          ///< over the label's nodes: the last fallback of velocity_at
  /// S-wave velocity and density per window node where the model has them (else empty), and
  /// their means over the members (the last fallbacks of vs_at, rho_at).
  std::vector<float> vs, rho;
  double mean_vs = 0, mean_rho = 0;

  std::size_t node_count() const {
    return static_cast<std::size_t>(count[0] * count[1] * count[2]);
  }
  std::size_t index(std::int64_t wx, std::int64_t wy, std::int64_t wz) const {
    return static_cast<std::size_t>(wz + count[2] * (wx + count[0] * wy));
  }

  /// Trilinear target size at `p` (local coordinates), as SizeField::size_at.
  double size_at(const double* p) const;

  /// Model velocity at `p` from the member nodes only: trilinear over the member nodes among the 8
  /// around the point (weights renormalised), so a tet next to an interface never mixes in the
  /// other side; else the nearest member node within two cells; else mean_velocity.
  double velocity_at(const double* p) const;
  /// vs and density at `p`, as velocity_at (only where the window has them).
  double vs_at(const double* p) const;
  double rho_at(const double* p) const;

 private:
  double member_value_at(const std::vector<float>& values, double fallback, const double* p) const;
};

/// The window of nodes around the box [lo, hi] (local coordinates) widened by `margin` nodes and
/// clipped to the grid. Members are the nodes whose label is `member_label`; `mean_velocity` is
/// stored as given. Sizes are copied from `size` when it is not null.
ModelWindow extract_window(const Grid& grid, const std::vector<std::int32_t>& label,
                           std::int32_t member_label, double mean_velocity,
                           const std::array<double, 3>& lo, const std::array<double, 3>& hi,
                           std::int64_t margin, const SizeField* size);

/// A window as bytes (for a task sent to another rank) and back. The decoder throws
/// std::runtime_error on a truncated buffer, a box outside the grid or arrays that are neither
/// empty nor one value per node; `size` must always be there.
void encode(const ModelWindow& window, ByteWriter& out);
ModelWindow decode_model_window(ByteReader& in);

/// The target sizes alone (no velocity, no members) on the window of nodes around [lo, hi],
/// widened by `margin` nodes and clipped to the grid: what remeshing a surface patch reads.
ModelWindow extract_size_window(const SizeField& size, const std::array<double, 3>& lo,
                                const std::array<double, 3>& hi, std::int64_t margin);

}  // namespace seistet::interfaces
