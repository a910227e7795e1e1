// SPDX-License-Identifier: AGPL-3.0-or-later
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/box_intersection_d.h>
#include <CGAL/intersections.h>
#include <CGAL/squared_distance_3.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <mutex>
#include <numeric>
#include <utility>
#include <vector>

#include "core/parallel.h"
#include "core/vec3.h"
#include "interfaces/interface_complex.h"

namespace seistet::interfaces {
namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = Kernel::Point_3;
using Box = CGAL::Box_intersection_d::Box_with_info_d<double, 3, std::uint32_t>;

Point vertex(const SurfaceComplex& c, std::uint32_t v) {
  return {c.points[3 * v], c.points[3 * v + 1], c.points[3 * v + 2]};
}

bool triangles_intersect(const SurfaceComplex& c, std::uint32_t s, std::uint32_t t) {
  const std::uint32_t* a = &c.triangles[3 * s];
  const std::uint32_t* b = &c.triangles[3 * t];
  int shared = 0, ia = -1, ib = -1;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      if (a[i] == b[j]) {
        ++shared;
        ia = i;
        ib = j;
      }
    }
  }
  const Kernel::Triangle_3 ta(vertex(c, a[0]), vertex(c, a[1]), vertex(c, a[2]));
  const Kernel::Triangle_3 tb(vertex(c, b[0]), vertex(c, b[1]), vertex(c, b[2]));
  if (shared == 0) return CGAL::do_intersect(ta, tb);
  if (shared == 1) {
    // The edge opposite the shared vertex must not meet the other triangle.
    const Kernel::Segment_3 ea(vertex(c, a[(ia + 1) % 3]), vertex(c, a[(ia + 2) % 3]));
    const Kernel::Segment_3 eb(vertex(c, b[(ib + 1) % 3]), vertex(c, b[(ib + 2) % 3]));
    return CGAL::do_intersect(ea, tb) || CGAL::do_intersect(eb, ta);
  }
  if (shared == 2) {
    // Sharing an edge: they overlap only when coplanar with both apexes on one side.
    std::uint32_t apex_a = 0, apex_b = 0;
    for (int i = 0; i < 3; ++i) {
      if (a[i] != b[0] && a[i] != b[1] && a[i] != b[2]) apex_a = a[i];
      if (b[i] != a[0] && b[i] != a[1] && b[i] != a[2]) apex_b = b[i];
    }
    std::uint32_t e0 = 0, e1 = 0;
    int k = 0;
    for (int i = 0; i < 3; ++i) {
      if (a[i] != apex_a) (k++ == 0 ? e0 : e1) = a[i];
    }
    const Point p0 = vertex(c, e0), p1 = vertex(c, e1), pa = vertex(c, apex_a),
                pb = vertex(c, apex_b);
    if (CGAL::orientation(p0, p1, pa, pb) != CGAL::COPLANAR) return false;
    return CGAL::coplanar_orientation(p0, p1, pa, pb) == CGAL::POSITIVE;
  }
  return true;  // three shared vertices: a duplicated triangle
}

using TrianglePairs = std::vector<std::pair<std::uint32_t, std::uint32_t>>;

/// The boxes of triangles `among[0 .. count)` (or 0 .. count when `among` is null).
std::vector<Box> triangle_boxes(const SurfaceComplex& complex, std::uint32_t count,
                                const std::vector<std::uint32_t>* among) {
  std::vector<Box> boxes;
  boxes.reserve(count);
  for (std::uint32_t i = 0; i < count; ++i) {
    const std::uint32_t t = among ? (*among)[i] : i;
    CGAL::Bbox_3 bb;
    for (int k = 0; k < 3; ++k) bb += vertex(complex, complex.triangles[3 * t + k]).bbox();
    boxes.emplace_back(bb, t);
  }
  return boxes;
}

/// The callback of a box intersection: the pairs whose triangles intersect, (smaller, larger).
auto collect_intersecting(const SurfaceComplex& complex, std::size_t max_pairs,
                          TrianglePairs& pairs) {
  return [&complex, max_pairs, &pairs](const Box& x, const Box& y) {
    if (pairs.size() >= 16 * max_pairs || x.info() == y.info()) return;
    if (triangles_intersect(complex, x.info(), y.info())) {
      pairs.emplace_back(std::min(x.info(), y.info()), std::max(x.info(), y.info()));
    }
  };
}

