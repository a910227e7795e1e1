// SPDX-License-Identifier: AGPL-3.0-or-later
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/box_intersection_d.h>
#include <CGAL/intersections.h>

#include <algorithm>
#include <cmath>
#include <mutex>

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

}  // namespace

std::vector<TriangleIntersection> find_self_intersections(const SurfaceComplex& complex,
                                                          std::size_t max_pairs,
                                                          const std::vector<std::uint32_t>* among) {
  std::vector<Box> boxes;
  boxes.reserve(among ? among->size() : complex.triangle_count());
  const auto count = static_cast<std::uint32_t>(among ? among->size() : complex.triangle_count());
  for (std::uint32_t i = 0; i < count; ++i) {
    const std::uint32_t t = among ? (*among)[i] : i;
    CGAL::Bbox_3 bb;
    for (int k = 0; k < 3; ++k) bb += vertex(complex, complex.triangles[3 * t + k]).bbox();
    boxes.emplace_back(bb, t);
  }
  std::vector<std::pair<std::uint32_t, std::uint32_t>> pairs;
  CGAL::box_self_intersection_d(boxes.begin(), boxes.end(), [&](const Box& x, const Box& y) {
    if (pairs.size() >= 16 * max_pairs) return;
    if (triangles_intersect(complex, x.info(), y.info())) {
      pairs.emplace_back(std::min(x.info(), y.info()), std::max(x.info(), y.info()));
    }
  });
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
