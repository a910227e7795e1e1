// SPDX-License-Identifier: AGPL-3.0-or-later
#include "interfaces/segmentation.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <map>
#include <queue>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "core/errors.h"
#include "core/parallel.h"

namespace seistet::interfaces {
namespace {

using Index = std::int64_t;

/// Label of the padding layer around the grid in make_manifold; never a region id, never air.
constexpr std::int32_t kOutside = std::numeric_limits<std::int32_t>::min();

/// Sweeps of manifold cleaning before giving up. Cleaning provably ends (see ManifoldCleaner);
/// real models need a handful of sweeps.
constexpr int kMaxManifoldSweeps = 100;
/// Relabels by the majority rules a node may undergo; past that only raising fixes touch it.
constexpr std::uint8_t kMajorityRelabelsPerNode = 2;

void check_grid(const Grid& grid) {
  if (grid.nx < 1 || grid.ny < 1 || grid.nz < 1) {
    std::ostringstream msg;
    msg << "velocity grid has no nodes (" << grid.nx << " x " << grid.ny << " x " << grid.nz << ")";
    throw InputError(msg.str());
  }
  if (!grid.material.empty() && grid.material.size() != grid.node_count()) {
    throw InputError("material volume holds " + std::to_string(grid.material.size()) +
                     " labels for " + std::to_string(grid.node_count()) + " nodes");
  }
  if (grid.velocity.size() != grid.node_count()) {
    std::ostringstream msg;
    msg << "velocity grid holds " << grid.velocity.size() << " values for " << grid.node_count()
        << " nodes";
    throw InputError(msg.str());
  }
}

void check_labels(const Grid& grid, const std::vector<std::int32_t>& label) {
  if (label.size() != grid.node_count()) {
    throw std::invalid_argument("label array size does not match the grid node count");
  }
}

/// Per-axis lengths of the node cells clipped to the node box: the first and last node own
/// half a spacing, a single node (flat axis) none.
std::vector<double> axis_cell_lengths(Index n, double spacing) {
  std::vector<double> length(static_cast<std::size_t>(n), spacing);
  if (n == 1) {
    length[0] = 0;
  } else {
    length.front() = length.back() = spacing / 2;
  }
  return length;
}

/// Calls visit(node index, node volume) for every node in index order.
template <typename Visit>
void for_each_node_volume(const Grid& grid, Visit&& visit) {
  const std::vector<double> lx = axis_cell_lengths(grid.nx, grid.dx);
  const std::vector<double> ly = axis_cell_lengths(grid.ny, grid.dy);
  const std::vector<double> lz = axis_cell_lengths(grid.nz, grid.dz);
  std::size_t i = 0;
  for (Index iy = 0; iy < grid.ny; ++iy) {
    for (Index ix = 0; ix < grid.nx; ++ix) {
      const double area = ly[iy] * lx[ix];
      for (Index iz = 0; iz < grid.nz; ++iz, ++i) visit(i, area * lz[iz]);
    }
  }
}

/// Labels index per-label tables: they must be kAir or a region id below the node count.
void check_label_range(const std::vector<std::int32_t>& label) {
  for (const std::int32_t l : label) {
    if (l != kAir && (l < 0 || static_cast<std::size_t>(l) >= label.size())) {
      throw std::invalid_argument("label " + std::to_string(l) +
                                  " is neither kAir nor a region id below the node count");
    }
  }
}

// ---- Connected components ----------------------------------------------------------------

std::int32_t find_root(std::vector<std::int32_t>& parent, std::int32_t i) {
  while (parent[i] != i) {
    parent[i] = parent[parent[i]];  // path halving
    i = parent[i];
  }
  return i;
}

/// Links the larger root under the smaller one, so every root is its component's smallest
/// node index and the components come out in canonical order.
void unite(std::vector<std::int32_t>& parent, std::int32_t a, std::int32_t b) {
  a = find_root(parent, a);
  b = find_root(parent, b);
  if (a < b) {
    parent[b] = a;
  } else if (b < a) {
    parent[a] = b;
  }
}

/// (vb - va) / min(va, vb): the relative jump from a to b, signed.
double signed_jump(double va, double vb) { return (vb - va) / std::min(va, vb); }

/// Fills `label` with canonical component ids (kAir for air) and returns the component count.
/// The union-find forest lives in `label` itself to keep the memory at one int per node.
std::int32_t label_components(const Grid& grid, const SegmentationOptions& options,
                              std::vector<std::int32_t>& label) {
  const std::size_t n = grid.node_count();
  label.resize(n);
  for (std::size_t i = 0; i < n; ++i) label[i] = static_cast<std::int32_t>(i);

  const float* v = grid.velocity.data();
  const bool by_material = !grid.material.empty();
  const bool sharp_steps = options.sharp_jump > 0;
  const std::array<Index, 3> nodes_along{grid.nz, grid.nx, grid.ny};  // axis 0 z, 1 x, 2 y
  const std::array<std::size_t, 3> stride{1, static_cast<std::size_t>(grid.nz),
                                          static_cast<std::size_t>(grid.nz * grid.nx)};
  const auto calm = [&](std::size_t a, std::size_t b) {
    return !Grid::is_air(v[b]) && std::abs(signed_jump(v[a], v[b])) < options.sharp_jump;
  };
  // Whether node `i` at `at` has a link below sharp_jump along another axis than `axis`: then
  // it is part of a body, not a spike.
  const auto in_a_body = [&](std::size_t i, std::array<Index, 3> at, int axis) {
    for (int other = 0; other < 3; ++other) {
      if (other == axis) continue;
      if (at[other] > 0 && calm(i, i - stride[other])) return true;
      if (at[other] + 1 < nodes_along[other] && calm(i, i + stride[other])) return true;
    }
    return false;
  };
  // A vs or density contrast is an interface as a velocity contrast is: above options.jump, or
  // between a fluid (vs = 0) and a solid.
  const auto elastic_continuous = [&](std::size_t a, std::size_t b) {
    for (const std::vector<float>* property : {&grid.vs, &grid.rho}) {
      if (property->size() != n) continue;
      const float pa = (*property)[a], pb = (*property)[b];
      if (pa == pb) continue;
      if (!(pa > 0 && pb > 0) || std::abs(signed_jump(pa, pb)) > options.jump) return false;
    }
    return true;
  };
  // Whether the link from the node before `i` along `axis` to `i` (at `at`) joins: not across a
  // jump above options.jump, nor across a sharp step.
  const auto joins = [&](std::size_t i, std::array<Index, 3> at, int axis) {
    const std::size_t step = stride[axis];
    const std::size_t before = i - step;
    if (Grid::is_air(v[before])) return false;
    if (by_material) return grid.material[i] == grid.material[before];
    if (!elastic_continuous(i, before)) return false;
    const double jump = signed_jump(v[before], v[i]);
    if (std::abs(jump) > options.jump) return false;
    if (!sharp_steps || std::abs(jump) < options.sharp_jump) return true;
    // The variation around: the larger neighbouring link on the line. A neighbouring step back
    // of at least sharp_jump bounds a part one node thick along the line: where that node is
    // part of a body (the rim of any body has such lines) it is the body's far face, not
    // variation; a spike, a node alone, counts it. A missing neighbour (the line's end, air)
    // tells nothing.
    bool seen = false;
    double around = 0;
    const auto consider = [&](double side, std::size_t thin_node, Index thin_at) {
      seen = true;
      std::array<Index, 3> thin = at;
      thin[axis] = thin_at;
      const bool far_face = side * jump < 0 && std::abs(side) >= options.sharp_jump &&
                            in_a_body(thin_node, thin, axis);
      if (!far_face) around = std::max(around, std::abs(side));
    };
    const Index k = at[axis];
    if (k >= 2 && !Grid::is_air(v[before - step]))
      consider(signed_jump(v[before - step], v[before]), before, k - 1);
    if (k + 1 < nodes_along[axis] && !Grid::is_air(v[i + step]))
      consider(signed_jump(v[i], v[i + step]), i, k);
    return !seen || std::abs(jump) < options.sharpness * around;
  };
  std::size_t i = 0;
  for (Index iy = 0; iy < grid.ny; ++iy) {
    for (Index ix = 0; ix < grid.nx; ++ix) {
      for (Index iz = 0; iz < grid.nz; ++iz, ++i) {
        if (Grid::is_air(v[i])) continue;
        const auto node = static_cast<std::int32_t>(i);
        const std::array<Index, 3> at{iz, ix, iy};
        for (int axis = 0; axis < 3; ++axis) {
          if (at[axis] > 0 && joins(i, at, axis))
            unite(label, node, node - static_cast<std::int32_t>(stride[axis]));
        }
      }
    }
  }

  // Every parent precedes its child, so in index order the parent already holds its id.
  std::int32_t count = 0;
  for (std::size_t j = 0; j < n; ++j) {
    if (Grid::is_air(v[j])) {
      label[j] = kAir;
    } else if (label[j] == static_cast<std::int32_t>(j)) {
      label[j] = count++;
    } else {
      label[j] = label[label[j]];
    }
  }
  return count;
}

// ---- Thin parts ----------------------------------------------------------------------------

/// A run of one region's nodes along a grid axis: nodes first + i * stride for i in [i0, i1] of
/// a line of `count` nodes.
struct ThinRun {
  std::size_t first = 0;
  Index stride = 0, count = 0, i0 = 0, i1 = 0;
  double thickness = 0;  ///< (i1 - i0 + 1) spacings
};

/// Every run along `axis` (0 z, 1 x, 2 y) of a region (not air) that spans at most `limit`
/// and does not fill its whole line. The grid is read in memory order, with the state of the
/// open run kept per line, so the strided axes cost what the contiguous one does.
void find_thin_runs(const Grid& grid, const std::vector<std::int32_t>& label, int axis,
                    double limit, std::vector<ThinRun>& runs) {
  const Index n[3] = {grid.nz, grid.nx, grid.ny};
  const Index stride[3] = {1, grid.nz, grid.nz * grid.nx};
  const double spacing[3] = {grid.dz, grid.dx, grid.dy};
  const auto max_nodes = static_cast<Index>(std::floor(limit / spacing[axis] + 1e-9));
  if (max_nodes < 1) return;
  // Lines along `axis` are identified by the node's index with the axis coordinate removed;
  // `start[line]` is where the open run began.
  const Index lines = static_cast<Index>(label.size()) / n[axis];
  std::vector<Index> start(static_cast<std::size_t>(lines), 0);
  std::size_t i = 0;
  for (Index iy = 0; iy < grid.ny; ++iy) {
    for (Index ix = 0; ix < grid.nx; ++ix) {
      for (Index iz = 0; iz < grid.nz; ++iz, ++i) {
        const Index c[3] = {iz, ix, iy};
        const Index along = c[axis];
        const Index line = axis == 0   ? ix + grid.nx * iy
                           : axis == 1 ? iz + grid.nz * iy
                                       : iz + grid.nz * ix;
        Index& s = start[static_cast<std::size_t>(line)];
        const bool ends = along + 1 == n[axis] || label[i + stride[axis]] != label[i];
        if (along == 0) s = 0;
        if (!ends) continue;
        const Index i0 = s, i1 = along;
        s = along + 1;
        if (label[i] == kAir || (i0 == 0 && i1 + 1 == n[axis]) || i1 - i0 + 1 > max_nodes) continue;
        runs.push_back({i - static_cast<std::size_t>(along * stride[axis]), stride[axis], n[axis],
                        i0, i1, static_cast<double>(i1 - i0 + 1) * spacing[axis]});
      }
    }
  }
}

/// The runs in depth of a region (not air) at the top or the bottom face of the grid that span
/// at most `limit` and do not fill their column, where they are part of a slab: no column
/// next to it (in x or y) whose node at that face is of the same region holds more than one
/// node more of it. Beside a column where the region is much thicker the run stays, so an
/// interface that meets the face steeply keeps its last column: moved, it left a notch (a
/// plane dipping 60 degrees on a 40/10 m grid: the sized surface's smallest angle 14.1 -> 6.2
/// deg). Keeping the runs beside any thicker column instead left strips one column wide at
/// the slabs' edges: 280 of 300 random models passed (283 with this rule), 4 below 1 degree.
void find_face_slabs(const Grid& grid, const std::vector<std::int32_t>& label, double limit,
                     std::vector<ThinRun>& runs) {
  const auto max_nodes = static_cast<Index>(std::floor(limit / grid.dz + 1e-9));
  if (max_nodes < 1) return;
  for (const bool top : {true, false}) {
    // Node k from the face of column (ix, iy), and per column the nodes of the run at the face
    // (0 for air or a run that fills the column).
    const auto node = [&](Index ix, Index iy, Index k) {
      return grid.index(ix, iy, top ? k : grid.nz - 1 - k);
    };
    const auto column = [&](Index ix, Index iy) {
      return static_cast<std::size_t>(ix + grid.nx * iy);
    };
    std::vector<Index> depth(column(0, grid.ny), 0);
    for (Index iy = 0; iy < grid.ny; ++iy) {
      for (Index ix = 0; ix < grid.nx; ++ix) {
        const std::int32_t region = label[node(ix, iy, 0)];
        if (region == kAir) continue;
        Index k = 1;
        while (k < grid.nz && label[node(ix, iy, k)] == region) ++k;
        if (k < grid.nz) depth[column(ix, iy)] = k;
      }
    }
    const auto within = [&](Index ix, Index iy, Index nodes) {
      const Index d = depth[column(ix, iy)];
      return d >= 1 && d <= nodes;
    };
    for (Index iy = 0; iy < grid.ny; ++iy) {
      for (Index ix = 0; ix < grid.nx; ++ix) {
        if (!within(ix, iy, max_nodes)) continue;
        const std::int32_t region = label[node(ix, iy, 0)];
        bool slab = true;
        const std::array<std::array<Index, 2>, 4> next{
            {{ix - 1, iy}, {ix + 1, iy}, {ix, iy - 1}, {ix, iy + 1}}};
        for (const auto& [jx, jy] : next) {
          if (jx >= 0 && jx < grid.nx && jy >= 0 && jy < grid.ny &&
              label[node(jx, jy, 0)] == region && !within(jx, jy, max_nodes + 1)) {
            slab = false;
          }
        }
        if (!slab) continue;
        const Index d = depth[column(ix, iy)];
        runs.push_back({grid.index(ix, iy, 0), 1, grid.nz, top ? 0 : grid.nz - d,
                        top ? d - 1 : grid.nz - 1, static_cast<double>(d) * grid.dz});
      }
    }
  }
}

/// The thin-part removal (see SegmentationOptions::min_thickness and min_face_thickness;
/// negative lengths are one spacing): every node of a thin run (find_thin_runs,
/// find_face_slabs) with a region on at least one side goes, through its thinnest such run,
/// to the nearer side's region (the closer velocity on a tie; a neighbour that is itself thin
/// there only when the other is too). One pass, computed from the labels before it, so the
/// order of the scan does not matter: further passes eat into what the first one enlarged
/// (random-geology seed 1: 7.1 % of the volume moved instead of 6.6 %, and a mesh that was not
/// conforming). Returns (node, old label) for every moved node, by node.
std::vector<std::pair<std::size_t, std::int32_t>> remove_thin_parts(
    const Grid& grid, double min_thickness, double min_face_thickness, int threads,
    std::vector<std::int32_t>& label) {
  const double spacing[3] = {grid.dz, grid.dx, grid.dy};
  std::vector<ThinRun> by_axis[3];
  run_parallel(std::vector<std::size_t>{0, 1, 2}, threads, [&](std::size_t axis) {
    find_thin_runs(grid, label, static_cast<int>(axis),
                   min_thickness < 0 ? spacing[axis] : min_thickness, by_axis[axis]);
  });
  std::vector<ThinRun> runs;  // in axis order, whatever the threads did, then the face slabs
  for (const auto& r : by_axis) runs.insert(runs.end(), r.begin(), r.end());
  find_face_slabs(grid, label, min_face_thickness < 0 ? grid.dz : min_face_thickness, runs);
  if (runs.empty()) return {};
  std::vector<std::size_t> thin;  // sorted: the nodes of every thin run
  for (const ThinRun& r : runs) {
    for (Index i = r.i0; i <= r.i1; ++i) thin.push_back(r.first + i * r.stride);
  }
  std::sort(thin.begin(), thin.end());
  thin.erase(std::unique(thin.begin(), thin.end()), thin.end());
  const auto is_thin = [&](std::size_t node) {
    return std::binary_search(thin.begin(), thin.end(), node);
  };
  struct Exit {
    double thickness = std::numeric_limits<double>::infinity();
    std::int32_t to = kAir;
  };
  std::vector<Exit> exit(thin.size());
  const float* v = grid.velocity.data();
  for (const ThinRun& r : runs) {  // axis order, then memory order: deterministic
    const std::size_t before = r.first + (r.i0 - 1) * r.stride;
    const std::size_t after = r.first + (r.i1 + 1) * r.stride;
    const bool has_before = r.i0 > 0 && label[before] != kAir;
    const bool has_after = r.i1 + 1 < r.count && label[after] != kAir;
    if (!has_before && !has_after) continue;
    for (Index i = r.i0; i <= r.i1; ++i) {
      const std::size_t node = r.first + i * r.stride;
      Exit& e = exit[std::lower_bound(thin.begin(), thin.end(), node) - thin.begin()];
      if (!(r.thickness < e.thickness)) continue;
      bool to_before = has_before;
      if (has_before && has_after) {
        const Index d_before = i - r.i0 + 1, d_after = r.i1 - i + 1;
        const bool thin_before = is_thin(before), thin_after = is_thin(after);
        if (thin_before != thin_after) {
          to_before = !thin_before;
        } else if (d_before != d_after) {
          to_before = d_before < d_after;
        } else {
          const double gap_before = std::abs(double(v[node]) - v[before]);
          const double gap_after = std::abs(double(v[node]) - v[after]);
          to_before =
              gap_before != gap_after ? gap_before < gap_after : label[before] < label[after];
        }
      }
      e = {r.thickness, label[to_before ? before : after]};
    }
  }
  // Each exit was decided from the labels before: relabelling as we go changes none of them.
  std::vector<std::pair<std::size_t, std::int32_t>> moved;
  for (std::size_t k = 0; k < thin.size(); ++k) {
    if (exit[k].to == kAir || exit[k].to == label[thin[k]]) continue;
    moved.emplace_back(thin[k], label[thin[k]]);
    label[thin[k]] = exit[k].to;
  }
  return moved;
}

/// The thin-part transfers in final ids. `kept` are the labels right after the removal; the
/// giving region is the final label most of the giver's remaining nodes carry.
std::vector<ThinTransfer> thin_transfers(
    const Grid& grid, const std::vector<std::pair<std::size_t, std::int32_t>>& moved,
    const std::vector<std::int32_t>& kept, const std::vector<std::int32_t>& final_label) {
  std::vector<std::uint8_t> is_giver;
  for (const auto& m : moved) {
    if (static_cast<std::size_t>(m.second) >= is_giver.size()) is_giver.resize(m.second + 1, 0);
    is_giver[m.second] = 1;
  }
  std::map<std::pair<std::int32_t, std::int32_t>, std::int64_t> votes;  // (giver, final)
  auto next_moved = moved.begin();  // by node: the moved nodes do not vote
  for (std::size_t i = 0; i < kept.size(); ++i) {
    if (next_moved != moved.end() && next_moved->first == i) {
      ++next_moved;
      continue;
    }
    if (kept[i] != kAir && final_label[i] != kAir &&
        static_cast<std::size_t>(kept[i]) < is_giver.size() && is_giver[kept[i]]) {
      ++votes[{kept[i], final_label[i]}];
    }
  }
  std::map<std::int32_t, std::pair<std::int64_t, std::int32_t>> survivor;  // giver -> best
  for (const auto& [key, count] : votes) {
    auto& best = survivor.try_emplace(key.first, 0, -1).first->second;
    if (count > best.first) best = {count, key.second};
  }
  const std::vector<double> lx = axis_cell_lengths(grid.nx, grid.dx);
  const std::vector<double> ly = axis_cell_lengths(grid.ny, grid.dy);
  const std::vector<double> lz = axis_cell_lengths(grid.nz, grid.dz);
  std::map<std::pair<std::int32_t, std::int32_t>, ThinTransfer> by_pair;
  for (const auto& [node, from] : moved) {
    if (final_label[node] == kAir) continue;
    const auto it = survivor.find(from);
    const std::int32_t giver = it == survivor.end() ? -1 : it->second.second;
    if (giver == final_label[node]) continue;  // given back by the later stages
    const auto [ix, iy, iz] = grid.node_of(node);
    ThinTransfer& t = by_pair[{giver, final_label[node]}];
    t.from = giver;
    t.to = final_label[node];
    t.from_velocity += grid.velocity[node];
    ++t.nodes;
    t.volume += lx[ix] * ly[iy] * lz[iz];
  }
  std::vector<ThinTransfer> out;
  for (auto& [key, t] : by_pair) {
    t.from_velocity /= static_cast<double>(t.nodes);
    out.push_back(t);
  }
  return out;
}

// ---- Point contacts ------------------------------------------------------------------------

/// Two regions that touch through a single grid face that shares no grid square with another
/// face between them (a layer thinning out between them, or stepping diagonally as it pinches
/// out, leaves such node pairs) would give a patch of one surface-nets quad, smaller than a grid
/// cell and bounded by a closed curve of four vertices: the tets there are slivers. The node of
/// such a contact whose neighbours hold a third region most often goes to that region (ties: the
/// lower id); computed from the labels before, so the scan order does not matter. Returns the
/// number of nodes moved (a move can leave such a contact between the third region and another).
std::size_t remove_point_contacts(const Grid& grid, std::vector<std::int32_t>& label) {
  const Index n[3] = {grid.nz, grid.nx, grid.ny};
  const Index stride[3] = {1, grid.nz, grid.nz * grid.nx};
  const auto node_at = [&](const std::array<Index, 3>& c) {  // c: z, x, y
    return grid.index(c[1], c[2], c[0]);
  };
  const auto inside = [&](const std::array<Index, 3>& c) {
    return c[0] >= 0 && c[1] >= 0 && c[2] >= 0 && c[0] < n[0] && c[1] < n[1] && c[2] < n[2];
  };
  const auto joins = [&](const std::array<Index, 3>& u, const std::array<Index, 3>& v,
                         std::int32_t a, std::int32_t b) {
    if (!inside(u) || !inside(v)) return false;
    const std::int32_t lu = label[node_at(u)], lv = label[node_at(v)];
    return (lu == a && lv == b) || (lu == b && lv == a);
  };
  // True when another face between labels a and b shares a grid square with the face between
  // p (label a) and q = p + 1 along `axis`: their surface-nets quads then share an edge.
  const auto has_patch_neighbour = [&](const std::array<Index, 3>& p, const std::array<Index, 3>& q,
                                       int axis, std::int32_t a, std::int32_t b) {
    for (int side_axis = 0; side_axis < 3; ++side_axis) {
      if (side_axis == axis) continue;
      for (const Index step : {Index{-1}, Index{1}}) {
        std::array<Index, 3> p2 = p, q2 = q;
        p2[side_axis] += step;
        q2[side_axis] += step;
        if (joins(p2, q2, a, b) || joins(p, p2, a, b) || joins(q, q2, a, b)) return true;
      }
    }
    return false;
  };
  std::vector<std::pair<std::size_t, std::int32_t>> moves;
  std::size_t i = 0;
  for (Index iy = 0; iy < grid.ny; ++iy) {
    for (Index ix = 0; ix < grid.nx; ++ix) {
      for (Index iz = 0; iz < grid.nz; ++iz, ++i) {
        const std::int32_t a = label[i];
        if (a == kAir) continue;
        const std::array<Index, 3> p{iz, ix, iy};
        for (int axis = 0; axis < 3; ++axis) {
          if (p[axis] + 1 >= n[axis]) continue;
          const std::size_t j = i + static_cast<std::size_t>(stride[axis]);
          const std::int32_t b = label[j];
          if (b == kAir || b == a) continue;
          std::array<Index, 3> q = p;
          q[axis] += 1;
          if (has_patch_neighbour(p, q, axis, a, b)) continue;
          // Which of the two nodes to move, and where: the most common third label beside it.
          std::int32_t best_label = kAir;
          int best_count = 0;
          std::size_t best_node = i;
          for (const auto& [node, c] : {std::make_pair(i, p), std::make_pair(j, q)}) {
            std::map<std::int32_t, int> count;
            for (int k = 0; k < 3; ++k) {
              for (const Index step : {Index{-1}, Index{1}}) {
                std::array<Index, 3> r = c;
                r[k] += step;
                if (!inside(r)) continue;
                const std::int32_t l = label[node_at(r)];
                if (l != kAir && l != a && l != b) ++count[l];
              }
            }
            for (const auto& [l, k] : count) {
              if (k > best_count) best_count = k, best_label = l, best_node = node;
            }
          }
          if (best_label != kAir) moves.emplace_back(best_node, best_label);
        }
      }
    }
  }
  for (const auto& [node, to] : moves) label[node] = to;
  return moves.size();
}

// ---- Small-region merging ----------------------------------------------------------------

struct SharedFaces {
  std::int32_t region;
  std::int64_t faces;
};

/// Grid faces shared by region pairs of which at least one is small, per region.
std::vector<std::vector<SharedFaces>> shared_faces(const Grid& grid,
                                                   const std::vector<std::int32_t>& label,
                                                   const std::vector<char>& small) {
  std::vector<std::uint64_t> pairs;
  const auto add = [&](std::int32_t a, std::int32_t b) {
    if (a == b || a < 0 || b < 0 || !(small[a] || small[b])) return;
    if (a > b) std::swap(a, b);
    pairs.push_back(static_cast<std::uint64_t>(a) << 32 | static_cast<std::uint32_t>(b));
  };
  const Index stride_x = grid.nz, stride_y = grid.nz * grid.nx;
  std::size_t i = 0;
  for (Index iy = 0; iy < grid.ny; ++iy) {
    for (Index ix = 0; ix < grid.nx; ++ix) {
      for (Index iz = 0; iz < grid.nz; ++iz, ++i) {
        const std::int32_t a = label[i];
        if (iz > 0) add(a, label[i - 1]);
        if (ix > 0) add(a, label[i - stride_x]);
        if (iy > 0) add(a, label[i - stride_y]);
      }
    }
  }
  std::sort(pairs.begin(), pairs.end());

  std::vector<std::vector<SharedFaces>> adjacency(small.size());
  for (std::size_t begin = 0; begin < pairs.size();) {
    std::size_t end = begin;
    while (end < pairs.size() && pairs[end] == pairs[begin]) ++end;
    const auto a = static_cast<std::int32_t>(pairs[begin] >> 32);
    const auto b = static_cast<std::int32_t>(pairs[begin] & 0xffffffffu);
    const auto faces = static_cast<std::int64_t>(end - begin);
    adjacency[a].push_back({b, faces});
    adjacency[b].push_back({a, faces});
    begin = end;
  }
  return adjacency;
}

/// A region merged for its size, with its smallest node index, which finds its final region
/// once the ids are renumbered.
struct MergedRegion {
  SmallRegionMerge merge;
  std::size_t first_node = 0;
};

/// Merges regions below `min_volume` into the neighbour they share most grid faces with
/// (ties: lowest id), smallest (then lowest id) first, until none is left that has a
/// neighbour. Region ids stay canonical: a merged region takes the lower of the two ids, which
/// is the one holding its smallest node index. Returns the regions merged away.
std::vector<MergedRegion> merge_small_regions(const Grid& grid, std::int32_t region_count,
                                              double min_volume, std::vector<std::int32_t>& label) {
  std::vector<double> volume(static_cast<std::size_t>(region_count), 0.0);
  for_each_node_volume(grid, [&](std::size_t i, double node_volume) {
    if (label[i] != kAir) volume[label[i]] += node_volume;
  });
  const std::vector<double> own_volume = volume;
  std::vector<char> small(volume.size());
  using Entry = std::pair<double, std::int32_t>;
  std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> queue;
  for (std::int32_t r = 0; r < region_count; ++r) {
    small[r] = volume[r] < min_volume;
    if (small[r]) queue.push({volume[r], r});
  }
  if (queue.empty()) return {};

  std::vector<std::vector<SharedFaces>> adjacency = shared_faces(grid, label, small);
  std::vector<std::int32_t> merged_into(volume.size());
  for (std::int32_t r = 0; r < region_count; ++r) merged_into[r] = r;

  while (!queue.empty()) {
    const auto [queued_volume, r] = queue.top();
    queue.pop();
    if (merged_into[r] != r || queued_volume != volume[r]) continue;  // stale entry

    // Neighbour lists name regions as they were when recorded: resolve, drop r, add up.
    std::vector<SharedFaces>& neighbours = adjacency[r];
    for (SharedFaces& n : neighbours) n.region = find_root(merged_into, n.region);
    std::sort(neighbours.begin(), neighbours.end(),
              [](const SharedFaces& a, const SharedFaces& b) { return a.region < b.region; });
    std::size_t kept = 0;
    for (const SharedFaces& n : neighbours) {
      if (n.region == r) continue;
      if (kept > 0 && neighbours[kept - 1].region == n.region) {
        neighbours[kept - 1].faces += n.faces;
      } else {
        neighbours[kept++] = n;
      }
    }
    neighbours.resize(kept);
    if (neighbours.empty()) continue;  // only air around: keep it

    const SharedFaces* host = &neighbours.front();
    for (const SharedFaces& n : neighbours) {
      if (n.faces > host->faces) host = &n;
    }
    const std::int32_t keep = std::min(r, host->region);
    const std::int32_t gone = std::max(r, host->region);
    merged_into[gone] = keep;
    volume[keep] += volume[gone];
    std::vector<SharedFaces>& into = adjacency[keep];
    std::vector<SharedFaces>& from = adjacency[gone];
    into.insert(into.end(), from.begin(), from.end());
    std::vector<SharedFaces>().swap(from);
    if (volume[keep] < min_volume) queue.push({volume[keep], keep});
  }

  // A region small at the start is merged away when it now lies with one that was not, or
  // with a larger small one (the ids say nothing: a merge keeps the lower).
  std::vector<char> with_large(volume.size(), 0);
  std::vector<std::int32_t> largest_small(volume.size(), -1);  // per root
  for (std::int32_t r = 0; r < region_count; ++r) {
    const std::int32_t root = find_root(merged_into, r);
    if (!small[r]) {
      with_large[root] = 1;
    } else if (largest_small[root] < 0 || own_volume[r] > own_volume[largest_small[root]]) {
      largest_small[root] = r;
    }
  }
  const auto merged_away = [&](std::int32_t r) {
    const std::int32_t root = find_root(merged_into, r);
    return small[r] && (with_large[root] || largest_small[root] != r);
  };
  // Each such region as it was.
  std::vector<MergedRegion> merged;
  std::vector<std::int32_t> entry(volume.size(), -1);  // region -> index in merged
  for (std::size_t i = 0; i < label.size(); ++i) {
    const std::int32_t l = label[i];
    if (l == kAir || !merged_away(l)) continue;
    const std::array<std::int64_t, 3> node = grid.node_of(i);
    if (entry[l] < 0) {
      entry[l] = static_cast<std::int32_t>(merged.size());
      merged.push_back({{0, own_volume[l], 0, 0, 0, node, node}, i});
    }
    SmallRegionMerge& m = merged[entry[l]].merge;
    ++m.nodes;
    for (int k = 0; k < 3; ++k) {
      m.first_node[k] = std::min(m.first_node[k], node[k]);
      m.last_node[k] = std::max(m.last_node[k], node[k]);
    }
    if (grid.velocity[i] > 0) {  // air nodes of a region carry none (see Region)
      if (!(m.v_min > 0)) m.v_min = m.v_max = grid.velocity[i];
      m.v_min = std::min(m.v_min, grid.velocity[i]);
      m.v_max = std::max(m.v_max, grid.velocity[i]);
    }
  }
  for (std::int32_t& l : label) {
    if (l != kAir) l = find_root(merged_into, l);
  }
  return merged;
}

// ---- Manifold cleaning -------------------------------------------------------------------

// Cell corner k sits at offset (k >> 1 & 1, k >> 2 & 1, k & 1) in (x, y, z), so the corner
// order is the grid index order. Two corners are 6-neighbours when their numbers differ in one
// bit; sets of corners are 8-bit masks.

/// Corners reached from `corners` by one step along any axis.
std::uint8_t corner_neighbours(unsigned corners) {
  const unsigned along_z = (corners & 0x55u) << 1 | (corners & 0xaau) >> 1;
  const unsigned along_x = (corners & 0x33u) << 2 | (corners & 0xccu) >> 2;
  const unsigned along_y = (corners & 0x0fu) << 4 | (corners & 0xf0u) >> 4;
  return static_cast<std::uint8_t>(along_z | along_x | along_y);
}

/// The 6-connected component of `within` that holds the corners `seed`.
std::uint8_t grow_component(std::uint8_t seed, std::uint8_t within) {
  std::uint8_t component = seed;
  for (;;) {
    const auto grown =
        static_cast<std::uint8_t>((component | corner_neighbours(component)) & within);
    if (grown == component) return component;
    component = grown;
  }
}

std::uint8_t lowest_corner(std::uint8_t corners) {
  return static_cast<std::uint8_t>(corners & -corners);
}

/// The 6-connected components of `corners`, in the order of their lowest corner.
int corner_components(std::uint8_t corners, std::array<std::uint8_t, 8>& component) {
  int count = 0;
  while (corners != 0) {
    component[count] = grow_component(lowest_corner(corners), corners);
    corners = static_cast<std::uint8_t>(corners & ~component[count]);
    ++count;
  }
  return count;
}

/// For every corner set: is it empty or 6-connected within the cell.
std::array<bool, 256> connected_corner_sets() {
  std::array<bool, 256> connected{};
  for (unsigned corners = 0; corners < 256; ++corners) {
    const auto set = static_cast<std::uint8_t>(corners);
    connected[corners] = set == 0 || grow_component(lowest_corner(set), set) == set;
  }
  return connected;
}

/// Index of the largest component (the first of the largest: the one with the lowest corner).
int largest_component(const std::array<std::uint8_t, 8>& component, int count) {
  int largest = 0;
  for (int c = 1; c < count; ++c) {
    if (__builtin_popcount(component[c]) > __builtin_popcount(component[largest])) largest = c;
  }
  return largest;
}

/// Relabels nodes until every 2x2x2 cell of the padded grid is manifold (see make_manifold).
///
/// Only the cell condition is checked: a face with a label L on one diagonal only makes L or
/// its complement disconnected in both cells sharing the face (L's two corners can only join
/// through the opposite face's corresponding corners, which then separate the two non-L
/// corners), so fixing cells fixes faces too.
///
/// The majority rules (join_label, join_others) fix a cell locally but can undo each other
/// across neighbouring cells, toggling a node forever. So each node may be relabelled by them
/// only kMajorityRelabelsPerNode times; a violation whose majority fix would exceed that is
/// fixed by raising instead: the fewest corners are given one label of higher priority, where
/// the priority is a fixed order of the labels (larger initial node count first). Every fix
/// either spends budget or raises the priority of the nodes it changes, so cleaning ends.
class ManifoldCleaner {
 public:
  ManifoldCleaner(const Grid& grid, std::vector<std::int32_t>& label)
      : nx_(grid.nx),
        ny_(grid.ny),
        nz_(grid.nz),
        stride_x_(grid.nz),
        stride_y_(grid.nz * grid.nx),
        label_(label),
        connected_(connected_corner_sets()),
        majority_relabels_(label.size(), 0) {
    std::int32_t max_label = kAir;
    for (const std::int32_t l : label) max_label = std::max(max_label, l);
    node_count_of_label_.assign(static_cast<std::size_t>(max_label) + 2, 0);
    for (const std::int32_t l : label) ++node_count_of_label_[l + 1];
  }

