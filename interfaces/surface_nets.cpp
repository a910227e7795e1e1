// SPDX-License-Identifier: AGPL-3.0-or-later
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <map>
#include <numeric>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include "core/errors.h"
#include "core/parallel.h"
#include "core/vec3.h"
#include "interfaces/interface_complex.h"

namespace seistet::interfaces {
namespace {

constexpr std::uint32_t kNoVertex = 0xffffffffu;

/// Labels of the grid padded by one layer of box-face labels. Coordinates run from -1 to n.
class PaddedLabels {
 public:
  PaddedLabels(const Grid& grid, const std::vector<std::int32_t>& label)
      : grid_(grid), label_(label) {}

  std::int32_t at(std::int64_t ix, std::int64_t iy, std::int64_t iz) const {
    if (ix < 0) return kBoxXMin;
    if (ix >= grid_.nx) return kBoxXMax;
    if (iy < 0) return kBoxYMin;
    if (iy >= grid_.ny) return kBoxYMax;
    if (iz < 0) return kBoxZMin;
    if (iz >= grid_.nz) return kBoxZMax;
    return label_[grid_.index(ix, iy, iz)];
  }

 private:
  const Grid& grid_;
  const std::vector<std::int32_t>& label_;
};

bool is_box_label(std::int32_t l) { return l <= kBoxXMin; }

/// Surfaces are built between two labels unless both are outside the domain.
bool makes_surface(std::int32_t a, std::int32_t b) {
  return a != b && !(is_outside(a) && is_outside(b));
}

/// Where the label change along a node edge lies, as a fraction from the first node: on the
/// domain node for a box face (the domain is the node box), midway otherwise.
double crossing_fraction(std::int32_t a, std::int32_t b) {
  if (is_box_label(a)) return 1.0;
  if (is_box_label(b)) return 0.0;
  return 0.5;
}

/// Runs slab(iy) for iy = -1 .. ny-1 (a cell or node layer at y = iy) on `threads` threads and
/// returns the results in iy order, so the outcome does not depend on the thread count.
template <typename Slab>
auto by_y_slab(std::int64_t ny, int threads, Slab slab) {
  std::vector<decltype(slab(std::int64_t{0}))> results(static_cast<std::size_t>(ny + 1));
  std::vector<std::size_t> order(results.size());
  std::iota(order.begin(), order.end(), 0);
  run_parallel(order, threads,
               [&](std::size_t k) { results[k] = slab(static_cast<std::int64_t>(k) - 1); });
  return results;
}

/// Four dual vertices around a node edge, counter-clockwise about the normal from `below` into
/// `above`.
using Quad = std::array<std::uint32_t, 4>;

/// Appends the two triangles of `quad`, split along its diagonal 0-2 or 1-3.
void append_split(const Quad& quad, bool along_02, std::vector<std::uint32_t>& corners) {
  if (along_02) {
    corners.insert(corners.end(), {quad[0], quad[1], quad[2], quad[0], quad[2], quad[3]});
  } else {
    corners.insert(corners.end(), {quad[0], quad[1], quad[3], quad[1], quad[2], quad[3]});
  }
}

/// Splits every quad again, now that its vertices are smoothed, along the diagonal whose two
/// triangles have the larger smallest angle, unless only the other split leaves them unfolded.
/// Where smoothing straightens a curve, three of a quad's vertices end nearly in line, and the
/// split chosen before (the shorter diagonal) can make them a triangle of a fraction of a degree
/// that every later stage has to keep where it falls back to the fine surface.
void split_quads_by_angle(const std::vector<Quad>& quads, SurfaceComplex& out) {
  const auto& p = out.points;
  auto folded = [&](std::uint32_t a, std::uint32_t b, std::uint32_t c, std::uint32_t d) {
    // Triangles (a, b, c) and (a, c, d) facing opposite ways.
    const Vec3 n1 = cross(sub(&p[3 * b], &p[3 * a]), sub(&p[3 * c], &p[3 * a]));
    const Vec3 n2 = cross(sub(&p[3 * c], &p[3 * a]), sub(&p[3 * d], &p[3 * a]));
    return !(dot(n1, n2) > 0);
  };
  out.triangles.clear();
  out.triangles.reserve(6 * quads.size());
  for (const Quad& q : quads) {
    const bool folded_02 = folded(q[0], q[1], q[2], q[3]);
    const bool folded_13 = folded(q[1], q[2], q[3], q[0]);
    const auto cos_of = [&](std::uint32_t a, std::uint32_t b, std::uint32_t c) {
      return smallest_angle_cos(&p[3 * a], &p[3 * b], &p[3 * c]);
    };
    const double cos_02 = std::max(cos_of(q[0], q[1], q[2]), cos_of(q[0], q[2], q[3]));
    const double cos_13 = std::max(cos_of(q[0], q[1], q[3]), cos_of(q[1], q[2], q[3]));
    const bool along_02 = folded_02 != folded_13 ? folded_13 : cos_02 <= cos_13;
    append_split(q, along_02, out.triangles);
  }
}

/// Smoothing within the cells can fold triangles across each other where sheets meet at a
/// feature curve. With every vertex at the centre of its (box-clipped) cell the complex is a set
/// of faces of a rectilinear grid, which cannot cross; so a vertex of a crossing triangle goes
/// back to its unsmoothed place, then to its cell's centre, then its neighbours follow, until
/// nothing crosses. Only triangles within two rings of a feature curve are checked: elsewhere
/// one sheet runs alone between its cells' bounds, and the sized check after remeshing is the
/// safety net.
void untangle(SurfaceComplex& out, const std::vector<double>& unsmoothed,
              const std::vector<std::array<std::int64_t, 3>>& vertex_cell,
              const std::array<double, 3>& spacing, const std::array<double, 3>& extent,
              const std::vector<std::uint8_t>& feature_degree) {
  const std::size_t nv = out.vertex_count(), nt = out.triangle_count();
  std::vector<std::uint8_t> near(nv, 0);
  for (std::size_t v = 0; v < nv; ++v) near[v] = feature_degree[v] > 0;
  auto grow = [&](std::vector<std::uint8_t>& marked) {
    std::vector<std::uint8_t> grown = marked;
    for (std::size_t t = 0; t < nt; ++t) {
      const std::uint32_t* c = &out.triangles[3 * t];
      if (marked[c[0]] || marked[c[1]] || marked[c[2]]) grown[c[0]] = grown[c[1]] = grown[c[2]] = 1;
    }
    marked.swap(grown);
  };
  grow(near);
  std::vector<std::uint32_t> candidates;
  for (std::uint32_t t = 0; t < nt; ++t) {
    const std::uint32_t* c = &out.triangles[3 * t];
    if (near[c[0]] || near[c[1]] || near[c[2]]) candidates.push_back(t);
  }
  std::vector<std::uint8_t> stage(nv, 0);  // 0 smoothed, 1 unsmoothed, 2 cell centre
  auto retreat = [&](std::uint32_t v) {
    if (stage[v] == 2) return false;
    ++stage[v];
    for (int k = 0; k < 3; ++k) {
      const double lo = std::max(0.0, vertex_cell[v][k] * spacing[k]);
      const double hi = std::min(extent[k], (vertex_cell[v][k] + 1) * spacing[k]);
      out.points[3 * v + k] = stage[v] == 1 ? unsmoothed[3 * v + k] : 0.5 * (lo + hi);
    }
    return true;
  };
  constexpr int kMaxPasses = 32;
  for (int pass = 0; pass < kMaxPasses; ++pass) {
    const auto crossings = find_self_intersections(out, std::size_t{1} << 20, &candidates);
    if (crossings.empty()) return;
    std::vector<std::uint8_t> stuck(nv, 0);
    bool moved = false;
    for (const auto& x : crossings) {
      for (const std::uint32_t t : {x.first, x.second}) {
        for (int k = 0; k < 3; ++k) {
          const std::uint32_t v = out.triangles[3 * t + k];
          if (retreat(v)) {
            moved = true;
          } else {
            stuck[v] = 1;
          }
        }
      }
    }
    if (!moved) {  // all at their centres: the ring around them retreats
      grow(stuck);
      for (std::uint32_t v = 0; v < nv; ++v) {
        if (stuck[v]) moved = retreat(v) || moved;
      }
      if (!moved) return;  // the whole neighbourhood is on the grid: nothing is left to undo
    }
  }
}

}  // namespace

SurfaceComplex extract_fine_complex(const Grid& grid, const std::vector<std::int32_t>& label,
                                    const SurfaceNetsOptions& options) {
  const PaddedLabels labels(grid, label);
  // Cells are named by their lowest corner, -1 .. n-1 per axis.
  const std::int64_t cx = grid.nx + 1, cz = grid.nz + 1;
  const std::array<double, 3> spacing{grid.dx, grid.dy, grid.dz};
  const std::array<double, 3> extent = grid.extent();
  // Corner c of a cell is node (ix + (c & 1), iy + (c >> 1 & 1), iz + (c >> 2 & 1)).
  const std::int64_t stride_x = grid.nz, stride_y = grid.nz * grid.nx;
  const std::array<std::int64_t, 8> corner_offset{
      0, stride_x,     stride_y,     stride_x + stride_y,
      1, 1 + stride_x, 1 + stride_y, 1 + stride_x + stride_y};
  auto cell_corners = [&](std::int64_t ix, std::int64_t iy, std::int64_t iz,
                          std::array<std::int32_t, 8>& corner) {
    if (ix >= 0 && iy >= 0 && iz >= 0 && ix + 1 < grid.nx && iy + 1 < grid.ny &&
        iz + 1 < grid.nz) {  // all corners inside: no padding
      const std::int32_t* base = label.data() + grid.index(ix, iy, iz);
      for (int c = 0; c < 8; ++c) corner[c] = base[corner_offset[c]];
    } else {
      for (int c = 0; c < 8; ++c) {
        corner[c] = labels.at(ix + (c & 1), iy + ((c >> 1) & 1), iz + ((c >> 2) & 1));
      }
    }
  };

  // Pass 1: a vertex in every cell with a surface-making label pair on one of its edges, placed at
  // the mean of those crossings.
  struct CellVertex {
    std::array<std::int64_t, 3> cell;
    std::array<double, 3> at;
  };
  auto vertex_slabs = by_y_slab(grid.ny, options.threads, [&](std::int64_t iy) {
    std::vector<CellVertex> found;
    std::array<std::int32_t, 8> corner;
    for (std::int64_t ix = -1; ix < grid.nx; ++ix) {
      for (std::int64_t iz = -1; iz < grid.nz; ++iz) {
        cell_corners(ix, iy, iz, corner);
        bool uniform = true;
        for (int c = 1; c < 8; ++c) uniform = uniform && corner[c] == corner[0];
        if (uniform) continue;
        std::array<double, 3> sum{0, 0, 0};
        int crossings = 0;
        for (int c = 0; c < 8; ++c) {
          for (int axis = 0; axis < 3; ++axis) {
            if (c & (1 << axis)) continue;
            const int d = c | (1 << axis);
            if (!makes_surface(corner[c], corner[d])) continue;
            const double t = crossing_fraction(corner[c], corner[d]);
            const std::array<std::int64_t, 3> node{ix + (c & 1), iy + ((c >> 1) & 1),
                                                   iz + ((c >> 2) & 1)};
            for (int k = 0; k < 3; ++k) {
              sum[k] += (node[k] + (k == axis ? t : 0.0)) * spacing[k];
            }
            ++crossings;
          }
        }
        if (crossings == 0) continue;
        CellVertex v{{ix, iy, iz}, {}};
        for (int k = 0; k < 3; ++k) v.at[k] = std::clamp(sum[k] / crossings, 0.0, extent[k]);
        found.push_back(v);
      }
    }
    return found;
  });
  SurfaceComplex out;
  std::vector<std::array<std::int64_t, 3>> vertex_cell;
  std::vector<std::uint32_t> first_vertex_of_slab;  // vertex ids run in cell order
  std::size_t vertex_count = 0;
  for (const auto& slab : vertex_slabs) {
    first_vertex_of_slab.push_back(static_cast<std::uint32_t>(vertex_count));
    vertex_count += slab.size();
  }
  if (vertex_count >= kNoVertex) throw MeshingError("interface complex: too many vertices");
  out.points.reserve(3 * vertex_count);
  vertex_cell.reserve(vertex_count);
  for (const auto& slab : vertex_slabs) {
    for (const CellVertex& v : slab) {
      vertex_cell.push_back(v.cell);
      out.points.insert(out.points.end(), v.at.begin(), v.at.end());
    }
  }
  // The vertex of each cell (x, z) of the cell layer at y = iy, kNoVertex where none.
  auto layer_vertices = [&](std::int64_t iy) {
    std::vector<std::uint32_t> map(static_cast<std::size_t>(cx * cz), kNoVertex);
    const std::size_t k = static_cast<std::size_t>(iy + 1);
    for (std::size_t j = 0; j < vertex_slabs[k].size(); ++j) {
      const auto& cell = vertex_slabs[k][j].cell;
      map[static_cast<std::size_t>((cell[2] + 1) + cz * (cell[0] + 1))] =
          first_vertex_of_slab[k] + static_cast<std::uint32_t>(j);
    }
    return map;
  };

  // Pass 2: one quad per node edge with a surface-making label change, counter-clockwise about
  // the edge direction, then flipped so that its normal points from `below` into `above`.
  struct Triangles {
    std::vector<Quad> quads;
    std::vector<std::uint32_t> corners;  ///< each quad split along its shorter diagonal
    std::vector<SidePair> sides;         ///< per triangle
  };
  auto triangle_slabs = by_y_slab(grid.ny, options.threads, [&](std::int64_t iy) {
    Triangles found;
    // The quads around node edges at y = iy use the cells of layers iy - 1 and iy.
    const std::vector<std::uint32_t> layer_below =
        iy >= 0 ? layer_vertices(iy - 1) : std::vector<std::uint32_t>();
    const std::vector<std::uint32_t> layer = layer_vertices(iy);
    for (std::int64_t ix = -1; ix < grid.nx; ++ix) {
      for (std::int64_t iz = -1; iz < grid.nz; ++iz) {
        const std::array<std::int64_t, 3> p{ix, iy, iz};
        // A node with all three next nodes inside reads them without padding.
        const bool interior = ix >= 0 && iy >= 0 && iz >= 0 && ix + 1 < grid.nx &&
                              iy + 1 < grid.ny && iz + 1 < grid.nz;
        const std::int32_t* node_label = interior ? label.data() + grid.index(ix, iy, iz) : nullptr;
        const std::int32_t lp = interior ? *node_label : labels.at(ix, iy, iz);
        for (int axis = 0; axis < 3; ++axis) {
          const int ia = (axis + 1) % 3, ja = (axis + 2) % 3;
          // The four cells around the edge must exist: the other coordinates inside the grid.
          const std::array<std::int64_t, 3> n{grid.nx, grid.ny, grid.nz};
          if (p[ia] < 0 || p[ia] >= n[ia] || p[ja] < 0 || p[ja] >= n[ja]) continue;
          std::array<std::int64_t, 3> q = p;
          ++q[axis];
          if (q[axis] > n[axis]) continue;
          const std::int32_t lq =
              interior ? node_label[corner_offset[1 << axis]] : labels.at(q[0], q[1], q[2]);
          if (!makes_surface(lp, lq)) continue;
          Quad quad;
          constexpr int kOffsets[4][2] = {{-1, -1}, {0, -1}, {0, 0}, {-1, 0}};
          for (int k = 0; k < 4; ++k) {
            std::array<std::int64_t, 3> c = p;
            c[ia] += kOffsets[k][0];
            c[ja] += kOffsets[k][1];
            const auto& map = c[1] == iy ? layer : layer_below;
            quad[k] = map[static_cast<std::size_t>((c[2] + 1) + cz * (c[0] + 1))];
          }
          SidePair sides{std::min(lp, lq), std::max(lp, lq)};
          if (lp != sides.below) std::swap(quad[1], quad[3]);
          // Split along the shorter diagonal for the smoothing (split_quads_by_angle splits
          // again once the vertices have moved).
          auto dist2 = [&](std::uint32_t a, std::uint32_t b) {
            const Vec3 d = sub(&out.points[3 * a], &out.points[3 * b]);
            return dot(d, d);
          };
          append_split(quad, dist2(quad[0], quad[2]) <= dist2(quad[1], quad[3]), found.corners);
          found.quads.push_back(quad);
          found.sides.insert(found.sides.end(), {sides, sides});
        }
      }
    }
    return found;
  });
  std::vector<Quad> quads;
  for (const Triangles& slab : triangle_slabs) {
    quads.insert(quads.end(), slab.quads.begin(), slab.quads.end());
    out.triangles.insert(out.triangles.end(), slab.corners.begin(), slab.corners.end());
    out.sides.insert(out.sides.end(), slab.sides.begin(), slab.sides.end());
  }
  triangle_slabs = {};  // copies of what `out` holds now
  vertex_slabs = {};

  // Relaxation. A vertex on one SidePair moves toward the mean of its neighbours; a vertex on a
  // feature curve (exactly two feature neighbours) toward the mean of those; others stay. Each
  // stays inside its cell (which also keeps box-face vertices on their face).
  const std::size_t nv = vertex_cell.size();
  const auto features = feature_edges(out);
  std::vector<std::uint8_t> feature_degree(nv, 0);
  for (const auto& e : features) {
    for (const std::uint32_t v : e) feature_degree[v] = std::min(feature_degree[v] + 1, 3);
  }
  // Each vertex's smoothing neighbours (compressed rows, sorted, unique): its curve neighbours
  // when it is on a curve, else its surface neighbours.
  std::vector<std::size_t> first_link(nv + 1, 0);  // v's neighbours: [first[v], first[v + 1])
  std::vector<std::uint32_t> links;
  auto for_each_link = [&](auto emit) {
    for (const auto& e : features) {
      emit(e[0], e[1]);
      emit(e[1], e[0]);
    }
    for (std::size_t t = 0; t < out.triangle_count(); ++t) {
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t a = out.triangles[3 * t + k], b = out.triangles[3 * t + (k + 1) % 3];
        if (feature_degree[a] == 0) emit(a, b);
        if (feature_degree[b] == 0) emit(b, a);
      }
    }
  };
  for_each_link([&](std::uint32_t from, std::uint32_t) { ++first_link[from + 1]; });
  std::partial_sum(first_link.begin(), first_link.end(), first_link.begin());
  links.resize(first_link[nv]);
  {
    std::vector<std::size_t> fill(first_link.begin(), first_link.end() - 1);
    for_each_link([&](std::uint32_t from, std::uint32_t to) { links[fill[from]++] = to; });
  }
  std::size_t kept = 0;  // sort and deduplicate each row, compacting in place
  for (std::size_t v = 0; v < nv; ++v) {
    const auto row = links.begin() + static_cast<std::ptrdiff_t>(first_link[v]);
    const auto row_end = links.begin() + static_cast<std::ptrdiff_t>(first_link[v + 1]);
    std::sort(row, row_end);
    first_link[v] = kept;
    for (auto it = row; it != row_end; ++it) {
      if (kept == first_link[v] || links[kept - 1] != *it) links[kept++] = *it;
    }
  }
  first_link[nv] = kept;
  links.resize(kept);
  // The faces of its cell that a curve vertex shares with the cell of a curve neighbour (bit
  // 2k: the low face on axis k, 2k + 1 the high one): it keeps a margin off them.
  const auto lo_face = [](int k) { return std::uint8_t(1u << (2 * k)); };
  const auto hi_face = [](int k) { return std::uint8_t(1u << (2 * k + 1)); };
  std::vector<std::uint8_t> pressed(nv, 0);
  for (std::size_t v = 0; v < nv; ++v) {
    if (feature_degree[v] != 2) continue;
    for (std::size_t l = first_link[v]; l < first_link[v + 1]; ++l) {
      for (int k = 0; k < 3; ++k) {
        if (vertex_cell[links[l]][k] < vertex_cell[v][k]) pressed[v] |= lo_face(k);
        if (vertex_cell[links[l]][k] > vertex_cell[v][k]) pressed[v] |= hi_face(k);
      }
    }
  }
  // Taubin's lambda/mu steps: smooth the staircase without shrinking curved interfaces.
  constexpr double kLambda = 0.6, kMu = -0.63;
  const std::vector<double> unsmoothed = out.points;
  std::vector<double> next(out.points.size());
  for (int it = 0; it < 2 * options.smoothing_iterations; ++it) {
    const double factor = it % 2 == 0 ? kLambda : kMu;
    run_parallel_ranges(
        static_cast<std::int64_t>(nv), options.threads, [&](std::int64_t v0, std::int64_t v1) {
          for (auto v = static_cast<std::size_t>(v0); v < static_cast<std::size_t>(v1); ++v) {
            // Corners (three or more curve neighbours, or one) stay.
            const bool moves = feature_degree[v] == 0 || feature_degree[v] == 2;
            for (int k = 0; k < 3; ++k) {
              double target = out.points[3 * v + k];
              if (moves && first_link[v + 1] > first_link[v]) {
                double sum = 0;
                for (std::size_t l = first_link[v]; l < first_link[v + 1]; ++l) {
                  sum += out.points[3 * links[l] + k];
                }
                target += factor *
                          (sum / static_cast<double>(first_link[v + 1] - first_link[v]) - target);
              }
              const double lo = std::max(0.0, vertex_cell[v][k] * spacing[k]);
              const double hi = std::min(extent[k], (vertex_cell[v][k] + 1) * spacing[k]);
              const auto margin = [&](std::uint8_t face, bool on_box) {
                if (pressed[v] & face) return options.curve_margin * (hi - lo);
                return on_box ? 0.0 : options.cell_margin * (hi - lo);
              };
              next[3 * v + k] = std::clamp(target, lo + margin(lo_face(k), lo <= 0.0),
                                           hi - margin(hi_face(k), hi >= extent[k]));
            }
          }
        });
    out.points.swap(next);
  }
  split_quads_by_angle(quads, out);
  untangle(out, unsmoothed, vertex_cell, spacing, extent, feature_degree);
  return out;
}

