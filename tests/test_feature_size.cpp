// SPDX-License-Identifier: AGPL-3.0-or-later
// Thickness bound on the size field: thin layers get small sizes, thick ones are left alone.
#include <gtest/gtest.h>

#include <cmath>

#include "core/grid.h"
#include "interfaces/feature_size.h"
#include "interfaces/segmentation.h"
#include "interfaces/size_field.h"

namespace seistet::interfaces {
namespace {

// 20 x 20 x 40 nodes at 10 m: region 0 above z = 95 m, a thin region 1 from 95 to 125 m
// (3 nodes, 30 m thick), region 2 below (thick).
struct ThinLayer {
  Grid grid;
  std::vector<std::int32_t> label;
  ThinLayer() {
    grid.nx = grid.ny = 20;
    grid.nz = 40;
    grid.dx = grid.dy = grid.dz = 10;
    grid.velocity.assign(grid.node_count(), 2000.0f);
    label.assign(grid.node_count(), 0);
    for (std::int64_t iy = 0; iy < grid.ny; ++iy) {
      for (std::int64_t ix = 0; ix < grid.nx; ++ix) {
        for (std::int64_t iz = 0; iz < grid.nz; ++iz) {
          const std::size_t i = grid.index(ix, iy, iz);
          label[i] = iz < 10 ? 0 : (iz < 13 ? 1 : 2);
          grid.velocity[i] = label[i] == 1 ? 2500.0f : (label[i] == 0 ? 2000.0f : 3000.0f);
        }
      }
    }
  }
};

TEST(ThicknessBound, ThinLayerIsBoundedByItsThickness) {
  const ThinLayer m;
  const auto bound = thickness_size_bound(m.grid, m.label, 1.0, 100.0, 0.0);
  // The layer is 30 m thick between the midway interfaces: 2 * (largest distance to another
  // label, 15 m at its middle node) = 30 m.
  EXPECT_NEAR(bound[m.grid.index(10, 10, 11)], 30.0, 1e-4);
  EXPECT_NEAR(bound[m.grid.index(10, 10, 10)], 30.0, 1e-4);
}

TEST(ThicknessBound, ThickRegionsAreNotBoundedBelowTwiceTheRadius) {
  const ThinLayer m;
  const double radius = 60.0;
  const auto bound = thickness_size_bound(m.grid, m.label, 1.0, radius, 0.0);
  // Region 2 is 265 m thick: even next to the thin layer, its nodes reach 60 m deep.
  EXPECT_GE(bound[m.grid.index(10, 10, 13)], 2 * radius - 1e-3);
  EXPECT_GE(bound[m.grid.index(10, 10, 30)], 2 * radius - 1e-3);
}

TEST(ThicknessBound, IsIndependentOfTheThreadCount) {
  ThinLayer m;
  // A tilted thin body, so the sweeps cross chunk and row boundaries in every direction.
  for (std::int64_t iy = 0; iy < m.grid.ny; ++iy) {
    for (std::int64_t ix = 0; ix < m.grid.nx; ++ix) {
      for (std::int64_t iz = 0; iz < m.grid.nz; ++iz) {
        if (std::abs(iz - 20 - (ix + iy) / 4) <= 1) m.label[m.grid.index(ix, iy, iz)] = 3;
      }
    }
  }
  const auto serial = thickness_size_bound(m.grid, m.label, 1.0, 80.0, 0.0, 1);
  EXPECT_EQ(thickness_size_bound(m.grid, m.label, 1.0, 80.0, 0.0, 3), serial);
  EXPECT_EQ(thickness_size_bound(m.grid, m.label, 1.0, 80.0, 0.0, 8), serial);
}

TEST(ThicknessBound, FloorAndFactorApply) {
  const ThinLayer m;
  const auto bound = thickness_size_bound(m.grid, m.label, 0.5, 100.0, 20.0);
  EXPECT_NEAR(bound[m.grid.index(5, 5, 11)], 20.0, 1e-4);  // 0.5 * 30 = 15, floored to 20
}

TEST(ThicknessBound, LimitLowersTheSizeFieldAndKeepsItGraded) {
  const ThinLayer m;
  SizeOptions options;
  options.fmax = 5;
  options.epw = 4;  // h = v / 20: 100, 125, 150 m
  SizeField size(m.grid, options);
  // Before: 125 m in the layer, graded down from the slower region above: 100 + 0.3 * 20.
  EXPECT_NEAR(size.size_at(100, 100, 110), 106.0, 1e-3);
  size.limit(thickness_size_bound(m.grid, m.label, 1.0, 100.0, 0.0));
  EXPECT_NEAR(size.size_at(100, 100, 110), 30.0, 1e-3);
  // Graded away from the layer: at most g per metre above the bound.
  EXPECT_LE(size.size_at(100, 100, 300), 30.0 + 0.3 * 190.0 + 1e-3);
  EXPECT_GT(size.size_at(100, 100, 300), 30.0);
}

}  // namespace
}  // namespace seistet::interfaces
