// SPDX-License-Identifier: AGPL-3.0-or-later
// The interface complex on the small built-in models: fine surface nets, feature curves, the
// sized complex, and the region-restricted velocity sampler.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <set>
#include <stdexcept>
#include <string>
#include <tuple>
#include <vector>

#include "core/vec3.h"
#include "interfaces/feature_curves.h"
#include "interfaces/interface_complex.h"
#include "interfaces/model_window.h"
#include "interfaces/segmentation.h"
#include "interfaces/size_field.h"
#include "interfaces/surface_remesh.h"
#include "interfaces/surface_remesh_internal.h"
#include "io/rsf.h"
#include "models/builtin_models.h"

namespace seistet::interfaces {
namespace {

using Triple = std::array<std::uint32_t, 3>;
constexpr double kPi = 3.14159265358979323846;

/// Every stage of the interface complex of one built-in model, with default options.
struct ModelComplex {
  explicit ModelComplex(const std::string& name)
      : grid(models::make_builtin_model(name)),
        seg(segment(grid, SegmentationOptions{})),
        fine(extract_fine_complex(grid, seg.label, SurfaceNetsOptions{})),
        size(grid, SizeOptions{}),
        curves(trace_feature_curves(fine)),
        sized(remesh_complex(fine, curves, size, RemeshOptions{})) {}

  std::int32_t region_count() const { return static_cast<std::int32_t>(seg.regions.size()); }

  Grid grid;
  Segmentation seg;
  SurfaceComplex fine;
  SizeField size;
  CurveNetwork curves;
  SurfaceComplex sized;
};

/// Built once per model and shared by the tests of this process.
const ModelComplex& model(const std::string& name) {
  static std::map<std::string, std::unique_ptr<ModelComplex>> cache;
  auto& entry = cache[name];
  if (!entry) entry = std::make_unique<ModelComplex>(name);
  return *entry;
}

std::array<double, 3> point(const SurfaceComplex& c, std::uint32_t v) {
  return {c.points[3 * v], c.points[3 * v + 1], c.points[3 * v + 2]};
}

double distance(const std::array<double, 3>& a, const std::array<double, 3>& b) {
  return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                   (a[2] - b[2]) * (a[2] - b[2]));
}

/// Volume enclosed by each region's outward shell (divergence theorem): a triangle counts
/// positively for `below` and negatively for `above`.
std::vector<double> shell_volumes(const SurfaceComplex& c, std::int32_t region_count) {
  std::vector<double> volume(region_count, 0.0);
  for (std::size_t t = 0; t < c.triangle_count(); ++t) {
    const auto a = point(c, c.triangles[3 * t]);
    const auto b = point(c, c.triangles[3 * t + 1]);
    const auto d = point(c, c.triangles[3 * t + 2]);
    const double v = (a[0] * (b[1] * d[2] - b[2] * d[1]) - a[1] * (b[0] * d[2] - b[2] * d[0]) +
                      a[2] * (b[0] * d[1] - b[1] * d[0])) /
                     6.0;
    if (c.sides[t].below >= 0) volume[c.sides[t].below] += v;
    if (c.sides[t].above >= 0) volume[c.sides[t].above] -= v;
  }
  return volume;
}

/// Area of each region's shell.
std::vector<double> shell_areas(const SurfaceComplex& c, std::int32_t region_count) {
  std::vector<double> area(region_count, 0.0);
  for (std::size_t t = 0; t < c.triangle_count(); ++t) {
    const auto a = point(c, c.triangles[3 * t]);
    const auto b = point(c, c.triangles[3 * t + 1]);
    const auto d = point(c, c.triangles[3 * t + 2]);
    const std::array<double, 3> u{b[0] - a[0], b[1] - a[1], b[2] - a[2]};
    const std::array<double, 3> w{d[0] - a[0], d[1] - a[1], d[2] - a[2]};
    const double twice = distance({0, 0, 0}, {u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2],
                                              u[0] * w[1] - u[1] * w[0]});
    for (const std::int32_t r : {c.sides[t].below, c.sides[t].above}) {
      if (r >= 0) area[r] += twice / 2;
    }
  }
  return area;
}

bool is_box_face(std::int32_t label) { return label <= kBoxXMin && label >= kBoxZMax; }

/// Axis and coordinate of the plane of a box-face label.
std::pair<int, double> box_plane(std::int32_t label, const std::array<double, 3>& extent) {
  const int index = kBoxXMin - label;  // 0 = x min, 1 = x max, 2 = y min, ...
  const int axis = index / 2;
  return {axis, index % 2 == 0 ? 0.0 : extent[axis]};
}

/// Number of points of box-face patches that are not exactly on their box plane.
int count_off_plane(const SurfaceComplex& c, const std::array<double, 3>& extent) {
  int off = 0;
  for (std::size_t t = 0; t < c.triangle_count(); ++t) {
    if (!is_box_face(c.sides[t].below)) continue;
    const auto [axis, value] = box_plane(c.sides[t].below, extent);
    for (int k = 0; k < 3; ++k) off += c.points[3 * c.triangles[3 * t + k] + axis] != value;
  }
  return off;
}

/// Number of point coordinates outside [0, extent].
int count_outside_box(const SurfaceComplex& c, const std::array<double, 3>& extent) {
  int outside = 0;
  for (std::size_t i = 0; i < c.points.size(); ++i) {
    outside += !(c.points[i] >= 0 && c.points[i] <= extent[i % 3]);
  }
  return outside;
}

/// Number of vertices sharing their exact coordinates with a vertex of smaller id.
int count_duplicate_points(const SurfaceComplex& c) {
  std::vector<std::array<double, 3>> p(c.vertex_count());
  for (std::uint32_t v = 0; v < c.vertex_count(); ++v) p[v] = point(c, v);
  std::sort(p.begin(), p.end());
  return static_cast<int>(p.end() - std::unique(p.begin(), p.end()));
}

/// Number of triangles with the vertex set of another triangle.
int count_duplicate_triangles(const SurfaceComplex& c) {
  std::vector<Triple> sets(c.triangle_count());
  for (std::size_t t = 0; t < c.triangle_count(); ++t) {
    sets[t] = {c.triangles[3 * t], c.triangles[3 * t + 1], c.triangles[3 * t + 2]};
    std::sort(sets[t].begin(), sets[t].end());
  }
  std::sort(sets.begin(), sets.end());
  return static_cast<int>(sets.end() - std::unique(sets.begin(), sets.end()));
}

/// The triangle (a, b, c) rotated so that its smallest vertex comes first (same orientation).
Triple rotate_smallest_first(std::uint32_t a, std::uint32_t b, std::uint32_t c) {
  if (b < a && b < c) return {b, c, a};
  if (c < a && c < b) return {c, a, b};
  return {a, b, c};
}

/// For every ordered pair (r, s) with r a region: the triangles of r's outward shell that face
/// s, as r sees them.
std::map<std::pair<std::int32_t, std::int32_t>, std::multiset<Triple>> facing_triangles(
    const SurfaceComplex& c) {
  std::map<std::pair<std::int32_t, std::int32_t>, std::multiset<Triple>> facing;
  for (std::size_t t = 0; t < c.triangle_count(); ++t) {
    const std::uint32_t* v = &c.triangles[3 * t];
    const SidePair s = c.sides[t];
    if (s.below >= 0) facing[{s.below, s.above}].insert(rotate_smallest_first(v[0], v[1], v[2]));
    if (s.above >= 0) facing[{s.above, s.below}].insert(rotate_smallest_first(v[0], v[2], v[1]));
  }
  return facing;
}

/// Smallest angle of the triangle, degrees.
double min_angle_deg(const SurfaceComplex& c, std::size_t t) {
  std::array<std::array<double, 3>, 3> p;
  for (int k = 0; k < 3; ++k) p[k] = point(c, c.triangles[3 * t + k]);
  double smallest = 180;
  for (int k = 0; k < 3; ++k) {
    const auto& o = p[k];
    const auto& a = p[(k + 1) % 3];
    const auto& b = p[(k + 2) % 3];
    double dot = 0;
    for (int j = 0; j < 3; ++j) dot += (a[j] - o[j]) * (b[j] - o[j]);
    const double cosine = std::clamp(dot / (distance(a, o) * distance(b, o)), -1.0, 1.0);
    smallest = std::min(smallest, std::acos(cosine) * 180 / kPi);
  }
  return smallest;
}

/// Length / h(midpoint) of every distinct edge, sorted.
std::vector<double> sorted_edge_ratios(const SurfaceComplex& c, const SizeField& size) {
  std::set<std::array<std::uint32_t, 2>> edges;
  for (std::size_t t = 0; t < c.triangle_count(); ++t) {
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t a = c.triangles[3 * t + k], b = c.triangles[3 * t + (k + 1) % 3];
      edges.insert({std::min(a, b), std::max(a, b)});
    }
  }
  std::vector<double> ratios;
  for (const auto& [a, b] : edges) {
    const auto pa = point(c, a), pb = point(c, b);
    const double h = size.size_at((pa[0] + pb[0]) / 2, (pa[1] + pb[1]) / 2, (pa[2] + pb[2]) / 2);
    ratios.push_back(distance(pa, pb) / h);
  }
  std::sort(ratios.begin(), ratios.end());
  return ratios;
}

/// The distinct SidePairs of the triangles around each vertex.
std::vector<std::set<SidePair>> side_pairs_at_vertices(const SurfaceComplex& c) {
  std::vector<std::set<SidePair>> at(c.vertex_count());
  for (std::size_t t = 0; t < c.triangle_count(); ++t) {
    for (int k = 0; k < 3; ++k) at[c.triangles[3 * t + k]].insert(c.sides[t]);
  }
  return at;
}

/// For each feature edge: the set of SidePairs of the triangles around it.
std::map<std::array<std::uint32_t, 2>, std::set<SidePair>> feature_edge_sides(
    const SurfaceComplex& c) {
  std::map<std::array<std::uint32_t, 2>, std::set<SidePair>> around;
  for (std::size_t t = 0; t < c.triangle_count(); ++t) {
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t a = c.triangles[3 * t + k], b = c.triangles[3 * t + (k + 1) % 3];
      around[{std::min(a, b), std::max(a, b)}].insert(c.sides[t]);
    }
  }
  for (auto it = around.begin(); it != around.end();) {
    it = it->second.size() > 1 ? std::next(it) : around.erase(it);
  }
  return around;
}

bool on_box_face(const std::array<double, 3>& p, const std::array<double, 3>& extent) {
  for (int k = 0; k < 3; ++k) {
    if (p[k] == 0 || p[k] == extent[k]) return true;
  }
  return false;
}

class SmallModel : public ::testing::TestWithParam<std::string> {};

// ---- fine complex ---------------------------------------------------------------------------

TEST_P(SmallModel, FineShellsAreClosedAndConsistentlyOriented) {
  const ModelComplex& m = model(GetParam());
  ASSERT_GT(m.fine.triangle_count(), 0u);
  EXPECT_EQ(check_region_shells(m.fine, m.region_count()), "");
}