  std::size_t run() {
    sweep_all_cells();
    for (int sweep = 1; !changes_.empty(); ++sweep) {
      if (sweep == kMaxManifoldSweeps) {
        std::ostringstream msg;
        msg << "manifold cleaning of the region labels did not converge in " << kMaxManifoldSweeps
            << " sweeps (" << changes_.size() << " nodes still changing)";
        throw MeshingError(msg.str());
      }
      const std::vector<Index> cells = cells_touching_changes();
      history_.insert(history_.end(), changes_.begin(), changes_.end());
      changes_.clear();
      for (const Index cell : cells) {
        const Index cz = cell % (nz_ + 1) - 1;
        const Index cx = cell / (nz_ + 1) % (nx_ + 1) - 1;
        const Index cy = cell / ((nz_ + 1) * (nx_ + 1)) - 1;
        clean_cell(cx, cy, cz);
      }
    }
    return relabelled_node_count();
  }

 private:
  struct Change {
    Index node;
    std::int32_t before;
  };

  /// Labels and node indices of a cell's corners; padding corners have node -1.
  struct Cell {
    std::array<std::int32_t, 8> label;
    std::array<Index, 8> node;
  };

  /// The first label (ascending) whose corners or whose other corners are split in a cell.
  struct Violation {
    enum Kind { kNone, kLabelSplit, kOthersSplit } kind = kNone;
    std::int32_t label = 0;
    std::uint8_t own = 0;  // the label's corners
  };

