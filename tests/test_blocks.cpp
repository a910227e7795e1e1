// SPDX-License-Identifier: AGPL-3.0-or-later
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <vector>

#include "core/errors.h"
#include "interfaces/blocks.h"
#include "models/builtin_models.h"

namespace seistet::interfaces {
namespace {

TEST(Blocks, ExplicitDivisionCutsEveryRegionAtTheSamePlanes) {
  const Grid grid = models::make_builtin_model("layers");
  const Segmentation seg = segment(grid, SegmentationOptions{});
  ASSERT_EQ(seg.regions.size(), 3u);
  BlockOptions options;
  options.counts = {2, 1, 1};
  const Blocks blocks =
      split_into_blocks(grid, seg, std::vector<double>(grid.node_count(), 1.0), options);
  ASSERT_EQ(blocks.blocks.size(), 6u);
  std::vector<double> volume(3, 0);
  std::vector<int> per_region(3, 0);
  for (std::size_t b = 0; b < blocks.blocks.size(); ++b) {
    volume.at(blocks.region[b]) += blocks.blocks[b].volume;
    ++per_region.at(blocks.region[b]);
  }
  EXPECT_EQ(per_region, (std::vector<int>{2, 2, 2}));
  for (int r = 0; r < 3; ++r) EXPECT_NEAR(volume[r], seg.regions[r].volume, 1e-6 * volume[r]);
  // One plane in x: every block lies on one side of it, and every node keeps its region.
  std::set<std::int64_t> cut_between;
  for (std::size_t i = 0; i < grid.node_count(); ++i) {
    ASSERT_EQ(blocks.region[blocks.label[i]], seg.label[i]) << "node " << i;
    const auto n = grid.node_of(i);
    if (n[0] + 1 < grid.nx && blocks.label[i] != blocks.label[grid.index(n[0] + 1, n[1], n[2])] &&
        seg.label[i] == seg.label[grid.index(n[0] + 1, n[1], n[2])]) {
      cut_between.insert(n[0]);
    }
  }
  ASSERT_EQ(cut_between.size(), 1u);
  EXPECT_NEAR(static_cast<double>(*cut_between.begin()), grid.nx / 2.0, grid.nx / 8.0 + 1);
}

TEST(Blocks, AutomaticCutsBalanceTheCostAndStayAwayFromAnInterface) {
  // 2000 m/s with a 4000 m/s slab at ix 19..20 in the upper half: an interface parallel to the
  // cut planes right where a balanced cut of the long x axis would go.
  Grid grid;
  grid.nx = 40;
  grid.ny = 8;
  grid.nz = 20;
  grid.dx = grid.dy = grid.dz = 10;
  grid.velocity.assign(grid.node_count(), 2000.0f);
  for (std::int64_t iy = 0; iy < grid.ny; ++iy) {
    for (std::int64_t iz = 0; iz < 10; ++iz) {
      for (std::int64_t ix = 19; ix <= 20; ++ix) grid.velocity[grid.index(ix, iy, iz)] = 4000.0f;
    }
  }
  const Segmentation seg = segment(grid, SegmentationOptions{});
  ASSERT_EQ(seg.regions.size(), 2u);
  BlockOptions options;
  options.max_cost_fraction = 0.5;
  options.min_block_tets = 0;
  options.min_cut_size_spacings = 0;
  const std::vector<double> cost(grid.node_count(), 1.0);
  const Blocks blocks = split_into_blocks(grid, seg, cost, options);
  const double total = static_cast<double>(grid.node_count());
  std::vector<double> block_cost(blocks.blocks.size(), 0);
  for (std::size_t i = 0; i < grid.node_count(); ++i) block_cost[blocks.label[i]] += cost[i];
  for (const double c : block_cost) EXPECT_LE(c, 0.5 * total + 1e-9);
  // The big region is cut once in x, and none of the cut's nodes has the slab within 3 nodes
  // along the cut's normal: the cut crosses below the slab instead of running beside it.
  const std::int32_t big = seg.label[grid.index(0, 0, 0)];
  std::set<std::int64_t> cuts;
  for (std::size_t i = 0; i < grid.node_count(); ++i) {
    const auto n = grid.node_of(i);
    if (n[0] + 1 >= grid.nx || seg.label[i] != big) continue;
    const std::size_t j = grid.index(n[0] + 1, n[1], n[2]);
    if (seg.label[j] == big && blocks.label[i] != blocks.label[j]) cuts.insert(n[0]);
  }
  ASSERT_EQ(cuts.size(), 1u);
  const std::int64_t cut = *cuts.begin();
  for (std::int64_t ix = cut; ix <= cut + 1; ++ix) {
    for (std::int64_t iy = 0; iy < grid.ny; ++iy) {
      for (std::int64_t iz = 0; iz < grid.nz; ++iz) {
        if (seg.label[grid.index(ix, iy, iz)] != big) continue;
        for (std::int64_t jx = std::max<std::int64_t>(0, ix - 3);
             jx <= std::min(grid.nx - 1, ix + 3); ++jx) {
          EXPECT_EQ(seg.label[grid.index(jx, iy, iz)], big)
              << "cut node " << ix << "," << iy << "," << iz;
        }
      }
    }
  }
  // Deterministic.
  EXPECT_EQ(split_into_blocks(grid, seg, cost, options).label, blocks.label);
}

TEST(Blocks, ElementsNearTheGridSpacingAreNeverCut) {
  const Grid grid = models::make_builtin_model("layers");
  const Segmentation seg = segment(grid, SegmentationOptions{});
  BlockOptions options;
  options.min_block_tets = 0;
  options.max_cost_fraction = 0.1;
  // h of the regular tet at this density: cbrt(6 sqrt(2) cell / cost).
  const double cell = grid.dx * grid.dy * grid.dz, spacing = std::min({grid.dx, grid.dy, grid.dz});
  const auto cost_for = [&](double h) { return 6 * std::sqrt(2.0) * cell / (h * h * h); };
  const Blocks fine = split_into_blocks(
      grid, seg, std::vector<double>(grid.node_count(), cost_for(1.9 * spacing)), options);
  EXPECT_EQ(fine.blocks.size(), seg.regions.size());
  EXPECT_TRUE(fine.cuts.empty());
  const Blocks coarse = split_into_blocks(
      grid, seg, std::vector<double>(grid.node_count(), cost_for(2.1 * spacing)), options);
  EXPECT_GT(coarse.blocks.size(), seg.regions.size());
  EXPECT_EQ(coarse.cuts.size(), coarse.blocks.size() - seg.regions.size());
}

TEST(Blocks, RejectsBadCounts) {
  const Grid grid = models::make_builtin_model("layers");
  const Segmentation seg = segment(grid, SegmentationOptions{});
  const std::vector<double> cost(grid.node_count(), 1.0);
  BlockOptions options;
  options.counts = {2, 0, 1};
  EXPECT_THROW(split_into_blocks(grid, seg, cost, options), InputError);
  options.counts = {0, 0, 0};
  options.max_cost_fraction = 0;
  EXPECT_THROW(split_into_blocks(grid, seg, cost, options), InputError);
}

}  // namespace
}  // namespace seistet::interfaces