/// The first `max_pairs` distinct pairs, sorted, each with the centroid of its first triangle.
std::vector<TriangleIntersection> sorted_intersections(const SurfaceComplex& complex,
                                                       TrianglePairs pairs, std::size_t max_pairs) {
  std::sort(pairs.begin(), pairs.end());
  pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
  if (pairs.size() > max_pairs) pairs.resize(max_pairs);
  std::vector<TriangleIntersection> out;
  for (const auto& [s, t] : pairs) {
    TriangleIntersection x{s, t, {0, 0, 0}};
    for (int k = 0; k < 3; ++k) {
      for (int j = 0; j < 3; ++j) x.at[j] += complex.points[3 * complex.triangles[3 * s + k] + j] / 3;
    }
    out.push_back(x);
  }
  return out;
}

}  // namespace

std::vector<TriangleIntersection> find_self_intersections(const SurfaceComplex& complex,
                                                          std::size_t max_pairs,
                                                          const std::vector<std::uint32_t>* among) {
  const auto count = static_cast<std::uint32_t>(among ? among->size() : complex.triangle_count());
  std::vector<Box> boxes = triangle_boxes(complex, count, among);
  TrianglePairs pairs;
  CGAL::box_self_intersection_d(boxes.begin(), boxes.end(),
                                collect_intersecting(complex, max_pairs, pairs));
  return sorted_intersections(complex, std::move(pairs), max_pairs);
}

std::vector<TriangleIntersection> find_intersections_of(const SurfaceComplex& complex,
                                                        const std::vector<std::uint32_t>& listed,
                                                        std::size_t max_pairs) {
  std::vector<Box> listed_boxes =
      triangle_boxes(complex, static_cast<std::uint32_t>(listed.size()), &listed);
  std::vector<Box> all_boxes =
      triangle_boxes(complex, static_cast<std::uint32_t>(complex.triangle_count()), nullptr);
  TrianglePairs pairs;
  CGAL::box_intersection_d(listed_boxes.begin(), listed_boxes.end(), all_boxes.begin(),
                           all_boxes.end(), collect_intersecting(complex, max_pairs, pairs));
  return sorted_intersections(complex, std::move(pairs), max_pairs);
}

std::vector<RegionWedge> region_wedges(const SurfaceComplex& complex) {
  const std::vector<std::array<std::uint32_t, 3>> edges = edges_between_mixed_vertices(complex);
  const auto point = [&](std::uint32_t v) { return &complex.points[3 * v]; };
  const auto unit = [](const Vec3& v) {
    const double l = norm(v);
    return l > 0 ? Vec3{v[0] / l, v[1] / l, v[2] / l} : v;
  };
  std::vector<RegionWedge> out;
  std::vector<std::pair<std::int32_t, std::uint32_t>> bounding;  // (region, triangle)
  for (std::size_t i = 0, j = 0; i < edges.size(); i = j) {
    bool feature = false;
    for (j = i + 1; j < edges.size() && edges[j][0] == edges[i][0] && edges[j][1] == edges[i][1];
         ++j) {
      feature = feature || !(complex.sides[edges[j][2]] == complex.sides[edges[i][2]]);
    }
    if (!feature) continue;
    bounding.clear();
    for (std::size_t k = i; k < j; ++k) {
      const SidePair& sides = complex.sides[edges[k][2]];
      for (const std::int32_t region : {sides.below, sides.above}) {
        if (!is_outside(region)) bounding.emplace_back(region, edges[k][2]);
      }
    }
    std::sort(bounding.begin(), bounding.end());
    const double* a = point(edges[i][0]);
    const Vec3 along = unit(sub(point(edges[i][1]), a));
    for (std::size_t k = 0; k < bounding.size(); ++k) {
      const bool alone = (k == 0 || bounding[k - 1].first != bounding[k].first) &&
                         k + 2 <= bounding.size() && bounding[k + 1].first == bounding[k].first &&
                         (k + 2 == bounding.size() || bounding[k + 2].first != bounding[k].first);
      if (!alone) continue;
      const std::int32_t region = bounding[k].first;
      // Per triangle: its direction away from the edge, and the way into the region.
      std::array<Vec3, 2> away, into;
      for (int s = 0; s < 2; ++s) {
        const std::uint32_t t = bounding[k + s].second;
        const std::uint32_t* c = &complex.triangles[3 * t];
        const std::uint32_t apex = c[0] != edges[i][0] && c[0] != edges[i][1]   ? c[0]
                                   : c[1] != edges[i][0] && c[1] != edges[i][1] ? c[1]
                                                                                : c[2];
        const Vec3 w = sub(point(apex), a);
        const double d = dot(w, along);
        away[s] = unit({w[0] - d * along[0], w[1] - d * along[1], w[2] - d * along[2]});
        const Vec3 n = unit(cross(sub(point(c[1]), point(c[0])), sub(point(c[2]), point(c[0]))));
        const double sign = complex.sides[t].below == region ? -1 : 1;
        into[s] = {sign * n[0], sign * n[1], sign * n[2]};
      }
      double degrees = std::atan2(dot(away[1], into[0]), dot(away[1], away[0])) * 180 / M_PI;
      if (degrees < 0) degrees += 360;
      out.push_back(
          {edges[i][0], edges[i][1], region, bounding[k].second, bounding[k + 1].second, degrees});
    }
  }
  return out;
}