TEST_P(SmallModel, FineSidePairsAreOrdered) {
  const ModelComplex& m = model(GetParam());
  ASSERT_EQ(m.fine.sides.size() * 3, m.fine.triangles.size());
  int unordered = 0;
  for (const SidePair& s : m.fine.sides) unordered += !(s.below < s.above);
  EXPECT_EQ(unordered, 0);
}

TEST_P(SmallModel, FinePatchesAreSharedByIdWithReversedOrientation) {
  const ModelComplex& m = model(GetParam());
  const auto facing = facing_triangles(m.fine);
  int pairs = 0;
  for (const auto& [key, triangles] : facing) {
    const auto [r, s] = key;
    if (s < 0) continue;
    ++pairs;
    const auto other = facing.find({s, r});
    ASSERT_NE(other, facing.end()) << "region " << r << " faces " << s << " but not back";
    std::multiset<Triple> reversed;
    for (const Triple& t : other->second) reversed.insert(rotate_smallest_first(t[0], t[2], t[1]));
    EXPECT_EQ(triangles, reversed) << "patch between regions " << r << " and " << s;
  }
  EXPECT_GT(pairs, 0) << "the model has no interface between two regions";
  // One triangulation per interface: no triangle twice, no two vertices at one place.
  EXPECT_EQ(count_duplicate_triangles(m.fine), 0);
  EXPECT_EQ(count_duplicate_points(m.fine), 0);
}

TEST_P(SmallModel, FineShellVolumesMatchTheRegionVolumes) {
  const ModelComplex& m = model(GetParam());
  const auto volume = shell_volumes(m.fine, m.region_count());
  // Planar interfaces midway between nodes (layers) are reproduced exactly; smoothing moves
  // curved ones by a fraction of a cell.
  const double tolerance = GetParam() == "layers" ? 1e-6 : 0.01;
  for (std::int32_t r = 0; r < m.region_count(); ++r) {
    EXPECT_NEAR(volume[r] / m.seg.regions[r].volume, 1.0, tolerance) << "region " << r;
  }
}

TEST_P(SmallModel, FinePointsLieInTheNodeBoxAndBoxPatchesOnTheirPlanes) {
  const ModelComplex& m = model(GetParam());
  EXPECT_EQ(count_outside_box(m.fine, m.grid.extent()), 0);
  EXPECT_EQ(count_off_plane(m.fine, m.grid.extent()), 0);
}

// ---- feature curves -------------------------------------------------------------------------

TEST_P(SmallModel, CurveVerticesLieOnBoxFacesOrWhereThreePatchesMeet) {
  const ModelComplex& m = model(GetParam());
  const auto extent = m.grid.extent();
  const auto sides = side_pairs_at_vertices(m.fine);
  ASSERT_FALSE(m.curves.curves.empty());
  int misplaced = 0;
  for (const auto& curve : m.curves.curves) {
    ASSERT_GE(curve.size(), 2u);
    for (std::uint32_t v : curve) {
      misplaced += !on_box_face(point(m.fine, v), extent) && sides[v].size() < 3;
      EXPECT_EQ(m.curves.on_curve[v], 1) << "vertex " << v;
    }
  }
  EXPECT_EQ(misplaced, 0);
}

TEST_P(SmallModel, CurvesEndAtCornersAndRunThroughNone) {
  const ModelComplex& m = model(GetParam());
  // Independently of the tracer: a corner has a feature-edge count other than two, or the
  // SidePairs around its two feature edges differ.
  std::vector<std::vector<std::set<SidePair>>> incident(m.fine.vertex_count());
  for (const auto& [edge, around] : feature_edge_sides(m.fine)) {
    incident[edge[0]].push_back(around);
    incident[edge[1]].push_back(around);
  }
  const auto is_corner = [&](std::uint32_t v) {
    return incident[v].size() != 2 || incident[v][0] != incident[v][1];
  };
  for (const auto& curve : m.curves.curves) {
    const bool closed = curve.front() == curve.back();
    if (!closed) {
      EXPECT_TRUE(is_corner(curve.front())) << "curve starting at " << curve.front();
      EXPECT_TRUE(is_corner(curve.back())) << "curve ending at " << curve.back();
    }
    for (std::size_t i = 1; i + 1 < curve.size(); ++i) {
      EXPECT_FALSE(is_corner(curve[i])) << "curve runs through corner " << curve[i];
    }
  }
}

TEST_P(SmallModel, CurvesCoverEveryFeatureEdgeOnce) {
  const ModelComplex& m = model(GetParam());
  std::vector<std::array<std::uint32_t, 2>> traced;
  for (const auto& curve : m.curves.curves) {
    for (std::size_t i = 1; i < curve.size(); ++i) {
      traced.push_back({std::min(curve[i - 1], curve[i]), std::max(curve[i - 1], curve[i])});
    }
  }
  std::sort(traced.begin(), traced.end());
  EXPECT_EQ(traced, feature_edges(m.fine));  // sorted and unique: each edge on one curve, once
}

TEST(FeatureCurves, LayersHasTheBoxEdgesSplitAtInterfacesAndTheInterfaceRims) {
  const ModelComplex& m = model("layers");
  const auto extent = m.grid.extent();
  ASSERT_EQ(extent[0], 1000);
  ASSERT_EQ(extent[1], 1000);
  ASSERT_EQ(extent[2], 1500);
  // 4 vertical box edges in 3 pieces, 8 horizontal box edges, 2 interfaces x 4 side faces.
  EXPECT_EQ(m.curves.curves.size(), 4u * 3 + 8 + 2 * 4);
  // Corners: the box corners and where the interfaces meet the vertical box edges.
  std::set<std::array<double, 3>> expected_corners;
  for (double x : {0.0, 1000.0}) {
    for (double y : {0.0, 1000.0}) {
      for (double z : {0.0, 475.0, 975.0, 1500.0}) expected_corners.insert({x, y, z});
    }
  }
  std::set<std::array<double, 3>> corners;
  for (const auto& curve : m.curves.curves) {
    ASSERT_NE(curve.front(), curve.back()) << "no closed loop expected in layers";
    corners.insert(point(m.fine, curve.front()));
    corners.insert(point(m.fine, curve.back()));
  }
  EXPECT_EQ(corners, expected_corners);
  // Every curve is a straight line: a box edge (two box coordinates) or an interface rim (one
  // box coordinate, z at an interface).
  for (const auto& curve : m.curves.curves) {
    for (std::uint32_t v : curve) {
      const auto p = point(m.fine, v);
      const int box_coordinates =
          (p[0] == 0 || p[0] == 1000) + (p[1] == 0 || p[1] == 1000) + (p[2] == 0 || p[2] == 1500);
      const bool on_interface = std::abs(p[2] - 475) < 1e-9 || std::abs(p[2] - 975) < 1e-9;
      EXPECT_TRUE(box_coordinates >= 2 || (box_coordinates == 1 && on_interface))
          << "curve vertex at " << p[0] << ", " << p[1] << ", " << p[2];
    }
  }
}

TEST_P(SmallModel, ResamplingKeepsCurveEndsAndSpacesVerticesByTheTargetSize) {
  const ModelComplex& m = model(GetParam());
  const std::vector<std::uint8_t> keep = resample_curves(m.fine, m.curves, m.size, {});
  ASSERT_EQ(keep.size(), m.fine.vertex_count());
  int checked = 0;
  for (const auto& curve : m.curves.curves) {
    EXPECT_EQ(keep[curve.front()], 1);
    EXPECT_EQ(keep[curve.back()], 1);
    // Normalised length (integral of ds / h, midpoint rule) between consecutive kept vertices.
    std::vector<double> steps;
    double step = 0, total = 0, longest_fine_edge = 0;
    for (std::size_t i = 1; i < curve.size(); ++i) {
      const auto a = point(m.fine, curve[i - 1]), b = point(m.fine, curve[i]);
      const double ds =
          distance(a, b) / m.size.size_at((a[0] + b[0]) / 2, (a[1] + b[1]) / 2, (a[2] + b[2]) / 2);
      step += ds;
      total += ds;
      longest_fine_edge = std::max(longest_fine_edge, ds);
      if (keep[curve[i]]) {
        steps.push_back(step);
        step = 0;
      }
    }
    // Long curves are cut into round(total) equal steps, each end of a step at the fine vertex
    // nearest to it: a step is off by less than one fine edge.
    if (total < 3) continue;
    ++checked;
    EXPECT_EQ(steps.size(), static_cast<std::size_t>(std::lround(total)));
    const double nominal = total / std::lround(total);
    for (double s : steps) {
      EXPECT_NEAR(s, nominal, longest_fine_edge + 1e-9)
          << "curve from " << curve.front() << " to " << curve.back();
    }
  }
  EXPECT_GT(checked, 0);
}

// ---- sized complex --------------------------------------------------------------------------

TEST_P(SmallModel, SizedShellsAreClosedAndDoNotIntersect) {
  const ModelComplex& m = model(GetParam());
  ASSERT_GT(m.sized.triangle_count(), 0u);
  EXPECT_EQ(check_region_shells(m.sized, m.region_count()), "");
  const auto intersections = find_self_intersections(m.sized);
  EXPECT_TRUE(intersections.empty())
      << intersections.size() << " intersecting pairs, first near " << intersections[0].at[0]
      << ", " << intersections[0].at[1] << ", " << intersections[0].at[2];
}

TEST_P(SmallModel, SizedPatchesAreSharedByIdAndBoxPatchesStayOnTheirPlanes) {
  const ModelComplex& m = model(GetParam());
  // A curve shared by several patches is one chain of vertex ids: no two ids at one place.
  EXPECT_EQ(count_duplicate_points(m.sized), 0);
  EXPECT_EQ(count_duplicate_triangles(m.sized), 0);
  EXPECT_EQ(count_off_plane(m.sized, m.grid.extent()), 0);
  EXPECT_EQ(count_outside_box(m.sized, m.grid.extent()), 0);
  int unordered = 0;
  for (const SidePair& s : m.sized.sides) unordered += !(s.below < s.above);
  EXPECT_EQ(unordered, 0);
}

TEST_P(SmallModel, SizedEdgesFollowTheSizeField) {
  const ModelComplex& m = model(GetParam());
  const auto ratios = sorted_edge_ratios(m.sized, m.size);
  ASSERT_GT(ratios.size(), 100u);
  const double p05 = ratios[ratios.size() / 20], p50 = ratios[ratios.size() / 2];
  EXPECT_GE(p50, 0.8);
  EXPECT_LE(p50, 1.3);
  EXPECT_GE(p05, 0.4);
}

TEST_P(SmallModel, SizedTrianglesHaveNoSmallAngles) {
  const ModelComplex& m = model(GetParam());
  double smallest = 180;
  for (std::size_t t = 0; t < m.sized.triangle_count(); ++t) {
    smallest = std::min(smallest, min_angle_deg(m.sized, t));
  }
  EXPECT_GE(smallest, 10.0);
}