  void sweep_all_cells() {
    for (Index cy = -1; cy < ny_; ++cy) {
      for (Index cx = -1; cx < nx_; ++cx) {
        const bool interior_column = cy >= 0 && cy < ny_ - 1 && cx >= 0 && cx < nx_ - 1;
        for (Index cz = -1; cz < nz_; ++cz) {
          if (interior_column && cz >= 0 && cz < nz_ - 1 &&
              is_uniform(cz + stride_x_ * cx + stride_y_ * cy)) {
            continue;
          }
          clean_cell(cx, cy, cz);
        }
      }
    }
  }

  /// All corners of the interior cell with lowest corner `base` carry one label.
  bool is_uniform(Index base) const {
    const std::int32_t* p = label_.data() + base;
    const std::int32_t l = p[0];
    const Index sx = stride_x_, sy = stride_y_;
    return p[1] == l && p[sx] == l && p[sx + 1] == l && p[sy] == l && p[sy + 1] == l &&
           p[sy + sx] == l && p[sy + sx + 1] == l;
  }

  Cell gather(Index cx, Index cy, Index cz) const {
    Cell cell;
    for (int k = 0; k < 8; ++k) {
      const Index x = cx + (k >> 1 & 1), y = cy + (k >> 2 & 1), z = cz + (k & 1);
      if (x < 0 || y < 0 || z < 0 || x >= nx_ || y >= ny_ || z >= nz_) {
        cell.node[k] = -1;
        cell.label[k] = kOutside;
      } else {
        cell.node[k] = z + stride_x_ * x + stride_y_ * y;
        cell.label[k] = label_[cell.node[k]];
      }
    }
    return cell;
  }