namespace {

/// Row starts of a per-vertex table with `per_corner` entries for each triangle corner at the
/// vertex: row v is [result[v], result[v + 1]).
std::vector<std::size_t> rows_by_corner(const SurfaceComplex& complex, std::size_t per_corner) {
  std::vector<std::size_t> row(complex.vertex_count() + 1, 0);
  for (std::uint32_t v : complex.triangles) row[v + 1] += per_corner;
  std::partial_sum(row.begin(), row.end(), row.begin());
  return row;
}

/// Each vertex's neighbours over every patch, as compressed rows: v's are
/// `targets[first[v]] .. targets[first[v + 1] - 1]`, sorted.
struct VertexLinks {
  std::vector<std::size_t> first;
  std::vector<std::uint32_t> targets;

  explicit VertexLinks(const SurfaceComplex& complex) : first(complex.vertex_count() + 1, 0) {
    // Each corner's two neighbours in its triangle, by vertex (counted, not sorted: a complex
    // has millions of corners), then each vertex's few made sorted and unique.
    const std::vector<std::size_t> row = rows_by_corner(complex, 2);
    std::vector<std::uint32_t> all(row.back());
    std::vector<std::size_t> fill(row.begin(), row.end() - 1);
    for (std::size_t t = 0; t < complex.triangle_count(); ++t) {
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t v = complex.triangles[3 * t + k];
        all[fill[v]++] = complex.triangles[3 * t + (k + 1) % 3];
        all[fill[v]++] = complex.triangles[3 * t + (k + 2) % 3];
      }
    }
    targets.reserve(all.size() / 2);
    for (std::size_t v = 0; v + 1 < row.size(); ++v) {
      const auto begin = all.begin() + static_cast<std::ptrdiff_t>(row[v]);
      const auto end = all.begin() + static_cast<std::ptrdiff_t>(row[v + 1]);
      std::sort(begin, end);
      targets.insert(targets.end(), begin, std::unique(begin, end));
      first[v + 1] = targets.size();
    }
  }

  bool isolated(std::uint32_t v) const { return first[v] == first[v + 1]; }

  /// The vertices within `rings` edges of `v` (itself included) into `near`, sorted;
  /// `frontier` and `next` are scratch.
  void within(std::uint32_t v, int rings, std::vector<std::uint32_t>& near,
              std::vector<std::uint32_t>& frontier, std::vector<std::uint32_t>& next) const {
    near.assign(1, v);
    frontier.assign(1, v);
    for (int r = 0; r < rings; ++r) {
      next.clear();
      for (std::uint32_t w : frontier) {
        for (std::size_t l = first[w]; l < first[w + 1]; ++l) {
          if (!std::binary_search(near.begin(), near.end(), targets[l])) next.push_back(targets[l]);
        }
      }
      std::sort(next.begin(), next.end());
      next.erase(std::unique(next.begin(), next.end()), next.end());
      const auto old_size = static_cast<std::ptrdiff_t>(near.size());
      near.insert(near.end(), next.begin(), next.end());
      std::inplace_merge(near.begin(), near.begin() + old_size, near.end());
      frontier.swap(next);
    }
  }
};

/// Each triangle's normal (its corners' cross product: twice its area long, pointing from the
/// `below` side to the `above` one) and, per vertex, the sum of its triangles' normals in each
/// patch (side pair) it is on.
struct PatchNormals {
  std::vector<Vec3> triangle;
  std::vector<std::size_t> first;             ///< per vertex, into `at`
  std::vector<std::pair<SidePair, Vec3>> at;  ///< by vertex, then patch