TEST_P(SmallModel, SizedShellVolumesMatchTheFineShells) {
  const ModelComplex& m = model(GetParam());
  const auto fine = shell_volumes(m.fine, m.region_count());
  const auto sized = shell_volumes(m.sized, m.region_count());
  const auto area = shell_areas(m.fine, m.region_count());
  const double spacing = std::min({m.grid.dx, m.grid.dy, m.grid.dz});
  for (std::int32_t r = 0; r < m.region_count(); ++r) {
    // Mean normal displacement of the shell: a fraction of a grid spacing (DESIGN.md).
    EXPECT_LE(std::abs(sized[r] - fine[r]) / area[r], 0.5 * spacing) << "region " << r;
    if (GetParam() == "layers") {
      EXPECT_NEAR(sized[r] / fine[r], 1.0, 1e-9) << "region " << r;  // planar: no chord error
    } else if (GetParam() != "sphere") {
      // The sphere's inclusion (radius 300 m, h ~ 100 m) loses ~7 % to the chord error of an
      // inscribed polyhedron, so it only gets the displacement bound above.
      EXPECT_NEAR(sized[r] / fine[r], 1.0, 0.03) << "region " << r;
    }
  }
}

TEST_P(SmallModel, FineComplexIsIndependentOfTheThreadCount) {
  const ModelComplex& m = model(GetParam());
  SurfaceNetsOptions options;
  options.threads = 3;
  const SurfaceComplex parallel = extract_fine_complex(m.grid, m.seg.label, options);
  EXPECT_EQ(parallel.points, m.fine.points);  // m.fine: one thread
  EXPECT_EQ(parallel.triangles, m.fine.triangles);
  EXPECT_EQ(parallel.sides, m.fine.sides);
}

TEST_P(SmallModel, RemeshingIsIndependentOfTheThreadCount) {
  const ModelComplex& m = model(GetParam());
  RemeshOptions options;
  options.threads = 1;
  const SurfaceComplex serial = remesh_complex(m.fine, m.curves, m.size, options);
  options.threads = 2;
  const SurfaceComplex parallel = remesh_complex(m.fine, m.curves, m.size, options);
  EXPECT_EQ(serial.points, parallel.points);
  EXPECT_EQ(serial.triangles, parallel.triangles);
  EXPECT_EQ(serial.sides, parallel.sides);
  // The default (cached) run used the default thread count: it must agree too.
  EXPECT_EQ(serial.points, m.sized.points);
  EXPECT_EQ(serial.triangles, m.sized.triangles);
}

/// A runner that sends every task through a byte buffer, as to another rank (so the patch samples
/// its size window, not the whole field), and runs each round backwards.
struct ThroughBytes {
  std::size_t tasks = 0;
  bool windows_fit = true;      ///< every window within two nodes of its patch's bounding box
  bool fine_order_kept = true;  ///< every task's vertices in ascending fine index

  std::vector<PatchResult> operator()(const PatchRound& round) {
    std::vector<PatchResult> results(round.count);
    for (std::size_t k = round.count; k-- > 0;) {
      const PatchTask made = round.make_task(k);
      // Order-preserving renumbering: the remesher meets the vertices in fine-index order.
      fine_order_kept =
          fine_order_kept && std::is_sorted(made.fine_vertex.begin(), made.fine_vertex.end());
      ByteWriter task_out;
      encode(made, task_out);
      const std::vector<std::uint8_t> task_bytes = task_out.take();
      ByteReader task_in(task_bytes);
      const PatchTask task = decode_patch_task(task_in);
      EXPECT_TRUE(task_in.at_end());
      EXPECT_EQ(task.size, nullptr);
      check_window(task);
      ByteWriter result_out;
      encode(remesh_patch(task), result_out);
      const std::vector<std::uint8_t> result_bytes = result_out.take();
      ByteReader result_in(result_bytes);
      results[k] = decode_patch_result(result_in);
      ++tasks;
    }
    return results;
  }

  void check_window(const PatchTask& task) {
    const ModelWindow& w = task.size_window;
    for (int k = 0; k < 3; ++k) {  // against the bounding box of the patch's triangles
      double lo = task.fine.points[3 * task.fine.triangles[0] + k], hi = lo;
      for (std::uint32_t v : task.fine.triangles) {
        lo = std::min(lo, task.fine.points[3 * v + k]);
        hi = std::max(hi, task.fine.points[3 * v + k]);
      }
      const double first = w.first[k] * w.spacing[k],
                   last = (w.first[k] + w.count[k] - 1) * w.spacing[k];
      const bool covers = (first <= lo || w.first[k] == 0) &&
                          (last >= hi || w.first[k] + w.count[k] == w.grid_count[k]);
      const bool tight = first >= lo - 3 * w.spacing[k] && last <= hi + 3 * w.spacing[k];
      windows_fit = windows_fit && covers && tight;
    }
  }
};

TEST_P(SmallModel, RemeshingThroughEncodedTasksInAnyOrderGivesTheSameSurfaces) {
  const ModelComplex& m = model(GetParam());
  ThroughBytes runner;
  RemeshStats stats;
  const SurfaceComplex sized =
      remesh_complex(m.fine, m.curves, m.size, RemeshOptions{}, &stats,
                     [&](const PatchRound& round) { return runner(round); });
  EXPECT_GE(runner.tasks, stats.patches);
  EXPECT_TRUE(runner.windows_fit);  // a task carries the sizes around its patch, not the grid
  EXPECT_TRUE(runner.fine_order_kept);
  EXPECT_EQ(sized.points, m.sized.points);
  EXPECT_EQ(sized.triangles, m.sized.triangles);
  EXPECT_EQ(sized.sides, m.sized.sides);
}

std::vector<std::uint8_t> encoded(const PatchTask& task) {
  ByteWriter out;
  encode(task, out);
  return out.take();
}

bool decodes(const std::vector<std::uint8_t>& bytes) {
  ByteReader in(bytes);
  try {
    decode_patch_task(in);
    return true;
  } catch (const std::runtime_error&) {
    return false;
  }
}

/// The task of the largest patch of the first round of remeshing model `name`.
std::unique_ptr<PatchTask> largest_patch_task(const std::string& name) {
  const ModelComplex& m = model(name);
  std::unique_ptr<PatchTask> first;
  remesh_complex(m.fine, m.curves, m.size, RemeshOptions{}, nullptr, [&](const PatchRound& round) {
    if (!first) first = std::make_unique<PatchTask>(round.make_task(0));
    std::vector<PatchResult> results(round.count);
    for (std::size_t k = 0; k < round.count; ++k) results[k] = remesh_patch(round.make_task(k));
    return results;
  });
  return first;
}

/// A body one node thick and two nodes wide lying on an interface, between a slow layer above
/// and a fast one below: its two patches (above and below it) are bounded by the same short rim
/// curve. (Before the remesher refused edges and triangles a sibling patch holds too, both
/// patches joined the rim's vertices alike and the repair had to freeze 34 fine vertices.)
Grid thin_body_on_an_interface() {
  Grid grid;
  grid.nx = grid.ny = grid.nz = 24;
  grid.dx = grid.dy = grid.dz = 10;
  grid.velocity.assign(grid.node_count(), 0.0f);
  for (std::int64_t iy = 0; iy < grid.ny; ++iy) {
    for (std::int64_t ix = 0; ix < grid.nx; ++ix) {
      for (std::int64_t iz = 0; iz < grid.nz; ++iz) {
        const bool body = iz == 12 && ix >= 10 && ix < 12 && iy >= 10 && iy < 12;
        grid.velocity[grid.index(ix, iy, iz)] = body ? 2500.0f : (iz < 12 ? 2000.0f : 3000.0f);
      }
    }
  }
  return grid;
}

/// The number of curve edges inside curves (between two vertices with two curve edges each)
/// shorter than `length`, and of all such edges.
std::pair<int, int> short_inner_curve_edges(const SurfaceComplex& fine, double length) {
  std::vector<int> degree(fine.vertex_count(), 0);
  const auto edges = feature_edges(fine);
  for (const auto& [a, b] : edges) ++degree[a], ++degree[b];
  int inner = 0, short_edges = 0;
  for (const auto& [a, b] : edges) {
    if (degree[a] != 2 || degree[b] != 2) continue;  // corners stay where the nets put them
    ++inner;
    short_edges += distance(point(fine, a), point(fine, b)) < length;
  }
  return {short_edges, inner};
}

/// gempy2 (eight faults, 200 x 200 x 50 m cells) segmented with the default options; skipped
/// where the shared data is not here.
class FineComplexOfGempy2 : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string path = std::string(SEISTET_SHARED_DATA) + "/gempy/gempy2.rsf";
    if (!std::filesystem::exists(path)) GTEST_SKIP() << path << " is not here";
    grid = io::read_rsf(path);
    seg = segment(grid, SegmentationOptions{});
  }
  Grid grid;
  Segmentation seg;
};

TEST_F(FineComplexOfGempy2, CurveNeighboursKeepTheMarginOffTheirSharedCellFace) {
  // Two curve vertices in neighbouring cells each keep `curve_margin` of the cell's width off
  // the face between them, so an edge inside a curve is never shorter than twice that. On a
  // real model with eight faults (50 m by 200 m cells), smoothing without the margin presses
  // some pairs together to needles of a few metres.
  const SurfaceNetsOptions options;
  const double shortest =
      2 * options.curve_margin * std::min({grid.dx, grid.dy, grid.dz}) * (1 - 1e-9);
  const auto [short_edges, inner] =
      short_inner_curve_edges(extract_fine_complex(grid, seg.label, options), shortest);
  EXPECT_GT(inner, 1000);
  EXPECT_EQ(short_edges, 0) << "of " << inner << " inner curve edges";
  SurfaceNetsOptions pressed = options;
  pressed.curve_margin = 0;
  EXPECT_GT(short_inner_curve_edges(extract_fine_complex(grid, seg.label, pressed), shortest).first,
            10);
}

/// The number of pairs of vertices of `fine`, both off every box face, closer than `room`.
int close_inner_vertex_pairs(const SurfaceComplex& fine, const std::array<double, 3>& extent,
                             double room) {
  using Cell = std::array<std::int64_t, 3>;
  std::map<Cell, std::vector<std::array<double, 3>>> cells;  // of width `room`
  const auto cell_of = [&](const std::array<double, 3>& p) {
    return Cell{static_cast<std::int64_t>(std::floor(p[0] / room)),
                static_cast<std::int64_t>(std::floor(p[1] / room)),
                static_cast<std::int64_t>(std::floor(p[2] / room))};
  };
  int close = 0;
  for (std::uint32_t v = 0; v < fine.vertex_count(); ++v) {
    const auto p = point(fine, v);
    bool on_box = false;
    for (int k = 0; k < 3; ++k) on_box = on_box || p[k] <= 0 || p[k] >= extent[k];
    if (on_box) continue;
    const Cell c = cell_of(p);
    for (std::int64_t x = c[0] - 1; x <= c[0] + 1; ++x)
      for (std::int64_t y = c[1] - 1; y <= c[1] + 1; ++y)
        for (std::int64_t z = c[2] - 1; z <= c[2] + 1; ++z) {
          const auto it = cells.find({x, y, z});
          if (it == cells.end()) continue;
          for (const auto& q : it->second) close += distance(p, q) < room;
        }
    cells[c].push_back(p);
  }
  return close;
}

