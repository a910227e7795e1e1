// SPDX-License-Identifier: AGPL-3.0-or-later
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "quality/quality.h"

namespace seistet::quality {
namespace {

const double kRegularDihedral = std::acos(1.0 / 3.0) * 180 / M_PI;               // 70.5288 degrees
const double kCornerSmallDihedral = std::acos(1 / std::sqrt(3.0)) * 180 / M_PI;  // 54.7356

TetShape shape_of(const std::array<std::array<double, 3>, 4>& corners) {
  return tet_shape({corners[0].data(), corners[1].data(), corners[2].data(), corners[3].data()});
}

// Regular tet of edge 2 sqrt(2), positively oriented.
const std::array<std::array<double, 3>, 4> kRegular = {
    {{1, 1, 1}, {1, -1, -1}, {-1, -1, 1}, {-1, 1, -1}}};
const std::array<std::array<double, 3>, 4> kRightCorner = {
    {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}}};

void expect_finite_or_inf(const TetShape& shape) {
  for (double value : {shape.volume, shape.min_dihedral, shape.max_dihedral, shape.inradius,
                       shape.circumradius, shape.radius_ratio, shape.aspect_ratio, shape.mean_edge})
    EXPECT_FALSE(std::isnan(value));
}

// Appends a tet, swapping two corners if needed so that it is positively oriented.
void add_positive_tet(TetMesh& mesh, std::array<std::uint64_t, 4> tet) {
  const double* c = mesh.coords.data();
  if (tet_shape({c + 3 * tet[0], c + 3 * tet[1], c + 3 * tet[2], c + 3 * tet[3]}).volume < 0)
    std::swap(tet[2], tet[3]);
  mesh.tets.insert(mesh.tets.end(), tet.begin(), tet.end());
}

// Unit cube corners, vertex index x + 2 y + 4 z.
TetMesh unit_cube_vertices() {
  TetMesh mesh;
  for (int i = 0; i < 8; ++i)
    mesh.coords.insert(mesh.coords.end(), {double(i & 1), double((i >> 1) & 1), double(i >> 2)});
  return mesh;
}

// One regular tet of unit edge, positively oriented, repeated `copies` times on the same vertices.
TetMesh unit_regular_tets(int copies) {
  TetMesh mesh;
  const double h = std::sqrt(3.0) / 2, height = std::sqrt(2.0 / 3.0);
  mesh.coords = {0, 0, 0, 1, 0, 0, 0.5, h, 0, 0.5, h / 3, height};
  for (int t = 0; t < copies; ++t) mesh.tets.insert(mesh.tets.end(), {0, 1, 2, 3});
  return mesh;
}

TEST(TetShape, RegularTet) {
  const TetShape shape = shape_of(kRegular);
  const double edge = 2 * std::sqrt(2.0);
  EXPECT_NEAR(shape.volume, 8.0 / 3.0, 1e-12);
  EXPECT_NEAR(shape.min_dihedral, kRegularDihedral, 1e-9);
  EXPECT_NEAR(shape.max_dihedral, kRegularDihedral, 1e-9);
  EXPECT_NEAR(shape.min_dihedral, 70.5288, 1e-4);
  EXPECT_NEAR(shape.inradius, edge / std::sqrt(24.0), 1e-12);
  EXPECT_NEAR(shape.circumradius, edge * std::sqrt(6.0) / 4, 1e-12);
  EXPECT_NEAR(shape.radius_ratio, 1, 1e-12);
  EXPECT_NEAR(shape.aspect_ratio, 1, 1e-12);
  EXPECT_NEAR(shape.mean_edge, edge, 1e-12);
}

TEST(TetShape, RightCornerTet) {
  const TetShape shape = shape_of(kRightCorner);
  EXPECT_NEAR(shape.volume, 1.0 / 6.0, 1e-15);
  EXPECT_NEAR(shape.min_dihedral, kCornerSmallDihedral, 1e-9);
  EXPECT_NEAR(shape.min_dihedral, 54.7356, 1e-4);
  EXPECT_NEAR(shape.max_dihedral, 90, 1e-9);
  EXPECT_NEAR(shape.circumradius, std::sqrt(3.0) / 2, 1e-12);
  // 3 V / (three unit right triangles + the sqrt(3)/2 hypotenuse face).
  const double inradius = 0.5 / (1.5 + std::sqrt(3.0) / 2);
  EXPECT_NEAR(shape.inradius, inradius, 1e-12);
  EXPECT_NEAR(shape.radius_ratio, 3 * inradius / (std::sqrt(3.0) / 2), 1e-12);
  EXPECT_NEAR(shape.aspect_ratio, (std::sqrt(3.0) / 2) / (3 * inradius), 1e-12);
  EXPECT_NEAR(shape.mean_edge, (3 + 3 * std::sqrt(2.0)) / 6, 1e-12);
}

TEST(TetShape, InvertedTetHasNegativeVolumeAndTheSameShape) {
  const TetShape positive = shape_of(kRightCorner);
  const TetShape inverted =
      shape_of({kRightCorner[0], kRightCorner[2], kRightCorner[1], kRightCorner[3]});
  EXPECT_NEAR(inverted.volume, -1.0 / 6.0, 1e-15);
  EXPECT_NEAR(inverted.min_dihedral, positive.min_dihedral, 1e-12);
  EXPECT_NEAR(inverted.max_dihedral, positive.max_dihedral, 1e-12);
  EXPECT_NEAR(inverted.inradius, positive.inradius, 1e-15);
  EXPECT_NEAR(inverted.circumradius, positive.circumradius, 1e-12);
}

TEST(TetShape, FlatTetGivesNoNaN) {
  const TetShape shape = shape_of({{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}}});
  expect_finite_or_inf(shape);
  EXPECT_EQ(shape.volume, 0);
  EXPECT_EQ(shape.inradius, 0);
  EXPECT_EQ(shape.radius_ratio, 0);
  EXPECT_TRUE(std::isinf(shape.aspect_ratio));
  EXPECT_TRUE(std::isinf(shape.circumradius));
  EXPECT_NEAR(shape.min_dihedral, 0, 1e-6);
  EXPECT_NEAR(shape.max_dihedral, 180, 1e-6);
}