  void clean_cell(Index cx, Index cy, Index cz) {
    while (fix_first_violation(gather(cx, cy, cz))) {
    }
  }

  Violation first_violation(const std::array<std::int32_t, 8>& label) const {
    std::array<std::int32_t, 8> present = label;
    std::sort(present.begin(), present.end());
    const auto end = std::unique(present.begin(), present.end());
    for (auto l = present.begin(); l != end; ++l) {
      if (*l == kOutside) continue;
      std::uint8_t own = 0;
      for (int k = 0; k < 8; ++k) {
        if (label[k] == *l) own |= static_cast<std::uint8_t>(1u << k);
      }
      if (!connected_[own]) return {Violation::kLabelSplit, *l, own};
      if (!connected_[static_cast<std::uint8_t>(~own)]) return {Violation::kOthersSplit, *l, own};
    }
    return {};
  }

  /// Fixes the first violation of the cell and returns true, or returns false when the cell is
  /// manifold.
  bool fix_first_violation(const Cell& cell) {
    const Violation violation = first_violation(cell.label);
    if (violation.kind == Violation::kNone) return false;
    std::array<std::int32_t, 8> fixed = cell.label;
    if (violation.kind == Violation::kLabelSplit) {
      join_label(cell, violation.own, violation.label, fixed);
    } else {
      join_others(cell, violation.own, violation.label, fixed);
    }
    const bool majority_fix = within_budget(cell, fixed);
    if (!majority_fix) fixed = raising_fix(cell);
    for (int k = 0; k < 8; ++k) {
      if (fixed[k] == cell.label[k]) continue;
      changes_.push_back({cell.node[k], cell.label[k]});
      label_[cell.node[k]] = fixed[k];
      if (majority_fix) ++majority_relabels_[cell.node[k]];
    }
    return true;
  }