TEST_F(FineComplexOfGempy2, VerticesOfDifferentCellsKeepTwiceTheCellMarginApart) {
  // Every vertex keeps `cell_margin` of its cell's width off the cell's faces inside the grid,
  // so two vertices off the box are at least twice that apart. Without it, smoothing pulls the
  // two interfaces around a layer's one-node tip onto the same grid node: on a random model
  // (seed 1262 of tests/geology at 10 m) a 2|3 and a 3|4 vertex ended 0.19 m apart, and the tets
  // between them had 2.07 deg.
  const SurfaceNetsOptions options;
  const double room = 2 * options.cell_margin * std::min({grid.dx, grid.dy, grid.dz}) * (1 - 1e-9);
  EXPECT_EQ(
      close_inner_vertex_pairs(extract_fine_complex(grid, seg.label, options), grid.extent(), room),
      0);
  SurfaceNetsOptions unkept = options;
  unkept.cell_margin = 0;
  EXPECT_GT(
      close_inner_vertex_pairs(extract_fine_complex(grid, seg.label, unkept), grid.extent(), room),
      10);
}

/// The largest angle of triangle (a, b, c) of `c`, in degrees.
double largest_angle_deg(const SurfaceComplex& c, std::uint32_t a, std::uint32_t b,
                         std::uint32_t d) {
  const std::array<std::array<double, 3>, 3> p{point(c, a), point(c, b), point(c, d)};
  double largest = 0;
  for (int k = 0; k < 3; ++k) {
    const auto &o = p[k], &u = p[(k + 1) % 3], &w = p[(k + 2) % 3];
    double uw = 0;
    for (int i = 0; i < 3; ++i) uw += (u[i] - o[i]) * (w[i] - o[i]);
    largest =
        std::max(largest, std::acos(std::clamp(uw / (distance(o, u) * distance(o, w)), -1.0, 1.0)) *
                              180 / kPi);
  }
  return largest;
}

TEST_F(FineComplexOfGempy2, NoQuadIsSplitIntoAFlatTriangleWhereItsOtherSplitIsNot) {
  // Smoothing straightens a feature curve, and three vertices of a quad on it end nearly in
  // line. Split along the diagonal between the outer two (the shorter one before smoothing),
  // they made a triangle of a fraction of a degree, which the repair keeps where it falls back
  // to the fine surface (gempy2 at 1.5 Hz: a 0.3 deg sized triangle and a 0.27 deg tet).
  // Triangles 2q and 2q + 1 are the two halves of quad q.
  const SurfaceComplex fine = extract_fine_complex(grid, seg.label, SurfaceNetsOptions{});
  ASSERT_EQ(fine.triangle_count() % 2, 0u);
  constexpr double kFlat = 170;
  int flat = 0, needlessly_flat = 0;
  for (std::size_t q = 0; q < fine.triangle_count() / 2; ++q) {
    const std::uint32_t* t = &fine.triangles[6 * q];
    // The halves share their diagonal: (a, b, c) and (a, c, d), in either order of corners.
    std::array<std::uint32_t, 3> first{t[0], t[1], t[2]};
    const std::set<std::uint32_t> second{t[3], t[4], t[5]};
    while (!(second.count(first[0]) && second.count(first[2]))) {
      std::rotate(first.begin(), first.begin() + 1, first.end());
    }
    const auto [a, b, c] = first;
    std::uint32_t d = 0;
    for (std::uint32_t v : second) d = v != a && v != c ? v : d;
    const double chosen =
        std::max(largest_angle_deg(fine, a, b, c), largest_angle_deg(fine, a, c, d));
    const double other =
        std::max(largest_angle_deg(fine, a, b, d), largest_angle_deg(fine, b, c, d));
    flat += chosen > kFlat;
    needlessly_flat += chosen > kFlat && other <= kFlat;
  }
  EXPECT_EQ(needlessly_flat, 0) << "of " << flat << " quads with a flat half";
}

TEST(SizedComplex, TwoPatchesOfOneRegionNeverShareAnEdgeOrATriangle) {
  const Grid grid = thin_body_on_an_interface();
  const Segmentation seg = segment(grid, SegmentationOptions{});
  ASSERT_EQ(seg.regions.size(), 3u);
  const SurfaceComplex fine = extract_fine_complex(grid, seg.label, SurfaceNetsOptions{});
  SizeOptions size_options;
  size_options.fmax = 2000.0 / (4 * 6 * 10.0);  // elements of six cells in the slow layer
  const SizeField size(grid, size_options);
  RemeshStats stats;
  const SurfaceComplex sized =
      remesh_complex(fine, trace_feature_curves(fine), size, RemeshOptions{}, &stats);
  // The body's sized patches join its rim vertices differently, or it would be flat: no
  // region may see one directed edge twice, and no crossing needed repair to get there (an
  // opening the sizes closed at the rim may: with cell_margin 0.05 two did).
  std::map<std::array<std::int64_t, 3>, int> directed;  // (region, from, to)
  for (std::size_t t = 0; t < sized.triangle_count(); ++t) {
    for (const std::int32_t region : {sized.sides[t].below, sized.sides[t].above}) {
      if (region < 0) continue;
      for (int k = 0; k < 3; ++k) {
        std::int64_t a = sized.triangles[3 * t + k], b = sized.triangles[3 * t + (k + 1) % 3];
        if (region == sized.sides[t].above) std::swap(a, b);
        ++directed[{region, a, b}];
      }
    }
  }
  int doubled = 0;
  for (const auto& [edge, count] : directed) doubled += count > 1;
  EXPECT_EQ(doubled, 0);
  EXPECT_EQ(count_duplicate_triangles(sized), 0);
  EXPECT_EQ(stats.crossing_repair_rounds, 0);
  EXPECT_EQ(check_region_shells(sized, 3), "");
  EXPECT_TRUE(find_self_intersections(sized).empty());
  // Not flat, though thin: a chord may sag 0.75 of a spacing and the body is a spacing thick
  // (6 % of the fine volume here; the pipeline's --min-region merges such a body).
  const std::int32_t body = seg.label[grid.index(10, 10, 12)];
  EXPECT_GT(shell_volumes(sized, 3)[body], 0.02 * shell_volumes(fine, 3)[body]);
}

/// Appends a flat sheet of n x n vertices one metre apart at height z to `complex`, split into
/// triangles along alternating diagonals, on the side pair `sides`.
/// An n x n sheet of unit squares at height z, its triangles facing up (or down).
void add_sheet(SurfaceComplex& complex, int n, double z, SidePair sides, bool facing_down = false) {
  const auto first = static_cast<std::uint32_t>(complex.vertex_count());
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) complex.points.insert(complex.points.end(), {1.0 * i, 1.0 * j, z});
  }
  for (int j = 0; j + 1 < n; ++j) {
    for (int i = 0; i + 1 < n; ++i) {
      const std::uint32_t a = first + j * n + i, b = a + 1, c = a + n, d = c + 1;
      const bool flip = (i + j) % 2 != 0;
      for (Triple t : flip ? std::array<Triple, 2>{Triple{a, b, c}, Triple{b, d, c}}
                           : std::array<Triple, 2>{Triple{a, b, d}, Triple{a, d, c}}) {
        if (facing_down) std::swap(t[1], t[2]);
        complex.triangles.insert(complex.triangles.end(), t.begin(), t.end());
        complex.sides.push_back(sides);
      }
    }
  }
}

TEST(RegionWedges, AreTheOpeningsOfTheRegionsAroundAnEdgeWhereThreeMeet) {
  // Three half-planes about the x axis at 0, alpha and 180 + alpha / 2 degrees (in the y-z
  // plane): region 0 between the first two, 2 between the last two, 1 between the last and
  // the first. A half-plane's triangle normal points toward increasing angle; the triangle is
  // reversed where that is not from its lower region into its higher one.
  const double alpha = 3;
  SurfaceComplex c;
  c.points = {0, 0, 0, 1, 0, 0};
  auto half_plane = [&](double degrees, SidePair sides, bool reversed) {
    const double r = degrees * kPi / 180;
    const auto apex = static_cast<std::uint32_t>(c.vertex_count());
    c.points.insert(c.points.end(), {0.5, std::cos(r), std::sin(r)});
    c.triangles.insert(c.triangles.end(), {0, reversed ? apex : 1u, reversed ? 1u : apex});
    c.sides.push_back(sides);
  };
  half_plane(0, {0, 1}, true);
  half_plane(alpha, {0, 2}, false);
  half_plane(180 + alpha / 2, {1, 2}, true);
  const std::vector<RegionWedge> wedges = region_wedges(c);
  ASSERT_EQ(wedges.size(), 3u);
  const double expected[3] = {alpha, 180 - alpha / 2, 180 - alpha / 2};
  for (const RegionWedge& w : wedges) {
    EXPECT_EQ(w.a, 0u);
    EXPECT_EQ(w.b, 1u);
    ASSERT_GE(w.region, 0);
    ASSERT_LT(w.region, 3);
    EXPECT_NEAR(w.degrees, expected[w.region], 1e-9) << "region " << w.region;
  }
  // The same triangles on one side pair: no feature edge, no opening.
  for (SidePair& sides : c.sides) sides = {0, 1};
  EXPECT_TRUE(region_wedges(c).empty());
}

TEST(SurfaceClearance, IsTheRoomToAnotherSurfaceUpToTheReach) {
  SurfaceComplex one;
  add_sheet(one, 12, 0.0, {0, 1});
  for (float c : surface_clearance(one, 2.0, 2, 2)) EXPECT_FLOAT_EQ(c, 2.0f);  // itself only
  // Its own sheet beyond the rings faces the way each vertex does: not another surface.
  for (float c : surface_clearance(one, 2.0, 1, 2)) EXPECT_FLOAT_EQ(c, 2.0f);
  SurfaceComplex two = one;
  add_sheet(two, 12, 0.4, {1, 2});
  const std::vector<float> clearance = surface_clearance(two, 2.0, 2, 3);
  ASSERT_EQ(clearance.size(), two.vertex_count());
  for (float c : clearance) EXPECT_NEAR(c, 0.4f, 1e-6);
  EXPECT_EQ(clearance, surface_clearance(two, 2.0, 2, 1));
  // A sheet folded back on itself (one patch, so its far part faces the other way): its far
  // part is the other surface.
  SurfaceComplex folded = one;
  for (std::uint32_t i = 0; i < 12; ++i) {  // the row y = 11 joined to the rows of the copy
    folded.points.insert(folded.points.end(), {1.0 * i, 11.5, 0.5});
  }
  add_sheet(folded, 12, 1.0, {0, 1}, true);
  const std::uint32_t middle = 12 * 12, top = middle + 12;
  for (std::uint32_t i = 0; i + 1 < 12; ++i) {
    for (const Triple& t : {Triple{11 * 12 + i, 11 * 12 + i + 1, middle + i + 1},
                            Triple{11 * 12 + i, middle + i + 1, middle + i},
                            Triple{middle + i, middle + i + 1, top + 11 * 12 + i + 1},
                            Triple{middle + i, top + 11 * 12 + i + 1, top + 11 * 12 + i}}) {
      folded.triangles.insert(folded.triangles.end(), t.begin(), t.end());
      folded.sides.push_back({0, 1});
    }
  }
  const std::vector<float> fold = surface_clearance(folded, 2.0, 2, 2);
  EXPECT_NEAR(fold[5], 1.0f, 1e-6);        // (5, 0, 0): the upper sheet over it
  EXPECT_NEAR(fold[top + 5], 1.0f, 1e-6);  // (5, 0, 1)
  EXPECT_GT(fold[middle + 5], 1.0f);       // on the bend: the sheets there are its own
}