TEST(TetShape, CollapsedTetGivesNoNaN) {
  const TetShape point = shape_of({{{2, 3, 4}, {2, 3, 4}, {2, 3, 4}, {2, 3, 4}}});
  expect_finite_or_inf(point);
  EXPECT_EQ(point.min_dihedral, 0);
  EXPECT_EQ(point.radius_ratio, 0);
  EXPECT_TRUE(std::isinf(point.aspect_ratio));
  const TetShape needle = shape_of({{{0, 0, 0}, {1, 0, 0}, {2, 0, 0}, {3, 0, 0}}});
  expect_finite_or_inf(needle);
  EXPECT_EQ(needle.radius_ratio, 0);
}

TEST(Assess, CubeInSixTets) {
  TetMesh mesh = unit_cube_vertices();
  // Kuhn split: one tet per monotone path 0 -> 7 along the axes.
  const std::uint64_t axis_bit[3] = {1, 2, 4};
  const int orders[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  for (const auto& order : orders) {
    const std::uint64_t first = axis_bit[order[0]], second = first + axis_bit[order[1]];
    add_positive_tet(mesh, {0, first, second, 7});
  }
  const QualityReport report = assess(mesh);
  EXPECT_EQ(report.tets, 6u);
  EXPECT_EQ(report.vertices, 8u);
  EXPECT_NEAR(report.volume, 1, 1e-12);
  EXPECT_EQ(report.inverted_tets, 0u);
  EXPECT_TRUE(report.tets_per_region.empty());
}

TEST(Assess, CubeInFiveTetsWithRegions) {
  TetMesh mesh = unit_cube_vertices();
  add_positive_tet(mesh, {0, 1, 2, 4});
  add_positive_tet(mesh, {1, 2, 4, 7});  // the regular middle tet
  add_positive_tet(mesh, {3, 1, 2, 7});
  add_positive_tet(mesh, {5, 1, 4, 7});
  add_positive_tet(mesh, {6, 2, 4, 7});
  mesh.region = {5, 9, -2, 5, 5};
  const QualityReport report = assess(mesh);
  EXPECT_NEAR(report.volume, 1, 1e-12);
  EXPECT_EQ(report.inverted_tets, 0u);
  EXPECT_EQ(report.sliver_tets, 0u);
  using RegionCount = std::pair<std::int32_t, std::uint64_t>;
  EXPECT_EQ(report.tets_per_region, (std::vector<RegionCount>{{-2, 1}, {5, 3}, {9, 1}}));
  EXPECT_NEAR(report.dihedral.min, kCornerSmallDihedral, 1e-9);
  EXPECT_NEAR(report.dihedral.mean, (4 * kCornerSmallDihedral + kRegularDihedral) / 5, 1e-9);
  EXPECT_NEAR(report.dihedral.max, 90, 1e-9);
  EXPECT_NEAR(report.radius_ratio.max, 1, 1e-12);
  EXPECT_NEAR(report.aspect_ratio.min, 1, 1e-12);
  EXPECT_GT(report.aspect_ratio.max, 1);
}

TEST(Assess, CountsInvertedAndDegenerateTets) {
  TetMesh mesh;
  mesh.coords = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 1, 1, 0};
  mesh.tets = {0, 1, 2, 3,   // positive
               0, 2, 1, 3,   // inverted
               0, 1, 4, 2};  // flat
  const QualityReport report = assess(mesh);
  EXPECT_EQ(report.inverted_tets, 2u);
  EXPECT_EQ(report.sliver_tets, 1u);
  EXPECT_NEAR(report.volume, 0, 1e-15);
  EXPECT_NEAR(report.dihedral.min, 0, 1e-6);
  EXPECT_EQ(report.radius_ratio.min, 0);
  EXPECT_TRUE(std::isinf(report.aspect_ratio.max));
  EXPECT_FALSE(std::isnan(report.dihedral.mean));
  // Infinite figures become null, the text still parses.
  EXPECT_TRUE(nlohmann::json::parse(to_json(report)).at("aspect_ratio").at("max").is_null());
}