  explicit PatchNormals(const SurfaceComplex& complex)
      : triangle(complex.triangle_count()), first(complex.vertex_count() + 1, 0) {
    // Each vertex's triangles, ascending (counted by vertex, filled in triangle order).
    const std::vector<std::size_t> row = rows_by_corner(complex, 1);
    std::vector<std::uint32_t> incident(row.back());
    std::vector<std::size_t> fill(row.begin(), row.end() - 1);
    for (std::uint32_t t = 0; t < triangle.size(); ++t) {
      const double* a = &complex.points[3 * complex.triangles[3 * t]];
      triangle[t] = cross(sub(&complex.points[3 * complex.triangles[3 * t + 1]], a),
                          sub(&complex.points[3 * complex.triangles[3 * t + 2]], a));
      for (int k = 0; k < 3; ++k) incident[fill[complex.triangles[3 * t + k]]++] = t;
    }
    for (std::uint32_t v = 0; v + 1 < first.size(); ++v) {
      first[v] = at.size();
      for (std::size_t i = row[v]; i < row[v + 1]; ++i) {
        const std::uint32_t t = incident[i];
        auto it = std::find_if(at.begin() + static_cast<std::ptrdiff_t>(first[v]), at.end(),
                               [&](const auto& entry) { return entry.first == complex.sides[t]; });
        if (it == at.end()) it = at.insert(at.end(), {complex.sides[t], Vec3{0, 0, 0}});
        for (int k = 0; k < 3; ++k) it->second[k] += triangle[t][k];
      }
    }
    first.back() = at.size();
  }

  /// True when triangle `t` is on a patch of `v` and faces the way `v` does there: the same
  /// sheet, or one facing the same way (two sheets of one side pair around a thin region face
  /// opposite ways, since the region is on the same side of both).
  bool faces_like(std::uint32_t v, std::uint32_t t, const SidePair& patch) const {
    for (std::size_t i = first[v]; i < first[v + 1]; ++i) {
      if (!(at[i].first == patch)) continue;
      return dot(at[i].second, triangle[t]) > 0;
    }
    return false;
  }

  /// True when all of `candidates` are on one patch that every vertex of [first, last) is on
  /// too, and their normals and the vertices' normals there are all within 44 degrees of their
  /// mean: then each candidate faces the way each vertex does (faces_like), with no exact test.
  template <typename Iterator>
  bool one_sheet(const std::vector<std::uint32_t>& candidates, Iterator first_vertex,
                 Iterator last_vertex, const std::vector<SidePair>& sides) const {
    if (candidates.empty()) return false;
    const SidePair patch = sides[candidates.front()];
    Vec3 mean{0, 0, 0};
    for (std::uint32_t t : candidates) {
      if (!(sides[t] == patch)) return false;
      for (int k = 0; k < 3; ++k) mean[k] += triangle[t][k];
    }
    const auto near_mean = [&](const Vec3& n) {
      constexpr double kCos44 = 0.7193398003386512;
      const double d = dot(n, mean);
      return d > 0 && d * d > kCos44 * kCos44 * dot(n, n) * dot(mean, mean);
    };
    for (std::uint32_t t : candidates) {
      if (!near_mean(triangle[t])) return false;
    }
    for (Iterator it = first_vertex; it != last_vertex; ++it) {
      const std::uint32_t v = it->second;
      bool on_patch = false;
      for (std::size_t i = first[v]; i < first[v + 1]; ++i) {
        if (!(at[i].first == patch)) continue;
        if (!near_mean(at[i].second)) return false;
        on_patch = true;
      }
      if (!on_patch) return false;
    }
    return true;
  }
};

/// The triangles of a complex by the cubic cells, of side at least `min_size`, that their
/// bounding boxes meet, so every triangle within `min_size` of a point meets one of the 27 cells
/// around the point's. Cells are counted, not sorted (a fine complex has millions of
/// triangles), and made larger where the box would otherwise hold more than two cells per
/// triangle, so the table stays the size of the complex.
struct TriangleBins {
  std::array<double, 3> lo{};
  std::array<std::int64_t, 3> cells{};
  double size = 1;
  std::vector<std::array<double, 6>> bounds;  ///< per triangle: lowest x, y, z, then highest
  std::vector<std::uint32_t> first;           ///< per cell, into `binned`; one more at the end
  std::vector<std::uint32_t> binned;          ///< the triangles of each cell, ascending