std::vector<std::array<std::uint32_t, 3>> edges_between_mixed_vertices(
    const SurfaceComplex& complex) {
  const std::size_t nv = complex.vertex_count();
  enum : std::uint8_t { kUnseen, kOnePair, kMixed };
  std::vector<std::uint8_t> state(nv, kUnseen);
  std::vector<SidePair> first_pair(nv);
  for (std::size_t t = 0; t < complex.triangle_count(); ++t) {
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t v = complex.triangles[3 * t + k];
      if (state[v] == kUnseen) {
        state[v] = kOnePair;
        first_pair[v] = complex.sides[t];
      } else if (state[v] == kOnePair && !(first_pair[v] == complex.sides[t])) {
        state[v] = kMixed;
      }
    }
  }
  std::vector<std::array<std::uint32_t, 3>> out;
  for (std::uint32_t t = 0; t < complex.triangle_count(); ++t) {
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t a = complex.triangles[3 * t + k];
      const std::uint32_t b = complex.triangles[3 * t + (k + 1) % 3];
      if (state[a] == kMixed && state[b] == kMixed)
        out.push_back({std::min(a, b), std::max(a, b), t});
    }
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<FeatureEdge> classify_feature_edges(const SurfaceComplex& complex) {
  // (edge, side pair) for every triangle edge that can be a feature (between two vertices on
  // several side pairs, a few percent); an edge is a feature when its records disagree.
  struct EdgeRecord {
    std::uint32_t a, b;
    SidePair sides;
  };
  std::vector<EdgeRecord> records;
  for (const auto& [a, b, t] : edges_between_mixed_vertices(complex)) {
    records.push_back({a, b, complex.sides[t]});
  }
  std::sort(records.begin(), records.end(), [](const EdgeRecord& x, const EdgeRecord& y) {
    return std::tie(x.a, x.b, x.sides.below, x.sides.above) <
           std::tie(y.a, y.b, y.sides.below, y.sides.above);
  });
  std::map<std::vector<SidePair>, int> signature_ids;
  std::vector<FeatureEdge> out;
  std::vector<SidePair> pairs;
  for (std::size_t i = 0; i < records.size();) {
    std::size_t j = i;
    pairs.clear();
    while (j < records.size() && records[j].a == records[i].a && records[j].b == records[i].b) {
      if (pairs.empty() || !(pairs.back() == records[j].sides)) pairs.push_back(records[j].sides);
      ++j;
    }
    if (pairs.size() > 1) {
      const int id =
          signature_ids.emplace(pairs, static_cast<int>(signature_ids.size())).first->second;
      out.push_back({records[i].a, records[i].b, id});
    }
    i = j;
  }
  return out;
}