  /// `label` is split within the cell: keeps its largest piece (ties: the one with the lowest
  /// node index) and gives each other piece the label most frequent among its 6-neighbours.
  void join_label(const Cell& cell, std::uint8_t own, std::int32_t label,
                  std::array<std::int32_t, 8>& fixed) const {
    std::array<std::uint8_t, 8> component;
    const int count = corner_components(own, component);
    const int keep = largest_component(component, count);
    for (int c = 0; c < count; ++c) {
      if (c == keep) continue;
      const std::int32_t target = majority_neighbour_label(cell, component[c], label);
      for (int k = 0; k < 8; ++k) {
        if (component[c] >> k & 1) fixed[k] = target;
      }
    }
  }

  /// The corners other than `label` are split within the cell: keeps the piece touching the
  /// padding, else the largest (ties: the one with the lowest node index), and gives the other
  /// pieces `label`. Padding corners are always one piece (the padding is a box shell).
  void join_others(const Cell& cell, std::uint8_t own, std::int32_t label,
                   std::array<std::int32_t, 8>& fixed) const {
    std::array<std::uint8_t, 8> component;
    const int count = corner_components(static_cast<std::uint8_t>(~own), component);
    int keep = largest_component(component, count);
    for (int c = 0; c < count; ++c) {
      for (int k = 0; k < 8; ++k) {
        if ((component[c] >> k & 1) && cell.label[k] == kOutside) keep = c;
      }
    }
    for (int c = 0; c < count; ++c) {
      if (c == keep) continue;
      for (int k = 0; k < 8; ++k) {
        if (component[c] >> k & 1) fixed[k] = label;
      }
    }
  }