/// A dome-shaped lens two nodes thick and 24 nodes across in a uniform medium (10 m nodes):
/// its two faces are a grid spacing apart over most of it, and curved.
Grid curved_thin_lens() {
  Grid grid;
  grid.nx = grid.ny = 32;
  grid.nz = 24;
  grid.dx = grid.dy = grid.dz = 10;
  grid.velocity.assign(grid.node_count(), 2500.0f);
  for (std::int64_t iy = 0; iy < grid.ny; ++iy) {
    for (std::int64_t ix = 0; ix < grid.nx; ++ix) {
      const double r2 = (ix - 15.5) * (ix - 15.5) + (iy - 15.5) * (iy - 15.5);
      if (r2 > 12.0 * 12.0) continue;
      const auto top = static_cast<std::int64_t>(std::lround(8 + 6 * r2 / 144.0));
      for (std::int64_t iz = top; iz < top + 2; ++iz) grid.velocity[grid.index(ix, iy, iz)] = 3500;
    }
  }
  return grid;
}

TEST(SizedComplex, TheFacesOfAThinCurvedLensKeepTheirRoom) {
  const Grid grid = curved_thin_lens();
  const Segmentation seg = segment(grid, SegmentationOptions{});
  ASSERT_EQ(seg.regions.size(), 2u);
  // The lens as the nets draw it without the cell margin, its faces closer together: the
  // separation must keep them apart on its own.
  SurfaceNetsOptions nets;
  nets.cell_margin = 0;
  const SurfaceComplex fine = extract_fine_complex(grid, seg.label, nets);
  SizeOptions size_options;
  size_options.fmax = 2500.0 / (4 * 6 * 10.0);  // elements of six cells
  const SizeField size(grid, size_options);
  const CurveNetwork curves = trace_feature_curves(fine);
  const std::int32_t lens = seg.label[grid.index(15, 15, 8)];
  const double fine_volume = shell_volumes(fine, 2)[lens];
  RemeshOptions options;
  options.max_deviation = 7.5;  // as the pipeline sets it: 0.75 of the grid spacing
  RemeshStats stats;
  const SurfaceComplex sized = remesh_complex(fine, curves, size, options, &stats);
  // No chord sags through the lens onto its other face, and no vertex slides around the rim
  // onto it: nothing crosses, so no repair, and the lens keeps its volume.
  EXPECT_EQ(stats.repair_rounds, 0);
  EXPECT_TRUE(find_self_intersections(sized).empty());
  EXPECT_EQ(check_region_shells(sized, 2), "");
  EXPECT_GT(shell_volumes(sized, 2)[lens], 0.8 * fine_volume);  // 85 % measured
  // Without the separation the same chords flatten it (70 % measured).
  options.separation = 0;
  const SurfaceComplex flattened = remesh_complex(fine, curves, size, options);
  EXPECT_LT(shell_volumes(flattened, 2)[lens], 0.75 * fine_volume);
}

/// A plane dipping at 60 degrees between 2000 and 3000 m/s on a grid four times coarser across
/// (40 m) than in depth (10 m): the surface nets step it by whole lateral cells.
Grid steep_plane_on_a_flat_grid() {
  Grid grid;
  grid.nx = grid.ny = 20;
  grid.nz = 96;
  grid.dx = grid.dy = 40;
  grid.dz = 10;
  grid.velocity.assign(grid.node_count(), 2000.0f);
  const double slope = std::tan(60 * kPi / 180);
  for (std::int64_t iz = 0; iz < grid.nz; ++iz) {
    for (std::int64_t iy = 0; iy < grid.ny; ++iy) {
      for (std::int64_t ix = 0; ix < grid.nx; ++ix) {
        if (iz * grid.dz > 130 + slope * (ix * grid.dx + 0.3 * iy * grid.dy)) {
          grid.velocity[grid.index(ix, iy, iz)] = 3000;
        }
      }
    }
  }
  return grid;
}

/// The stages before the remeshing of a grid, with default options and sizes for `fmax`.
struct FineStages {
  FineStages(const Grid& grid, double fmax)
      : seg(segment(grid, SegmentationOptions{})),
        fine(extract_fine_complex(grid, seg.label, SurfaceNetsOptions{})),
        size(grid,
             [&] {
               SizeOptions options;
               options.fmax = fmax;
               return options;
             }()),
        curves(trace_feature_curves(fine)) {}

  Segmentation seg;
  SurfaceComplex fine;
  SizeField size;
  CurveNetwork curves;
};

TEST(SizedComplex, ASteepInterfaceOnAnAnisotropicGridIsBoundedAlongItsNormal) {
  const Grid grid = steep_plane_on_a_flat_grid();
  const FineStages stages(grid, 2000.0 / (4 * 4 * 40.0));  // elements of four lateral cells
  ASSERT_EQ(stages.seg.regions.size(), 2u);
  const SurfaceComplex& fine = stages.fine;
  const SizeField& size = stages.size;
  const CurveNetwork& curves = stages.curves;
  const auto interface_angle = [&](const SurfaceComplex& c) {
    double least = 180;
    for (std::size_t t = 0; t < c.triangle_count(); ++t) {
      if (c.sides[t].below >= 0) least = std::min(least, min_angle_deg(c, t));
    }
    return least;
  };
  RemeshOptions depth_bound;
  depth_bound.max_deviation = 7.5;  // 0.75 of the smallest spacing, as the pipeline sets it
  RemeshOptions normal_bound = depth_bound;
  normal_bound.deviation_axis_scale = {4, 4, 1};  // as the pipeline sets it for this grid
  RemeshStats depth_stats, normal_stats;
  const SurfaceComplex by_depth = remesh_complex(fine, curves, size, depth_bound, &depth_stats);
  const SurfaceComplex by_normal = remesh_complex(fine, curves, size, normal_bound, &normal_stats);
  for (const SurfaceComplex* sized : {&by_depth, &by_normal}) {
    EXPECT_TRUE(find_self_intersections(*sized).empty());
    EXPECT_EQ(check_region_shells(*sized, 2), "");
  }
  // How far the sized interface's chords pass from the true plane.
  const double slope = std::tan(60 * kPi / 180);
  const std::array<double, 3> normal = [&] {
    const double norm = std::sqrt(1 + slope * slope * (1 + 0.3 * 0.3));
    return std::array<double, 3>{-slope / norm, -0.3 * slope / norm, 1 / norm};
  }();
  const auto farthest_chord = [&](const SurfaceComplex& c) {
    double farthest = 0;
    for (std::size_t t = 0; t < c.triangle_count(); ++t) {
      if (c.sides[t].below < 0) continue;  // a box face
      for (int k = 0; k < 3; ++k) {
        const auto a = point(c, c.triangles[3 * t + k]);
        const auto b = point(c, c.triangles[3 * t + (k + 1) % 3]);
        double off = -130 * normal[2];
        for (int j = 0; j < 3; ++j) off += normal[j] * 0.5 * (a[j] + b[j]);
        farthest = std::max(farthest, std::abs(off));
      }
    }
    return farthest;
  };
  // Bounded by the depth spacing the chords follow the nets' lateral steps: 2742 triangles
  // (with the box faces), the smallest interface angle 9.7 degrees. Bounded by 0.75 of the
  // spacing along the normal (3.5 times the depth bound here) they do not: 531 triangles,
  // 14.1 degrees, and the chords stay as close to the true plane (10.0 m against 12.1 m).
  EXPECT_LT(by_normal.triangle_count(), by_depth.triangle_count() / 2);
  EXPECT_GT(interface_angle(by_normal), interface_angle(by_depth) + 2);
  const double spacing_along_normal =
      std::hypot(grid.dx * normal[0], grid.dy * normal[1], grid.dz * normal[2]);
  EXPECT_LT(farthest_chord(by_normal), 0.75 * spacing_along_normal);
  EXPECT_LT(farthest_chord(by_normal), farthest_chord(by_depth) + 0.25 * grid.dz);
}

/// A slow layer two nodes thick inside rock on a 4:1 grid (20 m deep, 80 m across), thinning
/// to one node and ending halfway across: the pinch-out of random model 1053.
Grid a_layer_thinning_to_one_node() {
  Grid grid;
  grid.nx = 20;
  grid.ny = 8;
  grid.nz = 26;
  grid.dx = grid.dy = 80;
  grid.dz = 20;
  grid.velocity.assign(grid.node_count(), 3840.0f);
  for (std::int64_t iy = 0; iy < grid.ny; ++iy) {
    for (std::int64_t ix = 0; ix < 11; ++ix) {
      grid.velocity[grid.index(ix, iy, 16)] = 1800;
      if (ix < 9) grid.velocity[grid.index(ix, iy, 15)] = 1800;
    }
  }
  return grid;
}

/// The narrowest fold of a complex, in degrees: the angle, on the narrower side, between two
/// triangles of one patch that share an edge.
double narrowest_fold_deg(const SurfaceComplex& c) {
  std::map<std::pair<std::uint32_t, std::uint32_t>, std::vector<std::size_t>> by_edge;
  for (std::size_t t = 0; t < c.triangle_count(); ++t) {
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t a = c.triangles[3 * t + k], b = c.triangles[3 * t + (k + 1) % 3];
      by_edge[{std::min(a, b), std::max(a, b)}].push_back(t);
    }
  }
  double narrowest = 180;
  for (const auto& [edge, tris] : by_edge) {
    if (tris.size() != 2 || !(c.sides[tris[0]] == c.sides[tris[1]])) continue;
    std::array<std::uint32_t, 2> apex{};
    for (int i = 0; i < 2; ++i) {
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t v = c.triangles[3 * tris[i] + k];
        if (v != edge.first && v != edge.second) apex[i] = v;
      }
    }
    const auto p = point(c, edge.first), q = point(c, edge.second);
    const auto r = point(c, apex[0]), s = point(c, apex[1]);
    narrowest = std::min(narrowest,
                         std::acos(fold_cos(p.data(), q.data(), r.data(), s.data())) * 180 / kPi);
  }
  return narrowest;
}

