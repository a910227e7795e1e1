// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// Cutting large regions into blocks, so that no volume-meshing task dominates the run.

#include <array>
#include <cstdint>
#include <vector>

#include "core/grid.h"
#include "interfaces/segmentation.h"

namespace seistet::interfaces {

struct BlockOptions {
  /// {0, 0, 0}: automatic, every region is bisected recursively until no block's expected cost
  /// exceeds max_cost_fraction of the total. Otherwise every region is cut by the planes of an
  /// NX x NY x NZ division of the box.
  std::array<int, 3> counts{0, 0, 0};
  /// Largest share of the total expected cost one block may carry (automatic mode). Fixed, not
  /// derived from the rank count, so the mesh does not depend on how many ranks make it.
  double max_cost_fraction = 1.0 / 16;
  /// Blocks with fewer expected tets are never cut (automatic mode): meshing them takes about a
  /// second, and every cut adds surface work and constrains the volume mesh.
  double min_block_tets = 2.5e5;
  /// Nor are blocks whose elements are smaller than this many grid spacings (the size of a tet of
  /// their mean expected density): where h is near the spacing, the curves a cut makes with the
  /// interfaces are at element scale and leave poorly shaped tets (min dihedral 3.6 deg instead of
  /// 7.5 on seed-small, where h ~ 1 spacing).
  double min_cut_size_spacings = 2;
};

/// One planar cut, between two node layers.
struct BlockCut {
  std::int32_t region = 0;    ///< the region cut (-1: a plane of an NX x NY x NZ division)
  int axis = 0;               ///< 0 x, 1 y, 2 z
  double position = 0;        ///< local coordinate of the plane (midway between the layers), m
  double near_interface = 0;  ///< share of the cut's nodes within 3 nodes of another region
};

/// Labels after cutting: blocks take the place of regions in the interface complex, so a cut is
/// an interface like any other, meshed once and shared by the blocks on both sides.
struct Blocks {
  std::vector<std::int32_t> label;   ///< per node: block id (canonical, as Segmentation) or kAir
  std::vector<Region> blocks;        ///< statistics per block, as Segmentation::regions
  std::vector<std::int32_t> region;  ///< per block: the region it is part of
  std::vector<BlockCut> cuts;        ///< in the order they were made
};

/// Cuts are planes between two node layers, chosen (within the middle 40 % of the block's cost,
/// or within 1/8 of a division around the regular position) where the fewest of the cut's nodes
/// lie within 3 nodes of another region along the cut's normal: a cut never runs close to and
/// along an interface if it can cross it instead. `node_cost` is the expected tets of each node's
/// cell (Grid::index order). Labels are made manifold again afterwards. Deterministic.
Blocks split_into_blocks(const Grid& grid, const Segmentation& seg,
                         const std::vector<double>& node_cost, const BlockOptions& options);

}  // namespace seistet::interfaces
