// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// Model velocity at arbitrary points, from the nodes of one region only.

#include <cstdint>
#include <vector>

#include "core/grid.h"
#include "interfaces/segmentation.h"

namespace seistet::interfaces {

/// Trilinear interpolation over the region's nodes among the 8 around the point (weights
/// renormalised), so a tet next to an interface never mixes in the other side's velocity. When
/// none of the 8 belongs to the region (the sized surface cuts a corner), the nearest node of the
/// region within two cells is used, then the region's mean velocity. Thread-safe.
class RegionVelocity {
 public:
  RegionVelocity(const Grid& grid, const Segmentation& segmentation)
      : grid_(grid), seg_(segmentation) {}

  /// `p` in local coordinates (metres from the first node).
  double at(std::int32_t region, const double* p) const;

 private:
  const Grid& grid_;
  const Segmentation& seg_;
};

}  // namespace seistet::interfaces