TEST(SizedComplex, APinchOutTipStaysOpen) {
  const Grid grid = a_layer_thinning_to_one_node();
  const FineStages stages(grid, 15);  // 30 m in the layer: 1.5 depth spacings, 0.4 lateral ones
  ASSERT_EQ(stages.seg.regions.size(), 2u);
  const SurfaceComplex& fine = stages.fine;
  RemeshOptions options;
  options.max_deviation = 0.75 * grid.dz;  // as the pipeline sets it for this grid
  options.deviation_axis_scale = {4, 4, 1};
  const SurfaceComplex sized = remesh_complex(fine, stages.curves, stages.size, options);
  EXPECT_TRUE(find_self_intersections(sized).empty());
  EXPECT_EQ(check_region_shells(sized, 2), "");
  // The fine tip is rounded (its narrowest fold is 66 degrees); no remeshing step may close it
  // below 15 degrees (detail::kMinFoldDeg), since every tet in a fold is as flat as the fold.
  // Unguarded, the patches' collapses and the interface smoothing closed it to 11.3 degrees.
  const double fine_fold = narrowest_fold_deg(fine);
  ASSERT_GT(fine_fold, 15);
  EXPECT_GE(narrowest_fold_deg(sized), 15);
}

TEST(RepairZones, GrowOnlyWhereCrossingsComeBack) {
  // Pairs of right triangles with unit legs (longest edge sqrt 2) at x = 0, 100 and 1000.
  SurfaceComplex sized;
  for (const double x : {0.0, 100.0, 1000.0}) {
    for (const double z : {0.0, 0.5}) {
      const auto first = static_cast<std::uint32_t>(sized.vertex_count());
      sized.points.insert(sized.points.end(), {x, 0, z, x + 1, 0, z, x, 1, z});
      sized.triangles.insert(sized.triangles.end(), {first, first + 1, first + 2});
      sized.sides.push_back({0, 1});
    }
  }
  const auto pair = [](std::uint32_t place) {
    return TriangleIntersection{2 * place, 2 * place + 1, {}};
  };
  const double longest = std::sqrt(2.0);
  const auto expect_zone = [&](const detail::RepairZone& zone, double x, int level) {
    const double margin = std::ldexp(longest, level);
    const std::array<double, 6> box{x - margin,     -margin,    -margin,
                                    x + 1 + margin, 1 + margin, 0.5 + margin};
    for (int k = 0; k < 6; ++k) EXPECT_DOUBLE_EQ(zone.box[k], box[k]) << "bound " << k;
    EXPECT_EQ(zone.level, level);
  };
  std::vector<detail::RepairZone> zones;
  detail::add_repair_zones(sized, {pair(0), pair(1)}, zones);
  ASSERT_EQ(zones.size(), 2u);
  expect_zone(zones[0], 0, 0);
  expect_zone(zones[1], 100, 0);
  // The place at 0 crosses again, and so does it once more; the one at 1000 is new.
  detail::add_repair_zones(sized, {pair(0), pair(2)}, zones);
  detail::add_repair_zones(sized, {pair(0)}, zones);
  ASSERT_EQ(zones.size(), 5u);
  expect_zone(zones[2], 0, 1);
  expect_zone(zones[3], 1000, 0);
  expect_zone(zones[4], 0, 2);
}

TEST(PatchTask, ATruncatedForeignOrInconsistentBufferIsRejected) {
  const std::unique_ptr<PatchTask> first = largest_patch_task("layers");
  ASSERT_TRUE(first && !first->network.curves.empty() && first->fine_vertex.size() > 2);
  const std::vector<std::uint8_t> bytes = encoded(*first);
  EXPECT_TRUE(decodes(bytes));
  const std::vector<std::uint8_t> truncated(bytes.begin(), bytes.begin() + bytes.size() / 2);
  ByteReader short_in(truncated);
  EXPECT_THROW(decode_patch_task(short_in), std::runtime_error);
  std::vector<std::uint8_t> foreign = bytes;
  foreign[0] ^= 0x5a;  // the format version
  ByteReader foreign_in(foreign);
  EXPECT_THROW(decode_patch_task(foreign_in), std::runtime_error);
  // Indices a worker would follow: a curve vertex beyond the vertices, vertices out of order.
  PatchTask bad_curve = *first;
  bad_curve.network.curves[0][0] = static_cast<std::uint32_t>(bad_curve.fine_vertex.size());
  EXPECT_FALSE(decodes(encoded(bad_curve)));
  PatchTask unordered = *first;
  std::swap(unordered.fine_vertex[0], unordered.fine_vertex[1]);
  EXPECT_FALSE(decodes(encoded(unordered)));
}

TEST(PatchSnapshots, ARunFromASnapshotEqualsOneFromTheFinePatch) {
  const std::unique_ptr<PatchTask> task = largest_patch_task("layers");
  ASSERT_TRUE(task);
  PatchSnapshots snapshots;
  const PatchResult first = remesh_patch(*task, &snapshots);  // leaves its snapshot
  EXPECT_EQ(snapshots.reused(), 0u);
  // A neighbour kept one more curve vertex of this patch: the next run starts from the snapshot.
  PatchTask again = *task;
  std::uint32_t newly_kept = 0;
  for (std::uint32_t v : again.fine.triangles) {
    if (again.network.on_curve[v] && !again.keep[v]) newly_kept = v;
  }
  ASSERT_NE(newly_kept, 0u);
  again.keep[newly_kept] = 1;
  const PatchResult fresh = remesh_patch(again);
  const PatchResult reused = remesh_patch(again, &snapshots);
  EXPECT_EQ(snapshots.reused(), 1u);
  EXPECT_NE(fresh.corners, first.corners);  // the kept vertex changed the patch
  EXPECT_EQ(reused.points, fresh.points);
  EXPECT_EQ(reused.corners, fresh.corners);
  EXPECT_EQ(reused.failed_curve_vertices, fresh.failed_curve_vertices);
}

TEST(Checkers, ReportAFlippedOrMissingTriangleAndAFoldedVertex) {
  const ModelComplex& m = model("wedge");
  SurfaceComplex flipped = m.fine;
  std::swap(flipped.triangles[1], flipped.triangles[2]);
  const SidePair s = flipped.sides[0];
  const std::string problem = check_region_shells(flipped, m.region_count());
  const std::int32_t region = s.below >= 0 ? s.below : s.above;
  EXPECT_NE(problem.find("region " + std::to_string(region)), std::string::npos) << problem;

  SurfaceComplex open = m.fine;
  open.triangles.resize(open.triangles.size() - 3);
  open.sides.pop_back();
  EXPECT_NE(check_region_shells(open, m.region_count()).find("open shell"), std::string::npos);

  // A sized vertex moved onto the centroid of a far triangle: its triangles touch that one.
  SurfaceComplex folded = m.sized;
  const std::uint32_t moved = folded.triangles[0];
  const std::size_t far = folded.triangle_count() / 2;
  for (int k = 0; k < 3; ++k) ASSERT_NE(folded.triangles[3 * far + k], moved);
  std::array<double, 3> centroid{0, 0, 0};
  for (int c = 0; c < 3; ++c) {
    for (int k = 0; k < 3; ++k) centroid[k] += point(folded, folded.triangles[3 * far + c])[k] / 3;
  }
  for (int k = 0; k < 3; ++k) folded.points[3 * moved + k] = centroid[k];
  EXPECT_EQ(check_region_shells(folded, m.region_count()), "");  // topology unchanged
  EXPECT_FALSE(find_self_intersections(folded).empty());
}

INSTANTIATE_TEST_SUITE_P(BuiltinModels, SmallModel,
                         ::testing::Values("layers", "sphere", "wedge", "topo"));

// ---- model window: velocity sampling -----------------------------------------------------------

/// The whole grid as the window of one region.
ModelWindow whole_grid(const Grid& grid, const Segmentation& seg, std::int32_t region) {
  return extract_window(grid, seg.label, region, seg.regions.at(region).v_mean, {0, 0, 0},
                        grid.extent(), 0, nullptr);
}

TEST(ModelWindow, ReturnsTheNodeVelocityAtNodesOfTheRegion) {
  const ModelComplex& m = model("topo");
  std::vector<ModelWindow> windows;
  for (std::size_t r = 0; r < m.seg.regions.size(); ++r) {
    windows.push_back(whole_grid(m.grid, m.seg, static_cast<std::int32_t>(r)));
  }
  int checked = 0;
  for (std::size_t i = 0; i < m.grid.node_count(); i += 7) {
    const std::int32_t region = m.seg.label[i];
    if (region < 0) continue;
    const auto node = m.grid.node_of(i);
    const double p[3] = {node[0] * m.grid.dx, node[1] * m.grid.dy, node[2] * m.grid.dz};
    ASSERT_EQ(windows[region].velocity_at(p), m.grid.velocity[i]) << "node " << i;
    ++checked;
  }
  EXPECT_GT(checked, 1000);
}

TEST(ModelWindow, NeverMixesInTheOtherSideOfAnInterface) {
  const ModelComplex& m = model("layers");
  const std::int32_t top = m.seg.label[m.grid.index(0, 0, 0)];
  const std::int32_t middle = m.seg.label[m.grid.index(0, 0, 15)];
  ASSERT_NE(top, middle);
  for (double x : {0.0, 333.0, 1000.0}) {
    for (double z : {451.0, 474.0, 476.0, 499.0}) {
      const double p[3] = {x, 517.0, z};
      EXPECT_NEAR(whole_grid(m.grid, m.seg, top).velocity_at(p), 1500, 1e-9)
          << "x " << x << " z " << z;
      EXPECT_NEAR(whole_grid(m.grid, m.seg, middle).velocity_at(p), 2500, 1e-9)
          << "x " << x << " z " << z;
    }
  }
}

TEST(ModelWindow, AnAirNodeGivenToTheRegionDoesNotLowerTheVelocity) {
  // One region at 2000 m/s in a 4 x 4 x 4 grid; one of its nodes is air (velocity 0) but carries
  // the region's label, as manifold cleaning can leave it on a topography.
  Grid grid;
  grid.nx = grid.ny = grid.nz = 4;
  grid.dx = grid.dy = grid.dz = 10;
  grid.velocity.assign(grid.node_count(), 2000.0f);
  const std::size_t air = grid.index(1, 1, 1);
  grid.velocity[air] = 0.0f;
  const std::vector<std::int32_t> label(grid.node_count(), 0);
  const ModelWindow w =
      extract_window(grid, label, 0, 2000.0, {0, 0, 0}, grid.extent(), 0, nullptr);
  for (const std::array<double, 3>& p :
       {std::array<double, 3>{10, 10, 10}, {12, 13, 11}, {15, 15, 15}, {5, 10, 10}}) {
    EXPECT_EQ(w.velocity_at(p.data()), 2000.0) << p[0] << " " << p[1] << " " << p[2];
  }
}