TEST(Assess, SizeRatioPercentilesAreNearestRank) {
  // 100 unit-edge tets, targets chosen so the ratios are 0.01 .. 1.00 in scrambled order.
  TetMesh mesh = unit_regular_tets(100);
  for (int t = 0; t < 100; ++t) mesh.target_size.push_back(100.0f / float((t * 37) % 100 + 1));
  const QualityReport report = assess(mesh);
  EXPECT_NEAR(report.size_ratio_min, 0.01, 1e-6);
  EXPECT_NEAR(report.size_ratio_p01, 0.01, 1e-6);
  EXPECT_NEAR(report.size_ratio_p50, 0.50, 1e-6);
  EXPECT_NEAR(report.size_ratio_p99, 0.99, 1e-6);
  EXPECT_NEAR(report.size_ratio_max, 1.00, 1e-6);

  // n = 7, ratios 1 .. 7: ranks ceil(0.07) = 1, ceil(3.5) = 4, ceil(6.93) = 7.
  TetMesh seven = unit_regular_tets(7);
  seven.target_size = {1 / 4.0f, 1 / 7.0f, 1.0f, 1 / 5.0f, 1 / 2.0f, 1 / 6.0f, 1 / 3.0f};
  const QualityReport small = assess(seven);
  EXPECT_NEAR(small.size_ratio_p01, 1, 1e-6);
  EXPECT_NEAR(small.size_ratio_p50, 4, 1e-6);
  EXPECT_NEAR(small.size_ratio_p99, 7, 1e-6);
}

TEST(Assess, WithoutTargetsSizeFiguresAreZero) {
  TetMesh mesh = unit_regular_tets(3);
  mesh.velocity = {1500, 1500, 1500};
  const QualityReport report = assess(mesh);
  EXPECT_EQ(report.size_ratio_p50, 0);
  EXPECT_EQ(report.size_ratio_max, 0);
  EXPECT_EQ(report.cfl_efficiency, 0);
}