  /// Most frequent label other than `label` among the grid 6-neighbours of the corners
  /// (ties: the smallest label). A piece split off within the cell always has a neighbour in
  /// the cell that is inside the grid and not `label`, so there is a candidate.
  std::int32_t majority_neighbour_label(const Cell& cell, std::uint8_t corners,
                                        std::int32_t label) const {
    std::array<std::pair<std::int32_t, int>, 48> tally;
    int distinct = 0;
    const auto count = [&](std::int32_t l) {
      if (l == label) return;
      for (int t = 0; t < distinct; ++t) {
        if (tally[t].first == l) {
          ++tally[t].second;
          return;
        }
      }
      tally[distinct++] = {l, 1};
    };
    for (int k = 0; k < 8; ++k) {
      if (!(corners >> k & 1)) continue;
      const Index node = cell.node[k];
      const Index z = node % nz_, x = node / nz_ % nx_, y = node / stride_y_;
      if (z > 0) count(label_[node - 1]);
      if (z < nz_ - 1) count(label_[node + 1]);
      if (x > 0) count(label_[node - stride_x_]);
      if (x < nx_ - 1) count(label_[node + stride_x_]);
      if (y > 0) count(label_[node - stride_y_]);
      if (y < ny_ - 1) count(label_[node + stride_y_]);
    }
    std::pair<std::int32_t, int> best = tally[0];
    for (int t = 1; t < distinct; ++t) {
      if (tally[t].second > best.second ||
          (tally[t].second == best.second && tally[t].first < best.first)) {
        best = tally[t];
      }
    }
    return best.first;
  }