  TriangleBins(const SurfaceComplex& complex, double min_size) : bounds(complex.triangle_count()) {
    std::array<double, 3> hi{};
    for (int k = 0; k < 3; ++k) lo[k] = hi[k] = complex.points[k];
    for (std::size_t i = 0; i < complex.points.size(); ++i) {
      lo[i % 3] = std::min(lo[i % 3], complex.points[i]);
      hi[i % 3] = std::max(hi[i % 3], complex.points[i]);
    }
    const double volume =
        (hi[0] - lo[0] + min_size) * (hi[1] - lo[1] + min_size) * (hi[2] - lo[2] + min_size);
    size = std::max(min_size, std::cbrt(volume / (2.0 * static_cast<double>(bounds.size()))));
    for (int k = 0; k < 3; ++k) cells[k] = static_cast<std::int64_t>((hi[k] - lo[k]) / size) + 1;
    for (std::uint32_t t = 0; t < bounds.size(); ++t) {
      auto& box = bounds[t];
      for (int k = 0; k < 3; ++k) {
        box[k] = box[k + 3] = complex.points[3 * complex.triangles[3 * t] + k];
        for (int c = 1; c < 3; ++c) {
          const double x = complex.points[3 * complex.triangles[3 * t + c] + k];
          box[k] = std::min(box[k], x);
          box[k + 3] = std::max(box[k + 3], x);
        }
      }
    }
    // Two passes over the cells each box meets: count, then place.
    first.assign(static_cast<std::size_t>(cells[0] * cells[1] * cells[2]) + 1, 0);
    for_each_cell([&](std::int64_t cell, std::uint32_t) { ++first[cell + 1]; });
    for (std::size_t c = 1; c < first.size(); ++c) first[c] += first[c - 1];
    binned.resize(first.back());
    std::vector<std::uint32_t> next(first.begin(), first.end() - 1);
    for_each_cell([&](std::int64_t cell, std::uint32_t t) { binned[next[cell]++] = t; });
  }

  /// f(cell, triangle) for every cell that triangle's bounding box meets, triangles ascending.
  template <typename F>
  void for_each_cell(F&& f) const {
    for (std::uint32_t t = 0; t < bounds.size(); ++t) {
      const auto& box = bounds[t];
      for (std::int64_t z = cell_of(box[2], 2); z <= cell_of(box[5], 2); ++z) {
        for (std::int64_t y = cell_of(box[1], 1); y <= cell_of(box[4], 1); ++y) {
          for (std::int64_t x = cell_of(box[0], 0); x <= cell_of(box[3], 0); ++x) {
            f(key({x, y, z}), t);
          }
        }
      }
    }
  }

  std::int64_t cell_of(double x, int k) const {
    return std::clamp<std::int64_t>(static_cast<std::int64_t>((x - lo[k]) / size), 0, cells[k] - 1);
  }
  std::array<std::int64_t, 3> cell_of(const double* p) const {
    return {cell_of(p[0], 0), cell_of(p[1], 1), cell_of(p[2], 2)};
  }
  std::int64_t key(const std::array<std::int64_t, 3>& at) const {
    return (at[2] * cells[1] + at[1]) * cells[0] + at[0];
  }

  /// The triangles of the 27 cells around `at` into `out` (some more than once).
  void around(const std::array<std::int64_t, 3>& at, std::vector<std::uint32_t>& out) const {
    out.clear();
    for (std::int64_t z = std::max<std::int64_t>(0, at[2] - 1);
         z <= std::min(cells[2] - 1, at[2] + 1); ++z) {
      for (std::int64_t y = std::max<std::int64_t>(0, at[1] - 1);
           y <= std::min(cells[1] - 1, at[1] + 1); ++y) {
        for (std::int64_t x = std::max<std::int64_t>(0, at[0] - 1);
             x <= std::min(cells[0] - 1, at[0] + 1); ++x) {
          const std::int64_t cell = key({x, y, z});
          out.insert(out.end(), binned.begin() + first[cell], binned.begin() + first[cell + 1]);
        }
      }
    }
  }

  /// Squared distance from `p` to triangle `t`'s bounding box.
  double box_distance2(std::uint32_t t, const double* p) const {
    double d2 = 0;
    for (int k = 0; k < 3; ++k) {
      const double out = std::max({bounds[t][k] - p[k], p[k] - bounds[t][k + 3], 0.0});
      d2 += out * out;
    }
    return d2;
  }
};

}  // namespace