TEST(ModelWindow, InterpolatesWithinARegionAndFallsBackToTheNearestNode) {
  // Two regions in a 4 x 4 x 8 grid at 10 m: 1000 + z above z = 35, 3000 + z below.
  Grid grid;
  grid.nx = grid.ny = 4;
  grid.nz = 8;
  grid.dx = grid.dy = grid.dz = 10;
  grid.velocity.resize(grid.node_count());
  for (std::size_t i = 0; i < grid.node_count(); ++i) {
    const double z = grid.node_of(i)[2] * grid.dz;
    grid.velocity[i] = static_cast<float>(z < 35 ? 1000 + z : 3000 + z);
  }
  const Segmentation seg = segment(grid, SegmentationOptions{});
  ASSERT_EQ(seg.regions.size(), 2u);
  const double inside[3] = {15, 15, 12.5};  // between z = 10 and 20: linear in z
  EXPECT_NEAR(whole_grid(grid, seg, 0).velocity_at(inside), 1012.5, 1e-9);
  const double straddling[3] = {15, 15, 36};  // nodes at z = 30 (region 0) and 40 (region 1)
  EXPECT_NEAR(whole_grid(grid, seg, 0).velocity_at(straddling), 1030, 1e-9);
  EXPECT_NEAR(whole_grid(grid, seg, 1).velocity_at(straddling), 3040, 1e-9);
  // No node of region 1 among the 8 around the point: the nearest ones (z = 40) are used.
  const double far_above[3] = {5, 5, 25};
  EXPECT_NEAR(whole_grid(grid, seg, 1).velocity_at(far_above), 3040, 1e-9);
}

TEST(ModelWindow, ASubWindowSamplesExactlyLikeTheWholeGrid) {
  const ModelComplex& m = model("topo");
  const SizeField size(m.grid, SizeOptions{});
  const std::int32_t region =
      m.seg.label[m.grid.index(m.grid.nx / 2, m.grid.ny / 2, m.grid.nz - 1)];
  const ModelWindow whole =
      extract_window(m.grid, m.seg.label, region, 0, {0, 0, 0}, m.grid.extent(), 0, &size);
  const auto e = m.grid.extent();
  const std::array<double, 3> lo{0.3 * e[0], 0.2 * e[1], 0.4 * e[2]},
      hi{0.6 * e[0], 0.5 * e[1], e[2]};
  const ModelWindow part = extract_window(m.grid, m.seg.label, region, 0, lo, hi, 3, &size);
  ASSERT_LT(part.node_count(), whole.node_count() / 4);
  for (int i = 0; i < 2000; ++i) {
    const double p[3] = {lo[0] + (hi[0] - lo[0]) * ((i * 37) % 101) / 100.0,
                         lo[1] + (hi[1] - lo[1]) * ((i * 53) % 97) / 96.0,
                         lo[2] + (hi[2] - lo[2]) * ((i * 71) % 89) / 88.0};
    ASSERT_EQ(part.size_at(p), whole.size_at(p)) << i;
    ASSERT_EQ(part.size_at(p), size.size_at(p[0], p[1], p[2])) << i;
    ASSERT_EQ(part.velocity_at(p), whole.velocity_at(p)) << i;
  }
}

/// Smallest angle (degrees) over the triangles of a complex.
double smallest_angle_deg(const SurfaceComplex& c) {
  double least = 180;
  for (std::size_t t = 0; t < c.triangle_count(); ++t) {
    for (int k = 0; k < 3; ++k) {
      const double* p = &c.points[3 * c.triangles[3 * t + k]];
      const double* q = &c.points[3 * c.triangles[3 * t + (k + 1) % 3]];
      const double* r = &c.points[3 * c.triangles[3 * t + (k + 2) % 3]];
      double u[3], v[3];
      for (int j = 0; j < 3; ++j) u[j] = q[j] - p[j], v[j] = r[j] - p[j];
      const double cosine = (u[0] * v[0] + u[1] * v[1] + u[2] * v[2]) /
                            std::sqrt((u[0] * u[0] + u[1] * u[1] + u[2] * u[2]) *
                                      (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]));
      least = std::min(least, std::acos(cosine) * 180 / M_PI);
    }
  }
  return least;
}

/// A uniform size field of h = velocity / 20 (fmax 5, 4 per wavelength) over a small box.
SizeField uniform_size(float velocity) {
  Grid grid;
  grid.nx = grid.ny = grid.nz = 3;
  grid.dx = grid.dy = grid.dz = 10;
  grid.velocity.assign(grid.node_count(), velocity);
  return SizeField(grid, SizeOptions{});
}

TEST(CurveSlide, MovesAKeptVertexOffItsNeighbourAlongTheFineCurve) {
  // A fine curve of 10 unit edges along x at y = 0.3, z = 1/3 (coordinates a blend would not
  // keep exactly), kept at fine vertices 0, 1 and 10: the sized chord 0-1 is one fine edge, and
  // the triangles on it, up to apexes 4 off the curve on either side, are needles.
  const double y = 0.3, z = 1.0 / 3;
  SurfaceComplex fine;
  CurveNetwork network;
  network.curves.emplace_back();
  for (std::uint32_t i = 0; i <= 10; ++i) {
    fine.points.insert(fine.points.end(), {static_cast<double>(i), y, z});
    network.curves[0].push_back(i);
  }
  network.on_curve.assign(11, 1);
  std::vector<std::uint8_t> keep(11, 0);
  keep[0] = keep[1] = keep[10] = 1;
  SurfaceComplex sized;
  sized.points = {0, y, z, 1, y, z, 10, y, z, 5, y + 4, z, 5, y, z + 4};
  sized.triangles = {0, 1, 3, 1, 2, 3, 1, 0, 4, 2, 1, 4};
  sized.sides = {{0, 1}, {0, 1}, {0, 2}, {0, 2}};
  const double before = smallest_angle_deg(sized);
  ASSERT_LT(before, 15);

  EXPECT_EQ(detail::slide_curve_vertices(sized, fine, network, keep, 3, 0.5), 1u);
  EXPECT_GT(smallest_angle_deg(sized), 35);
  // It stays on the fine curve, between its neighbours; the curve's ends stay where they were.
  EXPECT_GT(sized.points[3], 3);
  EXPECT_LT(sized.points[3], 7);
  EXPECT_EQ(sized.points[4], y);
  EXPECT_EQ(sized.points[5], z);
  EXPECT_EQ(std::vector<double>(sized.points.begin(), sized.points.begin() + 3),
            (std::vector<double>{0, y, z}));
  EXPECT_EQ(std::vector<double>(sized.points.begin() + 6, sized.points.begin() + 9),
            (std::vector<double>{10, y, z}));

  // An apex just past the vertex along the curve: sliding beyond it would fold the triangle
  // (0, 1, apex), so the vertex stays short of it, and no slide lowers the smallest angle.
  SurfaceComplex pinned = sized;
  pinned.points = {0, y, z, 1, y, z, 10, y, z, 1.5, y + 0.2, z, 5, y, z + 4};
  const double pinned_before = smallest_angle_deg(pinned);
  detail::slide_curve_vertices(pinned, fine, network, keep, 3, 0.5);
  EXPECT_LT(pinned.points[3], 1.5);
  EXPECT_GE(smallest_angle_deg(pinned), pinned_before);
}

/// A fine curve of 10 unit edges along x (the fine complex's extent, so y = 0 and z = 0 are box
/// faces) and its curve network, kept at fine vertices 0, 1, 6 and 10.
struct BoxEdgeCurve {
  SurfaceComplex fine;
  CurveNetwork network;
  std::vector<std::uint8_t> keep = std::vector<std::uint8_t>(11, 0);
  BoxEdgeCurve() {
    network.curves.emplace_back();
    for (std::uint32_t i = 0; i <= 10; ++i) {
      fine.points.insert(fine.points.end(), {static_cast<double>(i), 0, 0});
      network.curves[0].push_back(i);
    }
    network.on_curve.assign(11, 1);
    keep[0] = keep[1] = keep[6] = keep[10] = 1;
  }
};

TEST(CurveCollapse, RemovesAKeptVertexOneFineEdgeFromItsNeighbour) {
  // A box edge: a fine curve of 10 unit edges along x, kept at fine vertices 0, 1, 6 and 10,
  // with two flat sheets (in z = 0 and y = 0, the box faces of the fine complex's extent)
  // fanning from it to apexes 4 off the curve: the chord 0-1 is one fine edge, and its two
  // triangles are needles. Vertex 1 goes into vertex 0, taking the needles with it.
  const BoxEdgeCurve curve;
  const auto& [fine, network, keep] = curve;
  SurfaceComplex sized;
  sized.points = {0, 0, 0, 1, 0, 0, 6, 0, 0, 10, 0, 0, 4, 4, 0, 4, 0, 4};
  sized.triangles = {0, 1, 4, 1, 2, 4, 2, 3, 4, 1, 0, 5, 2, 1, 5, 3, 2, 5};
  sized.sides = {{0, 1}, {0, 1}, {0, 1}, {0, 2}, {0, 2}, {0, 2}};
  const double before = smallest_angle_deg(sized);
  ASSERT_LT(before, 15);
  const SizeField size = uniform_size(2000);  // h = 100: no edge is too long
  RemeshOptions options;
  options.max_deviation = 0.5;
  const std::vector<std::uint8_t> none(11, 0);

  SurfaceComplex collapsed = sized;
  std::vector<std::uint8_t> kept = keep;
  const detail::CurveCollapses done =
      detail::collapse_curve_vertices(collapsed, fine, network, kept, none, {}, size, options);
  EXPECT_EQ(done.collapsed, std::vector<std::uint32_t>{1});
  EXPECT_EQ(kept[1], 0);
  EXPECT_EQ(collapsed.vertex_count(), 5u);
  EXPECT_EQ(collapsed.triangle_count(), 4u);
  EXPECT_GT(smallest_angle_deg(collapsed), 25);
  EXPECT_EQ(collapsed.triangles, (std::vector<std::uint32_t>{0, 1, 3, 1, 2, 3, 1, 0, 4, 2, 1, 4}));
  EXPECT_EQ(done.changed, (std::vector<std::uint32_t>{0, 2}));

  // A forbidden vertex stays.
  std::vector<std::uint8_t> forbidden(11, 0);
  forbidden[1] = 1;
  SurfaceComplex pinned = sized;
  kept = keep;
  const auto others =
      detail::collapse_curve_vertices(pinned, fine, network, kept, forbidden, {}, size, options);
  EXPECT_EQ(std::count(others.collapsed.begin(), others.collapsed.end(), 1u), 0);
  EXPECT_EQ(kept[1], 1);

  // Nothing collapses where the new edges would be longer than split_above h, or where the
  // curve would keep no interior vertex.
  for (const auto& [what, small, kept_here] :
       {std::tuple{"too long", 80.0f, keep},  // h = 4
        std::tuple{"last interior", 2000.0f,
                   std::vector<std::uint8_t>{1, 1, 0, 0, 0, 0, 0, 0, 0, 0, 1}}}) {
    SCOPED_TRACE(what);
    SurfaceComplex same = sized;
    std::vector<std::uint8_t> k = kept_here;
    if (std::string(what) == "last interior") {
      same.points = {0, 0, 0, 1, 0, 0, 10, 0, 0, 4, 4, 0, 4, 0, 4};
      same.triangles = {0, 1, 3, 1, 2, 3, 1, 0, 4, 2, 1, 4};
      same.sides.resize(4);
    }
    const SurfaceComplex start = same;
    const SizeField field = uniform_size(small);
    EXPECT_TRUE(detail::collapse_curve_vertices(same, fine, network, k, none, {}, field, options)
                    .collapsed.empty());
    EXPECT_EQ(same.points, start.points);
    EXPECT_EQ(same.triangles, start.triangles);
  }

  // An interface meeting the box face z = 0 at the curve (the second sheet leaves y = 0): a
  // flat one collapses as the box faces do; a bent one, whose new triangle would leave the
  // triangles around the vertex by more than half the deviation bound, does not.
  SurfaceComplex flat = sized;
  flat.points[16] = 1;  // apex 5 to (4, 1, 4)
  kept = keep;
  EXPECT_EQ(
      detail::collapse_curve_vertices(flat, fine, network, kept, none, {}, size, options).collapsed,
      std::vector<std::uint32_t>{1});
  SurfaceComplex bent;
  bent.points = {0, 0, 0, 1, 0, 0, 6, 0, 0, 10, 0, 0, 4, 4, 0, 0.5, 0.5, 3, 5, 3, 0.5};
  bent.triangles = {0, 1, 4, 1, 2, 4, 2, 3, 4, 1, 0, 5, 1, 5, 6, 2, 1, 6, 3, 2, 6};
  bent.sides = {{0, 1}, {0, 1}, {0, 1}, {1, 2}, {1, 2}, {1, 2}, {1, 2}};
  RemeshOptions tight = options;
  tight.max_deviation = 0.3;  // the new triangle (0, 5, 6) passes 0.28 from the old ones
  kept = keep;
  SurfaceComplex bent_tight = bent;
  detail::collapse_curve_vertices(bent_tight, fine, network, kept, none, {}, size, tight);
  EXPECT_EQ(kept[1], 1);
  tight.max_deviation = 1;
  kept = keep;
  EXPECT_EQ(
      detail::collapse_curve_vertices(bent, fine, network, kept, none, {}, size, tight).collapsed,
      std::vector<std::uint32_t>{1});
}

