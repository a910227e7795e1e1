// SPDX-License-Identifier: AGPL-3.0-or-later
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <map>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include "core/errors.h"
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

}  // namespace

SurfaceComplex extract_fine_complex(const Grid& grid, const std::vector<std::int32_t>& label,
                                    const SurfaceNetsOptions& options) {
  const PaddedLabels labels(grid, label);
  // Cells are indexed by their lowest corner, -1 .. n-1 per axis.
  const std::int64_t cx = grid.nx + 1, cy = grid.ny + 1, cz = grid.nz + 1;
  auto cell_index = [&](std::int64_t ix, std::int64_t iy, std::int64_t iz) {
    return static_cast<std::size_t>((iz + 1) + cz * ((ix + 1) + cx * (iy + 1)));
  };
  const std::array<double, 3> spacing{grid.dx, grid.dy, grid.dz};
  const std::array<double, 3> extent = grid.extent();

  SurfaceComplex out;
  std::vector<std::uint32_t> cell_vertex(static_cast<std::size_t>(cx * cy * cz), kNoVertex);
  std::vector<std::array<std::int64_t, 3>> vertex_cell;

  // Pass 1: a vertex in every cell with a surface-making label pair on one of its edges, placed at
  // the mean of those crossings.
  for (std::int64_t iy = -1; iy < grid.ny; ++iy) {
    for (std::int64_t ix = -1; ix < grid.nx; ++ix) {
      for (std::int64_t iz = -1; iz < grid.nz; ++iz) {
        std::array<std::int32_t, 8> corner;
        bool uniform = true;
        for (int c = 0; c < 8; ++c) {
          corner[c] = labels.at(ix + (c & 1), iy + ((c >> 1) & 1), iz + ((c >> 2) & 1));
          uniform = uniform && corner[c] == corner[0];
        }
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
        cell_vertex[cell_index(ix, iy, iz)] = static_cast<std::uint32_t>(vertex_cell.size());
        vertex_cell.push_back({ix, iy, iz});
        for (int k = 0; k < 3; ++k) {
          out.points.push_back(std::clamp(sum[k] / crossings, 0.0, extent[k]));
        }
      }
    }
  }
  if (vertex_cell.size() >= kNoVertex) throw MeshingError("interface complex: too many vertices");

  // Pass 2: one quad per node edge with a surface-making label change, counter-clockwise about
  // the edge direction, then flipped so that its normal points from `below` into `above`.
  for (std::int64_t iy = -1; iy < grid.ny; ++iy) {
    for (std::int64_t ix = -1; ix < grid.nx; ++ix) {
      for (std::int64_t iz = -1; iz < grid.nz; ++iz) {
        const std::array<std::int64_t, 3> p{ix, iy, iz};
        const std::int32_t lp = labels.at(ix, iy, iz);
        for (int axis = 0; axis < 3; ++axis) {
          const int ia = (axis + 1) % 3, ja = (axis + 2) % 3;
          // The four cells around the edge must exist: the other coordinates inside the grid.
          const std::array<std::int64_t, 3> n{grid.nx, grid.ny, grid.nz};
          if (p[ia] < 0 || p[ia] >= n[ia] || p[ja] < 0 || p[ja] >= n[ja]) continue;
          std::array<std::int64_t, 3> q = p;
          ++q[axis];
          if (q[axis] > n[axis]) continue;
          const std::int32_t lq = labels.at(q[0], q[1], q[2]);
          if (!makes_surface(lp, lq)) continue;
          std::array<std::uint32_t, 4> quad;
          constexpr int kOffsets[4][2] = {{-1, -1}, {0, -1}, {0, 0}, {-1, 0}};
          for (int k = 0; k < 4; ++k) {
            std::array<std::int64_t, 3> c = p;
            c[ia] += kOffsets[k][0];
            c[ja] += kOffsets[k][1];
            quad[k] = cell_vertex[cell_index(c[0], c[1], c[2])];
          }
          SidePair sides{std::min(lp, lq), std::max(lp, lq)};
          if (lp != sides.below) std::swap(quad[1], quad[3]);
          // Split along the shorter diagonal: better triangles, and a deterministic choice.
          auto dist2 = [&](std::uint32_t a, std::uint32_t b) {
            double s = 0;
            for (int k = 0; k < 3; ++k) {
              const double d = out.points[3 * a + k] - out.points[3 * b + k];
              s += d * d;
            }
            return s;
          };
          if (dist2(quad[0], quad[2]) <= dist2(quad[1], quad[3])) {
            out.triangles.insert(out.triangles.end(), {quad[0], quad[1], quad[2]});
            out.triangles.insert(out.triangles.end(), {quad[0], quad[2], quad[3]});
          } else {
            out.triangles.insert(out.triangles.end(), {quad[0], quad[1], quad[3]});
            out.triangles.insert(out.triangles.end(), {quad[1], quad[2], quad[3]});
          }
          out.sides.push_back(sides);
          out.sides.push_back(sides);
        }
      }
    }
  }
  cell_vertex = {};

  // Relaxation. A vertex on one SidePair moves toward the mean of its neighbours; a vertex on a
  // feature curve (exactly two feature neighbours) toward the mean of those; others stay. Each
  // stays inside its cell (which also keeps box-face vertices on their face).
  const std::size_t nv = vertex_cell.size();
  const auto features = feature_edges(out);
  std::vector<std::vector<std::uint32_t>> feature_nbrs(nv);
  for (const auto& e : features) {
    feature_nbrs[e[0]].push_back(e[1]);
    feature_nbrs[e[1]].push_back(e[0]);
  }
  std::vector<std::vector<std::uint32_t>> surface_nbrs(nv);
  for (std::size_t t = 0; t < out.triangle_count(); ++t) {
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t a = out.triangles[3 * t + k], b = out.triangles[3 * t + (k + 1) % 3];
      surface_nbrs[a].push_back(b);
      surface_nbrs[b].push_back(a);
    }
  }
  for (auto& list : surface_nbrs) {
    std::sort(list.begin(), list.end());
    list.erase(std::unique(list.begin(), list.end()), list.end());
  }
  // Taubin's lambda/mu steps: smooth the staircase without shrinking curved interfaces.
  constexpr double kLambda = 0.6, kMu = -0.63;
  std::vector<double> next(out.points.size());
  for (int it = 0; it < 2 * options.smoothing_iterations; ++it) {
    const double factor = it % 2 == 0 ? kLambda : kMu;
    for (std::size_t v = 0; v < nv; ++v) {
      const std::vector<std::uint32_t>* nbrs = nullptr;
      if (feature_nbrs[v].empty()) {
        nbrs = &surface_nbrs[v];
      } else if (feature_nbrs[v].size() == 2) {
        nbrs = &feature_nbrs[v];
      }
      for (int k = 0; k < 3; ++k) {
        double target = out.points[3 * v + k];
        if (nbrs && !nbrs->empty()) {
          double s = 0;
          for (std::uint32_t w : *nbrs) s += out.points[3 * w + k];
          target += factor * (s / nbrs->size() - target);
        }
        const double lo = std::max(0.0, vertex_cell[v][k] * spacing[k]);
        const double hi = std::min(extent[k], (vertex_cell[v][k] + 1) * spacing[k]);
        next[3 * v + k] = std::clamp(target, lo, hi);
      }
    }
    out.points.swap(next);
  }
  return out;
}