  bool within_budget(const Cell& cell, const std::array<std::int32_t, 8>& fixed) const {
    for (int k = 0; k < 8; ++k) {
      if (fixed[k] != cell.label[k] &&
          majority_relabels_[cell.node[k]] >= kMajorityRelabelsPerNode) {
        return false;
      }
    }
    return true;
  }

  bool outranks(std::int32_t a, std::int32_t b) const {
    const std::int64_t count_a = node_count_of_label_[a + 1], count_b = node_count_of_label_[b + 1];
    return count_a != count_b ? count_a > count_b : a > b;
  }

  /// The cell with the fewest corners raised to one label of higher priority that makes it
  /// manifold (ties: the higher target, then the lower corners). Raising every corner to the
  /// highest label present always works, so there is one.
  std::array<std::int32_t, 8> raising_fix(const Cell& cell) const {
    // The labels present, highest priority first (insertion sort of at most 8).
    std::array<std::int32_t, 8> targets;
    int target_count = 0;
    for (const std::int32_t l : cell.label) {
      if (l == kOutside) continue;
      if (std::find(targets.begin(), targets.begin() + target_count, l) !=
          targets.begin() + target_count) {
        continue;
      }
      int at = target_count++;
      for (; at > 0 && outranks(l, targets[at - 1]); --at) targets[at] = targets[at - 1];
      targets[at] = l;
    }
    for (int size = 1; size <= 8; ++size) {
      for (int t = 0; t < target_count; ++t) {
        unsigned raisable = 0;
        for (int k = 0; k < 8; ++k) {
          if (cell.label[k] != kOutside && outranks(targets[t], cell.label[k])) raisable |= 1u << k;
        }
        for (unsigned corners = 1; corners < 256; ++corners) {
          if ((corners & ~raisable) != 0 || __builtin_popcount(corners) != size) continue;
          std::array<std::int32_t, 8> raised = cell.label;
          for (int k = 0; k < 8; ++k) {
            if (corners >> k & 1) raised[k] = targets[t];
          }
          if (first_violation(raised).kind == Violation::kNone) return raised;
        }
      }
    }
    throw std::logic_error("no raising fix for a non-manifold cell");  // unreachable, see above
  }

  /// Cells (as indices into the padded cell grid, in sweep order) having a changed node as a
  /// corner.
  std::vector<Index> cells_touching_changes() const {
    std::vector<Index> cells;
    cells.reserve(changes_.size() * 8);
    for (const Change& change : changes_) {
      const Index z = change.node % nz_, x = change.node / nz_ % nx_, y = change.node / stride_y_;
      // Cell (cx, cy, cz) is stored at (cz + 1) + (nz + 1) * ((cx + 1) + (nx + 1) * (cy + 1)).
      for (Index cy = y; cy <= y + 1; ++cy) {
        for (Index cx = x; cx <= x + 1; ++cx) {
          for (Index cz = z; cz <= z + 1; ++cz) {
            cells.push_back(cz + (nz_ + 1) * (cx + (nx_ + 1) * cy));
          }
        }
      }
    }
    std::sort(cells.begin(), cells.end());
    cells.erase(std::unique(cells.begin(), cells.end()), cells.end());
    return cells;
  }

  /// Nodes whose final label differs from the one they had before cleaning.
  std::size_t relabelled_node_count() {
    history_.insert(history_.end(), changes_.begin(), changes_.end());
    std::stable_sort(history_.begin(), history_.end(),
                     [](const Change& a, const Change& b) { return a.node < b.node; });
    std::size_t count = 0;
    for (std::size_t i = 0; i < history_.size(); ++i) {
      const bool first_change = i == 0 || history_[i - 1].node != history_[i].node;
      if (first_change && label_[history_[i].node] != history_[i].before) ++count;
    }
    return count;
  }

