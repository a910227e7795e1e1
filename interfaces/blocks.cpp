// SPDX-License-Identifier: AGPL-3.0-or-later
#include "interfaces/blocks.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>

#include "core/errors.h"

namespace seistet::interfaces {
namespace {

using Index = std::int64_t;
using Box = std::array<std::array<Index, 2>, 3>;  // [axis][first, last] node indices

/// Along one axis of a box: per node layer, the cost of the selected nodes, the number of
/// (selected) cut columns, and how many of them touch another region within `kReach` layers.
struct Profile {
  std::vector<double> cost;
  std::vector<std::uint64_t> area, contact;
};
constexpr Index kReach = 3;

/// `selected(i)` picks the nodes to cut; `region_of(i)` is the region a node lies in.
template <typename Selected>
Profile profile(const Grid& grid, const std::vector<std::int32_t>& region_label, const Box& box,
                int axis, const std::vector<double>& node_cost, Selected selected) {
  const Index n[3] = {grid.nx, grid.ny, grid.nz};
  Profile p;
  const Index layers = box[axis][1] - box[axis][0] + 1;
  p.cost.assign(layers, 0);
  p.area.assign(layers, 0);
  p.contact.assign(layers, 0);
  for (Index iy = box[1][0]; iy <= box[1][1]; ++iy) {
    for (Index ix = box[0][0]; ix <= box[0][1]; ++ix) {
      for (Index iz = box[2][0]; iz <= box[2][1]; ++iz) {
        const std::size_t i = grid.index(ix, iy, iz);
        if (!selected(i)) continue;
        const Index at[3] = {ix, iy, iz};
        const Index layer = at[axis] - box[axis][0];
        p.cost[layer] += node_cost[i];
        ++p.area[layer];
        bool near_interface = false;
        for (Index step = -kReach; step <= kReach && !near_interface; ++step) {
          Index q[3] = {ix, iy, iz};
          q[axis] += step;
          if (q[axis] < 0 || q[axis] >= n[axis]) continue;
          near_interface = region_label[grid.index(q[0], q[1], q[2])] != region_label[i];
        }
        p.contact[layer] += near_interface;
      }
    }
  }
  return p;
}

/// Cut between layers c-1 and c of the profile (c in [1, layers)): the candidate in [lo, hi]
/// with the smallest share of cut nodes near an interface plus a balance penalty.
Index best_cut(const Profile& p, Index lo, Index hi, double balance_weight) {
  const Index layers = static_cast<Index>(p.cost.size());
  std::vector<double> before(layers + 1, 0);
  for (Index i = 0; i < layers; ++i) before[i + 1] = before[i] + p.cost[i];
  const double total = before[layers];
  Index best = -1;
  double best_score = std::numeric_limits<double>::infinity();
  for (Index c = std::max<Index>(lo, 1); c <= std::min(hi, layers - 1); ++c) {
    const double area = static_cast<double>(p.area[c - 1] + p.area[c]);
    if (area == 0) continue;
    const double near = static_cast<double>(p.contact[c - 1] + p.contact[c]) / area;
    const double score = near + balance_weight * std::abs(before[c] / total - 0.5);
    if (score < best_score) {
      best_score = score;
      best = c;
    }
  }
  return best;
}

constexpr Box kEmptyBox{{{std::numeric_limits<Index>::max(), -1},
                         {std::numeric_limits<Index>::max(), -1},
                         {std::numeric_limits<Index>::max(), -1}}};

void grow(Box& box, Index ix, Index iy, Index iz) {
  const Index at[3] = {ix, iy, iz};
  for (int k = 0; k < 3; ++k) {
    box[k][0] = std::min(box[k][0], at[k]);
    box[k][1] = std::max(box[k][1], at[k]);
  }
}

/// Recursive bisection of every block heavier than `limit`.
void bisect(const Grid& grid, const Segmentation& seg, const std::vector<double>& node_cost,
            double limit, double min_cut_size_spacings, std::vector<std::int32_t>& label,
            std::vector<std::int32_t>& block_region, std::vector<BlockCut>& cuts) {
  std::vector<double> cost(block_region.size(), 0), nodes(block_region.size(), 0);
  std::vector<Box> boxes(block_region.size(), kEmptyBox);  // of each block's nodes
  for (Index iy = 0; iy < grid.ny; ++iy) {
    for (Index ix = 0; ix < grid.nx; ++ix) {
      for (Index iz = 0; iz < grid.nz; ++iz) {
        const std::size_t i = grid.index(ix, iy, iz);
        if (label[i] < 0) continue;
        cost[label[i]] += node_cost[i];
        nodes[label[i]] += 1;
        grow(boxes[label[i]], ix, iy, iz);
      }
    }
  }
  // The edge of the regular tet at a block's mean density: 6 sqrt(2) cell / h^3 tets per node.
  const double cell = grid.dx * grid.dy * grid.dz;
  const double min_size = min_cut_size_spacings * std::min({grid.dx, grid.dy, grid.dz});
  const auto coarse_enough = [&](std::int32_t b) {
    return cost[b] > 0 && std::cbrt(6 * std::sqrt(2.0) * cell * nodes[b] / cost[b]) >= min_size;
  };
  std::deque<std::int32_t> pending;
  for (std::size_t b = 0; b < cost.size(); ++b) pending.push_back(static_cast<std::int32_t>(b));
  const double d[3] = {grid.dx, grid.dy, grid.dz};
  while (!pending.empty()) {
    const std::int32_t b = pending.front();
    pending.pop_front();
    if (cost[b] <= limit || !coarse_enough(b)) continue;
    const Box box = boxes[b];
    int axis = 0;
    for (int k = 1; k < 3; ++k) {
      if ((box[k][1] - box[k][0]) * d[k] > (box[axis][1] - box[axis][0]) * d[axis]) axis = k;
    }
    const Profile p = profile(grid, seg.label, box, axis, node_cost,
                              [&](std::size_t i) { return label[i] == b; });
    // Candidates: the cuts leaving 30 .. 70 % of the cost on either side.
    const Index layers = static_cast<Index>(p.cost.size());
    double running = 0;
    Index lo = layers, hi = 0;
    for (Index c = 1; c < layers; ++c) {
      running += p.cost[c - 1];
      const double share = running / cost[b];
      if (share >= 0.3 && lo == layers) lo = c;
      if (share <= 0.7) hi = c;
    }
    const Index cut = best_cut(p, lo, hi, 0.5);
    if (cut < 0) continue;  // a single layer: cannot be cut along its longest axis
    cuts.push_back({block_region[b], axis, (box[axis][0] + cut - 0.5) * d[axis],
                    static_cast<double>(p.contact[cut - 1] + p.contact[cut]) /
                        static_cast<double>(p.area[cut - 1] + p.area[cut])});
    const auto next = static_cast<std::int32_t>(block_region.size());
    block_region.push_back(block_region[b]);
    cost.push_back(0);
    nodes.push_back(0);
    boxes[b] = kEmptyBox;
    boxes.push_back(kEmptyBox);
    const Index split = box[axis][0] + cut;
    for (Index iy = box[1][0]; iy <= box[1][1]; ++iy) {
      for (Index ix = box[0][0]; ix <= box[0][1]; ++ix) {
        for (Index iz = box[2][0]; iz <= box[2][1]; ++iz) {
          const std::size_t i = grid.index(ix, iy, iz);
          const Index at[3] = {ix, iy, iz};
          if (label[i] != b) continue;
          if (at[axis] < split) {
            grow(boxes[b], ix, iy, iz);
            continue;
          }
          grow(boxes[next], ix, iy, iz);
          label[i] = next;
          cost[b] -= node_cost[i];
          cost[next] += node_cost[i];
          nodes[b] -= 1;
          nodes[next] += 1;
        }
      }
    }
    pending.push_back(b);
    pending.push_back(next);
  }
}

/// Every region cut by the planes of a counts[0] x counts[1] x counts[2] division.
void divide(const Grid& grid, const Segmentation& seg, const std::vector<double>& node_cost,
            const std::array<int, 3>& counts, std::vector<std::int32_t>& label,
            std::vector<std::int32_t>& block_region, std::vector<BlockCut>& planes) {
  const Index n[3] = {grid.nx, grid.ny, grid.nz};
  const Box all{{{0, grid.nx - 1}, {0, grid.ny - 1}, {0, grid.nz - 1}}};
  std::array<std::vector<Index>, 3> cuts;  // first node layer of each division but the first
  for (int axis = 0; axis < 3; ++axis) {
    if (counts[axis] <= 1) continue;
    const Profile p = profile(grid, seg.label, all, axis, node_cost,
                              [&](std::size_t i) { return seg.label[i] >= 0; });
    const double width = static_cast<double>(n[axis]) / counts[axis];
    for (int k = 1; k < counts[axis]; ++k) {
      const auto centre = static_cast<Index>(std::lround(k * width));
      const auto reach = static_cast<Index>(width / 8);
      const Index cut = best_cut(p, centre - reach, centre + reach, 0.0);
      if (cut > 0 && (cuts[axis].empty() || cut > cuts[axis].back())) {
        cuts[axis].push_back(cut);
        const double d[3] = {grid.dx, grid.dy, grid.dz};
        planes.push_back(
            {-1, axis, (cut - 0.5) * d[axis],
             static_cast<double>(p.contact[cut - 1] + p.contact[cut]) /
                 std::max<double>(1, static_cast<double>(p.area[cut - 1] + p.area[cut]))});
      }
    }
  }
  // Block of (region, division index per axis), numbered in order of appearance.
  std::vector<std::int64_t> keys;
  std::vector<std::int64_t> node_key(label.size(), -1);
  const std::int64_t stride[3] = {1, counts[0] + 1, (counts[0] + 1) * (counts[1] + 1)};
  const std::int64_t per_region = stride[2] * (counts[2] + 1);
  for (std::size_t i = 0; i < label.size(); ++i) {
    if (label[i] < 0) continue;
    const auto node = grid.node_of(i);
    std::int64_t key = label[i] * per_region;
    for (int axis = 0; axis < 3; ++axis) {
      const auto division =
          std::upper_bound(cuts[axis].begin(), cuts[axis].end(), node[axis]) - cuts[axis].begin();
      key += division * stride[axis];
    }
    node_key[i] = key;
    keys.push_back(key);
  }
  std::sort(keys.begin(), keys.end());
  keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
  block_region.resize(keys.size());
  for (std::size_t b = 0; b < keys.size(); ++b) {
    block_region[b] = static_cast<std::int32_t>(keys[b] / per_region);
  }
  for (std::size_t i = 0; i < label.size(); ++i) {
    if (node_key[i] < 0) continue;
    label[i] = static_cast<std::int32_t>(std::lower_bound(keys.begin(), keys.end(), node_key[i]) -
                                         keys.begin());
  }
}

}  // namespace

Blocks split_into_blocks(const Grid& grid, const Segmentation& seg,
                         const std::vector<double>& node_cost, const BlockOptions& options) {
  for (const int c : options.counts) {
    if (c < 0 || c > 1000) {
      throw InputError("--blocks: each count must be in 1..1000 (got " + std::to_string(c) + ")");
    }
  }
  const bool automatic = options.counts == std::array<int, 3>{0, 0, 0};
  if (!automatic && std::count(options.counts.begin(), options.counts.end(), 0) > 0) {
    throw InputError("--blocks: give NX,NY,NZ all >= 1, or auto");
  }
  if (automatic && !(options.max_cost_fraction > 0 && options.max_cost_fraction <= 1)) {
    throw InputError("block cost fraction must be in (0, 1]");
  }
  if (node_cost.size() != seg.label.size()) throw InputError("block costs: one per node expected");

  Blocks out;
  std::vector<std::int32_t> label = seg.label;
  std::vector<std::int32_t> block_region(seg.regions.size());
  for (std::size_t r = 0; r < block_region.size(); ++r)
    block_region[r] = static_cast<std::int32_t>(r);
  if (automatic) {
    double total = 0;
    for (std::size_t i = 0; i < label.size(); ++i) {
      if (label[i] >= 0) total += node_cost[i];
    }
    bisect(grid, seg, node_cost,
           std::max(options.max_cost_fraction * total, options.min_block_tets),
           options.min_cut_size_spacings, label, block_region, out.cuts);
  } else {
    divide(grid, seg, node_cost, options.counts, label, block_region, out.cuts);
  }

  if (block_region.size() != seg.regions.size() || !automatic) make_manifold(grid, label);
  const std::vector<std::int32_t> before = label;
  out.blocks = recompute_regions(grid, label);
  out.region.assign(out.blocks.size(), 0);
  for (std::size_t i = 0; i < label.size(); ++i) {
    if (label[i] >= 0) out.region[label[i]] = block_region[before[i]];
  }
  out.label = std::move(label);
  return out;
}

}  // namespace seistet::interfaces