std::vector<std::array<std::uint32_t, 2>> feature_edges(const SurfaceComplex& complex) {
  std::vector<std::array<std::uint32_t, 2>> out;
  for (const FeatureEdge& e : classify_feature_edges(complex)) out.push_back({e.a, e.b});
  return out;
}

std::string check_region_shells(const SurfaceComplex& complex, std::int32_t region_count) {
  // Directed edges of each region's outward triangles: each must appear once, its reverse once.
  std::vector<std::tuple<std::int32_t, std::uint32_t, std::uint32_t>> directed;
  for (std::size_t t = 0; t < complex.triangle_count(); ++t) {
    const SidePair s = complex.sides[t];
    for (const std::int32_t region : {s.below, s.above}) {
      if (region < 0) continue;
      if (region >= region_count) return "triangle " + std::to_string(t) + " has unknown region";
      for (int k = 0; k < 3; ++k) {
        std::uint32_t a = complex.triangles[3 * t + k], b = complex.triangles[3 * t + (k + 1) % 3];
        if (region == s.above) std::swap(a, b);  // outward for `above` is the reverse
        directed.emplace_back(region, a, b);
      }
    }
  }
  std::sort(directed.begin(), directed.end());
  for (std::size_t i = 0; i < directed.size(); ++i) {
    if (i + 1 < directed.size() && directed[i] == directed[i + 1]) {
      std::ostringstream msg;
      msg << "region " << std::get<0>(directed[i]) << ": edge " << std::get<1>(directed[i]) << "->"
          << std::get<2>(directed[i]) << " used twice in one direction, at (";
      const std::uint32_t a = std::get<1>(directed[i]);
      msg << complex.points[3 * a] << ", " << complex.points[3 * a + 1] << ", "
          << complex.points[3 * a + 2] << ") in local coordinates";
      return msg.str();
    }
    const auto reverse = std::make_tuple(std::get<0>(directed[i]), std::get<2>(directed[i]),
                                         std::get<1>(directed[i]));
    if (!std::binary_search(directed.begin(), directed.end(), reverse)) {
      std::ostringstream msg;
      msg << "region " << std::get<0>(directed[i]) << ": edge " << std::get<1>(directed[i]) << "->"
          << std::get<2>(directed[i]) << " has no opposite (open shell)";
      return msg.str();
    }
  }
  return {};
}

}  // namespace seistet::interfaces