  const Index nx_, ny_, nz_, stride_x_, stride_y_;
  std::vector<std::int32_t>& label_;
  const std::array<bool, 256> connected_;
  std::vector<std::uint8_t> majority_relabels_;    // per node
  std::vector<std::int64_t> node_count_of_label_;  // at the start, indexed by label + 1
  std::vector<Change> changes_;                    // during the current sweep, in order
  std::vector<Change> history_;                    // earlier sweeps
};

/// Throws InputError "OPTION must be WHAT (got VALUE)" unless `ok`.
void require(bool ok, const char* option, const char* what, double value) {
  if (ok) return;
  std::ostringstream msg;
  msg << option << " must be " << what << " (got " << value << ")";
  throw InputError(msg.str());
}

}  // namespace

Segmentation segment(const Grid& grid, const SegmentationOptions& options) {
  check_grid(grid);
  require(options.jump > 0 && std::isfinite(options.jump), "--jump", "a finite relative jump > 0",
          options.jump);
  require(options.sharp_jump >= 0 && std::isfinite(options.sharp_jump), "--sharp-jump",
          "a finite relative jump >= 0", options.sharp_jump);
  require(options.sharpness >= 1 && std::isfinite(options.sharpness), "--sharpness",
          "a finite ratio >= 1", options.sharpness);
  require(std::isfinite(options.min_thickness), "--min-thickness", "a finite length",
          options.min_thickness);
  require(std::isfinite(options.min_face_thickness), "--min-face-thickness", "a finite length",
          options.min_face_thickness);
  require(options.min_region_volume >= 0 && std::isfinite(options.min_region_volume),
          "--min-region", "finite and >= 0", options.min_region_volume);
  if (grid.node_count() > static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max())) {
    std::ostringstream msg;
    msg << "velocity grid has " << grid.node_count()
        << " nodes; segmentation handles at most 2^31 - 1";
    throw InputError(msg.str());
  }

  Segmentation result;
  const std::int32_t region_count = label_components(grid, options, result.label);
  if (region_count == 0) {
    throw InputError("velocity grid holds no velocity node (every value is <= 0 or NaN)");
  }
  std::vector<std::pair<std::size_t, std::int32_t>> moved;
  std::vector<std::int32_t> after_thin;
  if (options.min_thickness != 0 || options.min_face_thickness != 0) {
    moved = remove_thin_parts(grid, options.min_thickness, options.min_face_thickness,
                              options.threads, result.label);
    if (!moved.empty()) after_thin = result.label;
  }
  std::vector<MergedRegion> merged;
  if (options.min_region_volume > 0)
    merged = merge_small_regions(grid, region_count, options.min_region_volume, result.label);
  // Until none is left; a few passes in practice, bounded in case moves ever cycle.
  for (int pass = 0; pass < 8; ++pass) {
    if (remove_point_contacts(grid, result.label) == 0) break;
  }
  make_manifold(grid, result.label);
  result.regions = recompute_regions(grid, result.label);
  for (MergedRegion& m : merged) {
    m.merge.into = result.label[m.first_node];
    if (m.merge.into != kAir) result.small_merges.push_back(m.merge);
  }
  if (!moved.empty()) result.thin_transfers = thin_transfers(grid, moved, after_thin, result.label);
  return result;
}

std::size_t make_manifold(const Grid& grid, std::vector<std::int32_t>& label) {
  check_labels(grid, label);
  check_label_range(label);
  return ManifoldCleaner(grid, label).run();
}

std::vector<Region> recompute_regions(const Grid& grid, std::vector<std::int32_t>& label) {
  check_grid(grid);
  check_labels(grid, label);
  check_label_range(label);
  const std::int32_t max_label = *std::max_element(label.begin(), label.end());

  // Canonical ids: in order of first appearance in node index order.
  constexpr std::int32_t kUnseen = -2;
  std::vector<std::int32_t> canonical(static_cast<std::size_t>(max_label + 1), kUnseen);
  std::int32_t region_count = 0;
  for (std::int32_t& l : label) {
    if (l == kAir) continue;
    if (canonical[l] == kUnseen) canonical[l] = region_count++;
    l = canonical[l];
  }

  std::vector<Region> regions(static_cast<std::size_t>(region_count));
  std::vector<std::int64_t> velocity_nodes(regions.size(), 0);
  for (std::int32_t r = 0; r < region_count; ++r) {
    regions[r].id = r;
    regions[r].v_min = regions[r].vs_min = regions[r].rho_min =
        std::numeric_limits<float>::infinity();
    regions[r].v_max = regions[r].vs_max = regions[r].rho_max =
        -std::numeric_limits<float>::infinity();
  }
  for_each_node_volume(grid, [&](std::size_t i, double node_volume) {
    if (label[i] == kAir) return;
    Region& region = regions[label[i]];
    ++region.node_count;
    region.volume += node_volume;
    // Air relabelled into a region (manifold cleaning) has no velocity to contribute.
    const float v = grid.velocity[i];
    if (Grid::is_air(v)) return;
    ++velocity_nodes[label[i]];
    region.v_min = std::min(region.v_min, v);
    region.v_max = std::max(region.v_max, v);
    region.v_mean += v;
    if (!grid.vs.empty()) {
      region.vs_min = std::min(region.vs_min, grid.vs[i]);
      region.vs_max = std::max(region.vs_max, grid.vs[i]);
    }
    if (!grid.rho.empty()) {
      region.rho_min = std::min(region.rho_min, grid.rho[i]);
      region.rho_max = std::max(region.rho_max, grid.rho[i]);
    }
  });
  if (!grid.material.empty()) {
    std::map<std::pair<std::int32_t, std::int32_t>, std::int64_t> count;  // (region, material)
    for (std::size_t i = 0; i < label.size(); ++i) {
      if (label[i] != kAir) ++count[{label[i], grid.material[i]}];
    }
    std::vector<std::int64_t> best(regions.size(), 0);
    for (const auto& [key, c] : count) {
      if (c > best[key.first]) best[key.first] = c, regions[key.first].material = key.second;
    }
  }
  for (std::int32_t r = 0; r < region_count; ++r) {
    Region& region = regions[r];
    if (velocity_nodes[r] == 0 || grid.vs.empty()) region.vs_min = region.vs_max = 0;
    if (velocity_nodes[r] == 0 || grid.rho.empty()) region.rho_min = region.rho_max = 0;
    if (velocity_nodes[r] == 0) {
      region.v_min = region.v_max = 0;
    } else {
      region.v_mean /= static_cast<double>(velocity_nodes[r]);
    }
  }
  return regions;
}

}  // namespace seistet::interfaces