std::vector<FeatureEdge> classify_feature_edges(const SurfaceComplex& complex) {
  // (edge, side pair) for every triangle edge; an edge is a feature when its records disagree.
  struct EdgeRecord {
    std::uint32_t a, b;
    SidePair sides;
  };
  std::vector<EdgeRecord> records;
  records.reserve(complex.triangles.size());
  for (std::size_t t = 0; t < complex.triangle_count(); ++t) {
    for (int k = 0; k < 3; ++k) {
      std::uint32_t a = complex.triangles[3 * t + k], b = complex.triangles[3 * t + (k + 1) % 3];
      if (a > b) std::swap(a, b);
      records.push_back({a, b, complex.sides[t]});
    }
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
      msg << "region " << std::get<0>(directed[i]) << ": edge " << std::get<1>(directed[i])
          << "->" << std::get<2>(directed[i]) << " used twice in one direction";
      return msg.str();
    }
    const auto reverse =
        std::make_tuple(std::get<0>(directed[i]), std::get<2>(directed[i]), std::get<1>(directed[i]));
    if (!std::binary_search(directed.begin(), directed.end(), reverse)) {
      std::ostringstream msg;
      msg << "region " << std::get<0>(directed[i]) << ": edge " << std::get<1>(directed[i])
          << "->" << std::get<2>(directed[i]) << " has no opposite (open shell)";
      return msg.str();
    }
  }
  return {};
}

}  // namespace seistet::interfaces