TEST(Assess, CflEfficiencyOfRegularTetOfTargetSizeIsOne) {
  TetMesh mesh = unit_regular_tets(1);
  mesh.velocity = {1500};
  mesh.target_size = {1};
  EXPECT_NEAR(assess(mesh).cfl_efficiency, 1, 1e-12);
}

TEST(Assess, CflEfficiencyComparesTheTwoSmallestTimeSteps) {
  // Achieved: min(r/1000, r/3000) = r/3000. Ideal: r_regular * min(1/1000, 2/3000) = r/1500.
  TetMesh mesh = unit_regular_tets(2);
  mesh.velocity = {1000, 3000};
  mesh.target_size = {1, 2};
  EXPECT_NEAR(assess(mesh).cfl_efficiency, 0.5, 1e-12);
  mesh.velocity = {1000, 0};  // no velocity: left out
  EXPECT_NEAR(assess(mesh).cfl_efficiency, 1, 1e-12);
}

TEST(Assess, WorstDihedralIsLocatedInModelCoordinates) {
  TetMesh mesh = unit_regular_tets(1);
  mesh.origin = {1000, 2000, 3000};
  mesh.coords.insert(mesh.coords.end(), {10, 10, 10, 11, 10, 10, 10, 11, 10, 10, 10, 11});
  mesh.tets.insert(mesh.tets.end(), {4, 5, 6, 7});
  const QualityReport report = assess(mesh);
  EXPECT_NEAR(report.worst_dihedral_at[0], 1010.25, 1e-9);
  EXPECT_NEAR(report.worst_dihedral_at[1], 2010.25, 1e-9);
  EXPECT_NEAR(report.worst_dihedral_at[2], 3010.25, 1e-9);
}

TEST(Assess, EmptyMeshGivesZeros) {
  const QualityReport report = assess(TetMesh{});
  EXPECT_EQ(report.tets, 0u);
  EXPECT_EQ(report.dihedral.min, 0);
  EXPECT_EQ(report.aspect_ratio.max, 0);
  EXPECT_EQ(report.volume, 0);
  EXPECT_EQ(nlohmann::json::parse(to_json(report)).at("tets"), 0);
}

TEST(Assess, RejectsInconsistentMeshes) {
  TetMesh mesh = unit_regular_tets(2);
  mesh.region = {1};
  EXPECT_THROW(assess(mesh), std::invalid_argument);
  mesh.region.clear();
  mesh.tets[5] = 4;
  EXPECT_THROW(assess(mesh), std::invalid_argument);
}

TEST(Report, JsonHasTheKeys) {
  TetMesh mesh = unit_regular_tets(2);
  mesh.region = {3, 1};
  mesh.velocity = {2000, 2000};
  mesh.target_size = {1, 1};
  const nlohmann::json json = nlohmann::json::parse(to_json(assess(mesh)));
  EXPECT_EQ(json.at("tets"), 2);
  EXPECT_EQ(json.at("vertices"), 4);
  ASSERT_EQ(json.at("tets_per_region").size(), 2u);
  EXPECT_EQ(json.at("tets_per_region")[0].at("region"), 1);
  EXPECT_EQ(json.at("tets_per_region")[0].at("tets"), 1);
  EXPECT_EQ(json.at("tets_per_region")[1].at("region"), 3);
  EXPECT_NEAR(json.at("volume").get<double>(), 2 / (6 * std::sqrt(2.0)), 1e-12);
  EXPECT_EQ(json.at("inverted_tets"), 0);
  EXPECT_EQ(json.at("sliver_tets"), 0);
  for (const char* key : {"dihedral_deg", "aspect_ratio", "radius_ratio"})
    for (const char* statistic : {"min", "mean", "max"})
      EXPECT_TRUE(json.at(key).contains(statistic)) << key << "." << statistic;
  EXPECT_NEAR(json.at("dihedral_deg").at("min").get<double>(), kRegularDihedral, 1e-9);
  for (const char* statistic : {"min", "p01", "p50", "p99", "max"})
    EXPECT_NEAR(json.at("size_ratio").at(statistic).get<double>(), 1, 1e-12) << statistic;
  EXPECT_NEAR(json.at("cfl_efficiency").get<double>(), 1, 1e-12);
  EXPECT_EQ(json.at("worst_dihedral_at").size(), 3u);
}