std::vector<float> surface_clearance(const SurfaceComplex& complex, double reach, int rings,
                                     int threads) {
  const std::size_t n = complex.vertex_count();
  std::vector<float> clearance(n, static_cast<float>(reach));
  if (!(reach > 0) || complex.triangle_count() == 0) return clearance;
  const VertexLinks links(complex);
  const PatchNormals normals(complex);
  const TriangleBins bins(complex, reach);
  // The vertices by cell: the triangles of a cell's 27 neighbours are gathered once for all of
  // its vertices.
  std::vector<std::pair<std::int64_t, std::uint32_t>> by_cell;  // (cell, vertex), sorted
  by_cell.reserve(n);
  for (std::uint32_t v = 0; v < n; ++v) {
    if (!links.isolated(v)) by_cell.emplace_back(bins.key(bins.cell_of(&complex.points[3 * v])), v);
  }
  std::sort(by_cell.begin(), by_cell.end());
  std::vector<std::size_t> group_start;
  for (std::size_t i = 0; i < by_cell.size(); ++i) {
    if (i == 0 || by_cell[i].first != by_cell[i - 1].first) group_start.push_back(i);
  }
  group_start.push_back(by_cell.size());
  const auto groups = static_cast<std::int64_t>(group_start.size() - 1);
  run_parallel_ranges(groups, threads, [&](std::int64_t first_group, std::int64_t last_group) {
    std::vector<std::uint32_t> candidates, near, frontier, next;
    for (std::int64_t g = first_group; g < last_group; ++g) {
      bins.around(bins.cell_of(&complex.points[3 * by_cell[group_start[g]].second]), candidates);
      if (normals.one_sheet(
              candidates, by_cell.begin() + static_cast<std::ptrdiff_t>(group_start[g]),
              by_cell.begin() + static_cast<std::ptrdiff_t>(group_start[g + 1]), complex.sides)) {
        continue;  // the reach everywhere: faces_like leaves out every candidate
      }
      for (std::size_t i = group_start[g]; i < group_start[g + 1]; ++i) {
        const std::uint32_t v = by_cell[i].second;
        bool near_known = false;  // the rings, found for the first candidate that needs them
        const Point p = vertex(complex, v);
        double best = reach * reach;
        for (std::uint32_t t : candidates) {
          // Its bounding box first: most triangles of the cells are out of reach.
          if (bins.box_distance2(t, &complex.points[3 * v]) >= best) continue;
          if (normals.faces_like(v, t, complex.sides[t])) continue;
          if (!near_known) {
            links.within(v, rings, near, frontier, next);
            near_known = true;
          }
          const std::uint32_t* corner = &complex.triangles[3 * t];
          if (std::binary_search(near.begin(), near.end(), corner[0]) ||
              std::binary_search(near.begin(), near.end(), corner[1]) ||
              std::binary_search(near.begin(), near.end(), corner[2])) {
            continue;
          }
          const Kernel::Triangle_3 tri(vertex(complex, corner[0]), vertex(complex, corner[1]),
                                       vertex(complex, corner[2]));
          best = std::min(best, CGAL::squared_distance(p, tri));
        }
        clearance[v] = static_cast<float>(std::sqrt(best));
      }
    }
  });
  return clearance;
}

double winding_number(const std::vector<double>& points,
                      const std::vector<std::uint32_t>& triangles, const std::array<double, 3>& p) {
  double solid_angle = 0;
  for (std::size_t t = 0; t < triangles.size() / 3; ++t) {
    double corner[3][3], length[3];
    for (int k = 0; k < 3; ++k) {
      const double* q = &points[3 * triangles[3 * t + k]];
      for (int c = 0; c < 3; ++c) corner[k][c] = q[c] - p[c];
      length[k] = std::sqrt(corner[k][0] * corner[k][0] + corner[k][1] * corner[k][1] +
                            corner[k][2] * corner[k][2]);
    }
    const auto dot = [&](int i, int j) {
      return corner[i][0] * corner[j][0] + corner[i][1] * corner[j][1] +
             corner[i][2] * corner[j][2];
    };
    const double det = corner[0][0] * (corner[1][1] * corner[2][2] - corner[1][2] * corner[2][1]) -
                       corner[0][1] * (corner[1][0] * corner[2][2] - corner[1][2] * corner[2][0]) +
                       corner[0][2] * (corner[1][0] * corner[2][1] - corner[1][1] * corner[2][0]);
    const double div = length[0] * length[1] * length[2] + dot(0, 1) * length[2] +
                       dot(1, 2) * length[0] + dot(2, 0) * length[1];
    solid_angle += 2 * std::atan2(det, div);
  }
  return solid_angle / (4 * M_PI);
}

}  // namespace seistet::interfaces