TEST(CurveCollapse, TakesAChordFarBelowTheSizeInTheBoxFacesEvenWhereAnAngleFalls) {
  // The curve of the test above, kept at 0, 1, 6 and 10, with apexes over the chord 0-1: the
  // triangles around vertex 1 are fair, but the chord is a hundredth of h = 100 and would set
  // the time step. Collapsing 1 into 0 lowers the smallest angle (8.3 -> 7.6 deg at x = 6):
  // done in the box faces, whose flips come later; off them, refused.
  const BoxEdgeCurve curve;
  const auto& [fine, network, keep] = curve;
  SurfaceComplex sized;
  sized.points = {0, 0, 0, 1, 0, 0, 6, 0, 0, 10, 0, 0, 0.5, 0.8, 0, 0.5, 0, 0.8};
  sized.triangles = {0, 1, 4, 1, 2, 4, 2, 3, 4, 1, 0, 5, 2, 1, 5, 3, 2, 5};
  sized.sides = {{0, 1}, {0, 1}, {0, 1}, {0, 2}, {0, 2}, {0, 2}};
  const SizeField size = uniform_size(2000);
  RemeshOptions options;
  options.max_deviation = 0.5;
  const std::vector<std::uint8_t> none(11, 0);
  // The smallest angle of the triangles with a corner at `at` (x, 0, 0).
  const auto smallest_angle_at = [](const SurfaceComplex& c, double at) {
    SurfaceComplex around;
    around.points = c.points;
    for (std::size_t t = 0; t < c.triangle_count(); ++t) {
      bool has = false;
      for (int k = 0; k < 3; ++k) {
        const double* p = &c.points[3 * c.triangles[3 * t + k]];
        has = has || (p[0] == at && p[1] == 0 && p[2] == 0);
      }
      if (!has) continue;
      around.triangles.insert(around.triangles.end(), &c.triangles[3 * t], &c.triangles[3 * t + 3]);
      around.sides.push_back(c.sides[t]);
    }
    return smallest_angle_deg(around);
  };
  std::vector<std::uint8_t> kept = keep;
  SurfaceComplex in_box = sized;
  EXPECT_EQ(detail::collapse_curve_vertices(in_box, fine, network, kept, none, {}, size, options)
                .collapsed,
            std::vector<std::uint32_t>{1});
  EXPECT_LT(smallest_angle_at(in_box, 0), smallest_angle_at(sized, 1));

  SurfaceComplex off_box = sized;
  off_box.points[16] = 0.3;  // apex 5 to (0.5, 0.3, 0.8): the second sheet leaves y = 0
  kept = keep;
  detail::collapse_curve_vertices(off_box, fine, network, kept, none, {}, size, options);
  EXPECT_EQ(kept[1], 1);
}

/// A hexagonal fan in the plane z = 0.3 (off the box faces): centre vertex 0 at (cx, 0, z),
/// ring vertices 1..6 on the unit circle at z + lift (alternately up and down) and its six
/// triangles, all on one side pair.
SurfaceComplex hexagon_fan(double cx, double lift) {
  SurfaceComplex fan;
  const double z = 0.3;
  fan.points = {cx, 0, z};
  for (int i = 0; i < 6; ++i) {
    fan.points.insert(fan.points.end(), {std::cos(i * M_PI / 3), std::sin(i * M_PI / 3),
                                         z + (i % 2 == 0 ? lift : -lift)});
  }
  for (std::uint32_t i = 0; i < 6; ++i) {
    fan.triangles.insert(fan.triangles.end(), {0, 1 + i, 1 + (i + 1) % 6});
    fan.sides.push_back({1, 2});
  }
  return fan;
}

TEST(InterfaceSmoothing, MovesAnInnerVertexOnItsTrianglesAndLeavesTheRim) {
  const std::array<double, 6> box{-10, -10, -10, 10, 10, 10};
  // Flat: the centre goes to the middle, in the plane; the rim (edges of one triangle) stays.
  SurfaceComplex flat = hexagon_fan(0.8, 0);
  ASSERT_LT(smallest_angle_deg(flat), 20);
  const SurfaceComplex start = flat;
  EXPECT_EQ(detail::smooth_interface_vertices(flat, box, 0.1, 3).size(), 6u);
  EXPECT_NEAR(flat.points[0], 0, 1e-9);
  EXPECT_NEAR(flat.points[1], 0, 1e-9);
  EXPECT_NEAR(flat.points[2], 0.3, 1e-12);
  EXPECT_GT(smallest_angle_deg(flat), 55);
  EXPECT_EQ(std::vector<double>(flat.points.begin() + 3, flat.points.end()),
            std::vector<double>(start.points.begin() + 3, start.points.end()));

  // Bent (the rim up and down by 0.05): a move changes the surface; with room for it the centre
  // moves, with none it stays.
  SurfaceComplex bent = hexagon_fan(0.8, 0.05);
  const double bent_before = smallest_angle_deg(bent);
  EXPECT_TRUE(detail::smooth_interface_vertices(bent, box, 1e-6, 3).empty());
  EXPECT_EQ(bent.points, hexagon_fan(0.8, 0.05).points);
  EXPECT_FALSE(detail::smooth_interface_vertices(bent, box, 0.5, 3).empty());
  EXPECT_GT(smallest_angle_deg(bent), bent_before);

  // A vertex with a coordinate on the box stays: the box faces have their own pass.
  SurfaceComplex on_box = hexagon_fan(0.8, 0);
  const std::array<double, 6> touching{-10, -10, 0.3, 10, 10, 10};  // z = 0.3 is a box face
  EXPECT_TRUE(detail::smooth_interface_vertices(on_box, touching, 0.1, 3).empty());
}

TEST(BoxFaces, FlipsTheLongDiagonalAndSmoothsAnInnerVertexWithinTheFace) {
  const std::array<double, 6> box{0, 0, 0, 10, 10, 10};  // the face z = 0 among them
  // A thin rhombus split along its long diagonal: flipped to the short one.
  SurfaceComplex rhombus;
  rhombus.points = {0, 5, 0, 10, 5, 0, 5, 6, 0, 5, 4, 0};  // a, b, c, d
  rhombus.triangles = {0, 1, 2, 1, 0, 3};
  rhombus.sides = {{0, -3}, {0, -3}};
  const double before = smallest_angle_deg(rhombus);
  EXPECT_EQ(detail::improve_box_faces(rhombus, box, 4), (std::vector<std::uint32_t>{0, 1}));
  EXPECT_EQ(rhombus.triangles, (std::vector<std::uint32_t>{2, 0, 3, 3, 1, 2}));
  EXPECT_GT(smallest_angle_deg(rhombus), 1.9 * before);  // 11.3 -> 22.6 deg
  // Not where the two triangles lie on different side pairs (a curve) or off the box faces.
  for (const bool curve : {true, false}) {
    SurfaceComplex kept = rhombus;
    kept.triangles = {0, 1, 2, 1, 0, 3};
    if (curve) kept.sides[1] = {0, -4};
    if (!curve) {
      for (int v = 0; v < 4; ++v) kept.points[3 * v + 2] = 1;
    }
    const SurfaceComplex start = kept;
    EXPECT_TRUE(detail::improve_box_faces(kept, box, 4).empty());
    EXPECT_EQ(kept.triangles, start.triangles);
  }

  // A square face patch with its inner vertex off centre: it moves to the centre, within the
  // face (z stays exactly 0); the patch's rim stays.
  SurfaceComplex square;
  square.points = {0, 0, 0, 10, 0, 0, 10, 10, 0, 0, 10, 0, 1, 1.5, 0};
  square.triangles = {0, 1, 4, 1, 2, 4, 2, 3, 4, 3, 0, 4};
  square.sides.assign(4, {1, -3});
  const SurfaceComplex start = square;
  EXPECT_EQ(detail::improve_box_faces(square, box, 4).size(), 4u);
  EXPECT_EQ(square.triangles, start.triangles);
  EXPECT_EQ(std::vector<double>(square.points.begin(), square.points.begin() + 12),
            std::vector<double>(start.points.begin(), start.points.begin() + 12));
  EXPECT_EQ(square.points[12], 5);
  EXPECT_EQ(square.points[13], 5);
  EXPECT_EQ(square.points[14], 0);
  EXPECT_GT(smallest_angle_deg(square), 44.9);
}

}  // namespace
}  // namespace seistet::interfaces
