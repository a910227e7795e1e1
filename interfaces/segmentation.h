// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// Splits a velocity grid into regions bounded by velocity discontinuities.

#include <array>
#include <cstdint>
#include <vector>

#include "core/grid.h"

namespace seistet::interfaces {

/// Label of air nodes (velocity <= 0 or NaN): outside the domain.
inline constexpr std::int32_t kAir = -1;

struct SegmentationOptions {
  /// Two 6-neighbour nodes belong to one region when their relative jump
  /// |va - vb| / min(va, vb) is at most `jump`, unless the link is a sharp step (below).
  double jump = 0.1;
  /// Regions whose volume (m^3) is below this are merged into the neighbour they share most
  /// grid faces with. 0 keeps every region.
  double min_region_volume = 0;
  /// Parts of a region thinner than this (m) go to the neighbour across the nearer interface:
  /// a node whose run of same-region nodes along some grid axis spans at most this (a run of
  /// n nodes spans n spacings). Negative: one grid spacing along each axis (the one-node
  /// parts: pinch-out tips, one-node beds); 0 (the default) keeps everything. One spacing was
  /// measured to cost angle, not win it: seed at 5 Hz 6.25 -> 4.02 deg (it shaves the salt
  /// cap's rim), 60 unseen random-geology runs 47 -> 49 meshes below 5 deg.
  double min_thickness = 0;
  /// Slabs of a region at most this thick (m) in depth that lie against the top or bottom
  /// face of the grid, with another region beyond them, go to that region as above. A layer
  /// that only begins in the grid's last node row (or ends in its first) is such a slab: its
  /// interface runs a fraction of a cell off the face, and every tet between them is flat.
  /// Negative (the default): one grid spacing in depth; 0 keeps them. Only in depth and only
  /// slabs (find_face_slabs): at a side face, or beside a steep interface's last column, the
  /// same move notches the interface (at every face: seed at 5 Hz 17.52 -> 4.54 deg).
  double min_face_thickness = -1;
  /// A sharp step: a link whose relative jump is at least `sharp_jump` and at least `sharpness`
  /// times that of each link next to it on its grid line (one node on, either side; a step back
  /// of at least `sharp_jump` there is the far face of a body one node thick, and not counted)
  /// is an interface too. So a 5 % step between layers whose velocity changes by 0.25 % per node
  /// separates them, while a gradient (neighbouring links alike), a step smoothed over a few
  /// nodes, or noise (an isolated large link does not enclose anything) stays in one region.
  /// 0 turns it off; ignored with a material volume.
  double sharp_jump = 0.03;
  double sharpness = 4;
  int threads = 1;  ///< for the thin-part scans (the result does not depend on it)
};

/// Volume given from one region to another by the thin-part removal, in final region ids;
/// `from` is -1 when nothing of the giving region remained.
struct ThinTransfer {
  std::int32_t from = 0, to = 0;
  double from_velocity = 0;  ///< mean velocity of the moved nodes (m/s)
  std::int64_t nodes = 0;
  double volume = 0;  ///< m^3
};

/// A region below SegmentationOptions::min_region_volume merged into a neighbour, as it was
/// before the merge; `into` is the final region id that holds it.
struct SmallRegionMerge {
  std::int64_t nodes = 0;
  double volume = 0;           ///< m^3, node cells clipped to the node box
  float v_min = 0, v_max = 0;  ///< over its nodes that carry a velocity
  std::int32_t into = 0;
  /// Where it was: the smallest and largest node index along x, y, z over its nodes.
  std::array<std::int64_t, 3> first_node{0, 0, 0}, last_node{0, 0, 0};
};

struct Region {
  std::int32_t id = 0;
  std::int64_t node_count = 0;
  /// Volume of the region's node cells clipped to the node box (m^3): the volume a surface
  /// through the midpoints between nodes would enclose.
  double volume = 0;
  /// Velocity range and mean over the region's nodes that carry a velocity (manifold cleaning
  /// may give a region a few air nodes); 0 when there are none.
  float v_min = 0, v_max = 0;
  double v_mean = 0;
  /// The same over those nodes for Grid::vs and Grid::rho; 0 where the grid has none.
  float vs_min = 0, vs_max = 0, rho_min = 0, rho_max = 0;
  /// The material (Grid::material) most of the region's nodes carry; -1 without a volume.
  std::int32_t material = -1;
};

struct Segmentation {
  /// One label per grid node in Grid::index order: a region id, or kAir.
  std::vector<std::int32_t> label;
  /// regions[i].id == i. Ids are canonical: ordered by the smallest node index they hold.
  std::vector<Region> regions;
  /// What the thin-part removal moved, by (from, to); empty when nothing was thin.
  std::vector<ThinTransfer> thin_transfers;
  /// The regions merged for their size, in the order of their smallest node index.
  std::vector<SmallRegionMerge> small_merges;
};

/// Connected components of jump-free 6-neighbour links (union-find; of equal-material links when
/// the grid has a material volume), thin parts given to their neighbours
/// (SegmentationOptions::min_thickness), small regions merged, point contacts between two
/// regions (a single grid face sharing no grid square with another between them) given to the
/// third region beside them until none is left, labels made manifold (make_manifold), ids
/// renumbered canonically, statistics computed.
/// Throws InputError when the grid holds no velocity node.
Segmentation segment(const Grid& grid, const SegmentationOptions& options);

/// Relabels the fewest nodes it can so that, in every 2x2x2 cell of the grid padded by one layer
/// of outside nodes, each region's corners and the other corners are each 6-connected within the
/// cell, and no 2x2 face holds a region on one diagonal only. Then the boundary of every region's
/// voxel set is a closed 2-manifold, which the interface complex relies on. Outside nodes (padding)
/// are never relabelled; air may be. Returns the number of relabelled nodes. Deterministic.
/// Region statistics are not updated: call recompute_regions afterwards. Labels must be kAir or
/// below the node count (else std::invalid_argument), as for recompute_regions.
std::size_t make_manifold(const Grid& grid, std::vector<std::int32_t>& label);

/// Renumbers labels canonically (dropping empty regions) and recomputes the region table.
std::vector<Region> recompute_regions(const Grid& grid, std::vector<std::int32_t>& label);

}  // namespace seistet::interfaces