TEST(Report, SummaryIsAFewLines) {
  TetMesh mesh = unit_regular_tets(1);
  mesh.velocity = {1500};
  mesh.target_size = {1};
  const std::string text = summary(assess(mesh));
  const auto lines = std::count(text.begin(), text.end(), '\n');
  EXPECT_GE(lines, 4);
  EXPECT_LE(lines, 6);
  EXPECT_NE(text.find("tets 1"), std::string::npos) << text;
  EXPECT_NE(text.find("dihedral"), std::string::npos) << text;
  EXPECT_NE(text.find("CFL efficiency: 1.000"), std::string::npos) << text;
}

// ---- combine ---------------------------------------------------------------------------------

/// The tets [first, last) of `mesh` as a mesh of their own (same vertices).
TetMesh part_of(const TetMesh& mesh, std::size_t first, std::size_t last) {
  TetMesh part;
  part.coords = mesh.coords;
  part.tets.assign(mesh.tets.begin() + 4 * first, mesh.tets.begin() + 4 * last);
  part.region.assign(mesh.region.begin() + first, mesh.region.begin() + last);
  part.velocity.assign(mesh.velocity.begin() + first, mesh.velocity.begin() + last);
  part.target_size.assign(mesh.target_size.begin() + first, mesh.target_size.begin() + last);
  return part;
}

TEST(Combine, PartsGiveTheWholeMeshFiguresPercentilesToABin) {
  // Six tets of the unit cube (Kuhn split) with varied targets, velocities and regions.
  TetMesh mesh = unit_cube_vertices();
  for (const auto& t : std::vector<std::array<std::uint64_t, 4>>{
           {0, 1, 3, 7}, {0, 1, 5, 7}, {0, 2, 3, 7}, {0, 2, 6, 7}, {0, 4, 5, 7}, {0, 4, 6, 7}}) {
    add_positive_tet(mesh, t);
  }
  mesh.region = {0, 0, 1, 1, 2, 2};
  mesh.velocity = {1500, 1600, 2000, 2100, 3000, 3500};
  mesh.target_size = {1.0f, 1.2f, 0.8f, 1.5f, 2.0f, 0.9f};
  const QualityReport whole = assess(mesh);
  const QualityReport parts = combine({assess(part_of(mesh, 0, 1)), assess(part_of(mesh, 1, 4)),
                                       QualityReport{}, assess(part_of(mesh, 4, 6))});
  EXPECT_EQ(parts.tets, whole.tets);
  EXPECT_EQ(parts.tets_per_region, whole.tets_per_region);
  EXPECT_NEAR(parts.volume, 1.0, 1e-12);
  EXPECT_EQ(parts.dihedral.min, whole.dihedral.min);
  EXPECT_EQ(parts.dihedral.max, whole.dihedral.max);
  EXPECT_NEAR(parts.dihedral.mean, whole.dihedral.mean, 1e-12);
  EXPECT_NEAR(parts.aspect_ratio.mean, whole.aspect_ratio.mean, 1e-12);
  EXPECT_EQ(parts.radius_ratio.min, whole.radius_ratio.min);
  EXPECT_EQ(parts.size_ratio_min, whole.size_ratio_min);
  EXPECT_EQ(parts.size_ratio_max, whole.size_ratio_max);
  const double bin = std::exp2(1.0 / kRatioBinsPerOctave);
  for (const auto& [combined, exact] : {std::pair{parts.size_ratio_p01, whole.size_ratio_p01},
                                        std::pair{parts.size_ratio_p50, whole.size_ratio_p50},
                                        std::pair{parts.size_ratio_p99, whole.size_ratio_p99}}) {
    EXPECT_LE(combined, exact * bin);
    EXPECT_GE(combined, exact / bin);
  }
  EXPECT_DOUBLE_EQ(parts.cfl_efficiency, whole.cfl_efficiency);
  EXPECT_EQ(parts.worst_dihedral_at, whole.worst_dihedral_at);
  EXPECT_EQ(combine({}).tets, 0u);
}

}  // namespace
}  // namespace seistet::quality
