// SPDX-License-Identifier: AGPL-3.0-or-later
// The whole mesher on the small built-in models: validity, volumes, interfaces, quality and
// determinism of the final mesh.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "core/errors.h"
#include "merge/merge.h"
#include "models/builtin_models.h"
#include "pipeline/pipeline.h"

namespace seistet {
namespace {

constexpr double kPi = 3.14159265358979323846;

MeshResult run(const std::string& name, int threads) {
  MeshOptions options;
  options.check = true;
  options.threads = threads;
  StageLog log(true);
  return mesh_model(models::make_builtin_model(name), options, log);
}

/// One checked run per model (2 threads), shared by the tests of this process.
const MeshResult& result(const std::string& name) {
  static std::map<std::string, std::unique_ptr<MeshResult>> cache;
  auto& entry = cache[name];
  if (!entry) entry = std::make_unique<MeshResult>(run(name, 2));
  return *entry;
}

double signed_volume(const TetMesh& mesh, std::size_t t) {
  const std::uint64_t* v = &mesh.tets[4 * t];
  double u[3][3];
  for (int c = 0; c < 3; ++c) {
    for (int k = 0; k < 3; ++k) u[c][k] = mesh.coords[3 * v[c + 1] + k] - mesh.coords[3 * v[0] + k];
  }
  return (u[0][0] * (u[1][1] * u[2][2] - u[1][2] * u[2][1]) -
          u[0][1] * (u[1][0] * u[2][2] - u[1][2] * u[2][0]) +
          u[0][2] * (u[1][0] * u[2][1] - u[1][1] * u[2][0])) /
         6.0;
}

std::array<double, 3> centroid(const TetMesh& mesh, std::size_t t) {
  std::array<double, 3> c{0, 0, 0};
  for (int k = 0; k < 4; ++k) {
    for (int j = 0; j < 3; ++j) c[j] += mesh.coords[3 * mesh.tets[4 * t + k] + j] / 4;
  }
  return c;
}

double box_volume(const std::string& name) {
  const auto e = models::make_builtin_model(name).extent();
  return e[0] * e[1] * e[2];
}

/// FNV-1a over the bytes of a vector.
template <typename T>
std::uint64_t fnv1a(const std::vector<T>& data, std::uint64_t hash = 1469598103934665603ull) {
  const auto* bytes = reinterpret_cast<const unsigned char*>(data.data());
  for (std::size_t i = 0; i < data.size() * sizeof(T); ++i) {
    hash = (hash ^ bytes[i]) * 1099511628211ull;
  }
  return hash;
}

std::uint64_t mesh_hash(const TetMesh& m) {
  return fnv1a(m.target_size, fnv1a(m.velocity, fnv1a(m.region, fnv1a(m.tets, fnv1a(m.coords)))));
}

/// Depth of the topo model's free surface (air above).
double topo_surface(double x, double y) {
  return 200 + 60 * std::sin(2 * kPi * x / 1500) + 40 * std::cos(2 * kPi * y / 1000);
}

class SmallModel : public ::testing::TestWithParam<std::string> {};

TEST_P(SmallModel, MeshIsConformingAndPositivelyOriented) {
  const MeshResult& r = result(GetParam());
  ASSERT_GT(r.mesh.tet_count(), 1000u);
  EXPECT_TRUE(r.conformity.ok()) << r.conformity.describe();
  const merge::ConformityReport again = merge::check_conformity(r.mesh);
  EXPECT_TRUE(again.ok()) << again.describe();
  EXPECT_EQ(r.quality.inverted_tets, 0u);
  ASSERT_EQ(r.mesh.region.size(), r.mesh.tet_count());
  ASSERT_EQ(r.mesh.velocity.size(), r.mesh.tet_count());
  ASSERT_EQ(r.mesh.target_size.size(), r.mesh.tet_count());
}

TEST_P(SmallModel, MeshVolumeEqualsTheShellVolumes) {
  const MeshResult& r = result(GetParam());
  double volume = 0;
  for (std::size_t t = 0; t < r.mesh.tet_count(); ++t) volume += signed_volume(r.mesh, t);
  double shells = 0;
  for (const RegionSummary& s : r.regions) {
    shells += s.shell_volume;
    EXPECT_NEAR(s.mesh_volume, s.shell_volume, 1e-9 * s.shell_volume) << "region " << s.id;
  }
  EXPECT_NEAR(volume, shells, 1e-9 * shells);
  if (GetParam() != "topo") {  // box models: the whole node box
    EXPECT_NEAR(volume, box_volume(GetParam()), 1e-9 * box_volume(GetParam()));
  }
}

TEST_P(SmallModel, TetsMeetQualityAndSizeTargets) {
  const quality::QualityReport& q = result(GetParam()).quality;
  EXPECT_GE(q.dihedral.min, 5.0);
  EXPECT_GE(q.size_ratio_p50, 0.85);
  EXPECT_LE(q.size_ratio_p50, 1.15);
  EXPECT_LE(q.size_ratio_p99, 1.5);
}

TEST_P(SmallModel, TetVelocitiesStayInTheirRegionsRange) {
  const MeshResult& r = result(GetParam());
  std::vector<std::uint64_t> tets(r.regions.size(), 0);
  for (std::size_t t = 0; t < r.mesh.tet_count(); ++t) {
    const std::int32_t region = r.mesh.region[t];
    ASSERT_GE(region, 0);
    ASSERT_LT(region, static_cast<std::int32_t>(r.regions.size()));
    ++tets[region];
    const RegionSummary& s = r.regions[region];
    EXPECT_GE(r.mesh.velocity[t], s.v_min) << "tet " << t << " of region " << region;
    EXPECT_LE(r.mesh.velocity[t], s.v_max) << "tet " << t << " of region " << region;
  }
  for (const RegionSummary& s : r.regions) EXPECT_EQ(tets[s.id], s.tets) << "region " << s.id;
}

TEST_P(SmallModel, EveryStageIsRecorded) {
  std::vector<std::string> names;
  for (const StageRecord& s : result(GetParam()).stages) names.push_back(s.name);
  const std::vector<std::string> expected = {
      "size field", "segmentation", "thickness", "blocks",   "interfaces",
      "surfaces",   "volume",       "merge",     "time step"};
  EXPECT_EQ(names, expected);
}

// lambda_max of M^-1 K lies between max_i K_ii / M_i (the Rayleigh quotient of a unit vector)
// and the largest eigenvalue of one element's own K_e against its lumped M_e (Irons and
// Treharne): both from the corner coordinates alone, independently of the Lanczos solver.
TEST_P(SmallModel, TimeStepLiesWithinItsBoundsAndNamesItsMode) {
  const MeshResult& r = result(GetParam());
  const TetMesh& m = r.mesh;
  std::vector<double> diagonal(m.vertex_count(), 0.0), mass(m.vertex_count(), 0.0);
  double element_bound = 0;
  for (std::size_t t = 0; t < m.tet_count(); ++t) {
    Eigen::Matrix<double, 3, 4> p;
    for (int c = 0; c < 4; ++c)
      for (int k = 0; k < 3; ++k) p(k, c) = m.coords[3 * m.tets[4 * t + c] + k];
    Eigen::Matrix3d edges;
    for (int c = 0; c < 3; ++c) edges.col(c) = p.col(c + 1) - p.col(0);
    const double volume = std::abs(edges.determinant()) / 6;
    // Gradients of the barycentric coordinates: rows of the inverse, and minus their sum.
    const Eigen::Matrix3d inverse = edges.inverse();
    Eigen::Matrix<double, 4, 3> gradient;
    gradient.row(0) = -inverse.colwise().sum();
    gradient.bottomRows(3) = inverse;
    const Eigen::Matrix4d k = volume * gradient * gradient.transpose();
    const double lumped = volume / (4.0 * m.velocity[t] * m.velocity[t]);
    element_bound = std::max(element_bound, Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d>(k)
                                                    .eigenvalues()
                                                    .maxCoeff() /
                                                lumped);
    for (int c = 0; c < 4; ++c) {
      diagonal[m.tets[4 * t + c]] += k(c, c);
      mass[m.tets[4 * t + c]] += lumped;
    }
  }
  double rayleigh_bound = 0;
  for (std::size_t i = 0; i < mass.size(); ++i)
    rayleigh_bound = std::max(rayleigh_bound, diagonal[i] / mass[i]);
  const quality::TimeStepReport& step = r.time_step;
  EXPECT_TRUE(step.converged);
  EXPECT_LE(step.dt_stable, 2 / std::sqrt(rayleigh_bound) * (1 + 1e-9));
  EXPECT_GE(step.dt_stable, 2 / std::sqrt(element_bound) * (1 - 1e-9));
  EXPECT_GT(step.dt_ratio, 0.05);
  EXPECT_LT(step.dt_ratio, 1);
  EXPECT_NEAR(step.work_ratio, step.vertex_ratio / step.dt_ratio, 1e-9 * step.work_ratio);
  // The named vertex: its position and its tets.
  ASSERT_LT(step.mode_vertex, m.vertex_count());
  std::uint64_t around = 0;
  double target_ratio = 1e300;
  const MeshOptions defaults;
  for (std::size_t c = 0; c < m.tets.size(); ++c) {
    if (m.tets[c] != step.mode_vertex) continue;
    ++around;
    const std::size_t t = c / 4;
    const double wavelength_target = m.velocity[t] / (defaults.size.fmax * defaults.size.epw);
    target_ratio = std::min(target_ratio, m.target_size[t] / wavelength_target);
  }
  EXPECT_EQ(step.mode_tets, around);
  EXPECT_NEAR(step.mode_target_ratio, target_ratio, 1e-5 * target_ratio);
  for (int k = 0; k < 3; ++k)
    EXPECT_EQ(step.mode_position[k], m.coords[3 * step.mode_vertex + k] + m.origin[k]);
}

INSTANTIATE_TEST_SUITE_P(BuiltinModels, SmallModel,
                         ::testing::Values("layers", "wedge", "topo", "sphere"));

TEST(Layers, RegionsHaveTheExactLayerVolumesAndNoTetStraddlesAnInterface) {
  const MeshResult& r = result("layers");
  ASSERT_EQ(r.regions.size(), 3u);
  const double expected[3] = {1e6 * 475, 1e6 * 500, 1e6 * 525};
  const float velocity[3] = {1500, 2500, 3500};
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(r.regions[k].mesh_volume, expected[k], 1e-6 * expected[k]) << "region " << k;
    EXPECT_EQ(r.regions[k].v_min, velocity[k]);
  }
  for (std::size_t t = 0; t < r.mesh.tet_count(); ++t) {
    ASSERT_EQ(r.mesh.velocity[t], velocity[r.mesh.region[t]]) << "tet " << t;
  }
  EXPECT_EQ(r.straddling_tets, 0);
  EXPECT_EQ(r.misplaced_nodes, 0);
}

/// One tet of region 0 holding every node of a 3 x 3 x 3 unit grid whose labels are 1 but for
/// the corner node (0, 0, 0): the 7 other nodes of the 2 x 2 x 2 block at that corner touch it
/// (along an axis or a diagonal) and do not count, the other 19 do.
TEST(Straddling, CountsNodesOfAnotherRegionMoreThanOneSpacingFromItsBoundary) {
  Grid grid;
  grid.nx = grid.ny = grid.nz = 3;
  grid.velocity.assign(grid.node_count(), 2000.0f);
  TetMesh tet;
  tet.coords = {-0.5, -0.5, -0.5, 10, -0.5, -0.5, -0.5, 10, -0.5, -0.5, -0.5, 10};
  tet.tets = {0, 1, 2, 3};
  tet.region = {0};
  ASSERT_GT(tet.signed_volume(0), 0);
  const Straddling same = count_straddling(tet, grid, std::vector<std::int32_t>(27, 0));
  EXPECT_EQ(same.tets, 0);
  EXPECT_EQ(same.nodes, 0);
  std::vector<std::int32_t> label(27, 1);
  label[grid.index(0, 0, 0)] = 0;
  const Straddling s = count_straddling(tet, grid, label);
  EXPECT_EQ(s.tets, 1);
  EXPECT_EQ(s.nodes, 19);
  for (const auto& e : s.examples) {
    EXPECT_GT(std::max({e[0], e[1], e[2]}), 1.5);
    EXPECT_EQ(e[3], 1);
  }
}

TEST(Wedge, NoTetStraddlesTheTJunction) {
  const MeshResult& r = result("wedge");
  ASSERT_EQ(r.regions.size(), 3u);
  EXPECT_EQ(r.straddling_tets, 0);
  EXPECT_EQ(r.misplaced_nodes, 0);
}

TEST(Topo, MeshFollowsTheTopographyAndHasNoAir) {
  const MeshResult& r = result("topo");
  constexpr double kSpacing = 50;
  for (std::size_t t = 0; t < r.mesh.tet_count(); ++t) {
    ASSERT_GT(r.mesh.velocity[t], 0) << "tet " << t;
    const auto c = centroid(r.mesh, t);
    // The free surface is found within one grid spacing of the true one.
    ASSERT_GT(c[2], topo_surface(c[0], c[1]) - kSpacing) << "tet " << t << " in the air";
  }
  // Not a flat top: the mesh reaches up to the shallowest ground (~100 m deep) and stays below
  // 230 m near x = 375, y = 0, where the ground starts at ~290-300 m.
  double shallowest = 1e300, shallowest_near_trough = 1e300;
  for (std::size_t v = 0; v < r.mesh.vertex_count(); ++v) {
    const double x = r.mesh.coords[3 * v], y = r.mesh.coords[3 * v + 1];
    const double z = r.mesh.coords[3 * v + 2];
    shallowest = std::min(shallowest, z);
    if (std::abs(x - 375) <= 100 && y <= 100) {
      shallowest_near_trough = std::min(shallowest_near_trough, z);
    }
  }
  EXPECT_LT(shallowest, 150);
  EXPECT_GT(shallowest_near_trough, 230);
  EXPECT_LT(shallowest_near_trough, 350);
}

TEST(Determinism, SameMeshOnRepeatedRunsAndAnyThreadCount) {
  const MeshResult& first = result("topo");
  const MeshResult again = run("topo", 2);
  const MeshResult serial = run("topo", 1);
  for (const MeshResult* other : {&again, &serial}) {
    EXPECT_EQ(other->mesh.coords, first.mesh.coords);
    EXPECT_EQ(other->mesh.tets, first.mesh.tets);
    EXPECT_EQ(other->mesh.region, first.mesh.region);
    EXPECT_EQ(other->mesh.velocity, first.mesh.velocity);
    EXPECT_EQ(other->mesh.target_size, first.mesh.target_size);
    EXPECT_EQ(mesh_hash(other->mesh), mesh_hash(first.mesh));
  }
}

// The retry decisions on made-up rounds: a ball of three local h (150 m) around the worst tet
// of each subdomain below the floor, added each round; once the rounds are used up, the best
// round again if the last was worse; then stop.
TEST(Retry, AddsBallsWhileBelowTheFloorAndEndsOnTheBestRound) {
  Grid grid;
  grid.nx = grid.ny = grid.nz = 5;
  grid.dx = grid.dy = grid.dz = 100;
  grid.velocity.assign(grid.node_count(), 3000.0f);
  PreparedModel model;
  model.size = std::make_unique<interfaces::SizeField>(grid, interfaces::SizeOptions{});
  const double h = model.size->size_at(0.0, 0.0, 0.0);
  const auto part = [](double min_dihedral, std::array<double, 3> at) {
    quality::QualityReport q;
    q.tets = 10;
    q.dihedral.min = min_dihedral;
    q.worst_dihedral_at = at;
    return q;
  };
  RetryOptions options;
  options.rounds = 2;
  RetryPlan plan(options);
  EXPECT_TRUE(plan.spots().empty());
  ASSERT_TRUE(plan.next(model, {part(3, {10, 20, 30}), part(20, {0, 0, 0})}));
  EXPECT_TRUE(plan.last_is_best());  // the first round is the best so far
  ASSERT_EQ(plan.spots().size(), 1u);
  EXPECT_EQ(plan.spots()[0].centre, (std::array<double, 3>{10, 20, 30}));
  EXPECT_DOUBLE_EQ(plan.spots()[0].radius, 3 * h);
  EXPECT_EQ(plan.spots()[0].factor, 0.5);
  EXPECT_FALSE(plan.note().empty());
  ASSERT_TRUE(plan.next(model, {part(4, {50, 20, 30}), part(20, {0, 0, 0})}));
  EXPECT_TRUE(plan.last_is_best());  // 4 deg
  ASSERT_EQ(plan.spots().size(), 2u);
  EXPECT_EQ(plan.spots()[1].centre, (std::array<double, 3>{50, 20, 30}));
  // Rounds used up, and this one (1 deg) is worse than the second (4 deg): the second is kept.
  EXPECT_FALSE(plan.next(model, {part(1, {50, 20, 30}), part(20, {0, 0, 0})}));
  EXPECT_FALSE(plan.last_is_best());
  EXPECT_NE(plan.note().find("4.00"), std::string::npos) << plan.note();

  // A tie is not better: the earlier round is kept.
  RetryPlan tie(options);
  ASSERT_TRUE(tie.next(model, {part(3, {10, 20, 30})}));
  ASSERT_TRUE(tie.next(model, {part(3, {10, 20, 30})}));
  EXPECT_FALSE(tie.last_is_best());

  // Nothing below the floor: no retry; rounds 0: none either.
  RetryPlan good(options);
  EXPECT_FALSE(good.next(model, {part(6, {0, 0, 0})}));
  EXPECT_TRUE(good.note().empty());
  options.rounds = 0;
  RetryPlan none(options);
  EXPECT_FALSE(none.next(model, {part(1, {0, 0, 0})}));
  EXPECT_TRUE(none.spots().empty());
}

// Through the pipeline, with a floor above every tet: the mesh stays conforming (checked) and
// is never worse than without retries.
TEST(Retry, NeverEndsWorseThanTheFirstRound) {
  const MeshResult& plain = result("layers");
  EXPECT_TRUE(plain.retry_spots.empty());
  MeshOptions options;
  options.check = true;
  options.retry.below_deg = 89;
  options.retry.rounds = 1;
  StageLog log(true);
  const MeshResult retried = mesh_model(models::make_builtin_model("layers"), options, log);
  EXPECT_TRUE(retried.conformity.ok());
  EXPECT_GE(retried.quality.dihedral.min, plain.quality.dihedral.min);
  // The first round's spots (none) or the second's (one per subdomain).
  EXPECT_TRUE(retried.retry_spots.empty() || retried.retry_spots.size() == plain.subdomains.size());
}

/// 20 x 20 x 20 nodes at 10 m: 2000 m/s above z = 95 m, a bed one node thick at 2600 m/s, and
/// 3200 m/s below; at 15 Hz and 4 elements per wavelength h is 33-53 m.
Grid one_node_bed() {
  Grid grid;
  grid.nx = grid.ny = grid.nz = 20;
  grid.dx = grid.dy = grid.dz = 10;
  grid.velocity.resize(grid.node_count());
  for (std::int64_t iy = 0; iy < grid.ny; ++iy) {
    for (std::int64_t ix = 0; ix < grid.nx; ++ix) {
      for (std::int64_t iz = 0; iz < grid.nz; ++iz)
        grid.velocity[grid.index(ix, iy, iz)] = iz < 10 ? 2000.0f : (iz == 10 ? 2600.0f : 3200.0f);
    }
  }
  return grid;
}

// The bed's own thickness bound is one spacing (twice the half spacing to its interfaces); the
// floor decides its elements, in grid spacings.
TEST(ThicknessFloor, SizesABedOneNodeThickAtTheFloor) {
  const Grid grid = one_node_bed();
  for (const double floor : {1.0, 1.5, 2.0}) {
    MeshOptions options;
    options.size.fmax = 15;
    options.size.thickness_floor_spacings = floor;
    StageLog log(true);
    const PreparedModel model = prepare_subdomains(grid, options, log);
    ASSERT_EQ(model.seg.regions.size(), 3u);
    EXPECT_NEAR(model.size->node_sizes()[grid.index(10, 10, 10)], 10 * floor, 1e-4) << floor;
    EXPECT_NEAR(model.size->min_size(), 10 * floor, 1e-4) << floor;
  }
  MeshOptions negative;
  negative.size.thickness_floor_spacings = -1;
  StageLog log(true);
  EXPECT_THROW(prepare_subdomains(grid, negative, log), InputError);
}

// The seed geometry (water, sediment layers, a salt body cutting through them, a hard layer) at
// 80 m: the acceptance figures of the full seed run, on a model small enough for the suite.
TEST(SeedSmall, FollowsEveryInterfaceWithGoodElements) {
  const MeshResult& r = result("seed-small");
  EXPECT_TRUE(r.conformity.ok()) << r.conformity.describe();
  EXPECT_EQ(r.straddling_tets, 0);
  EXPECT_EQ(r.misplaced_nodes, 0);
  EXPECT_GE(r.quality.dihedral.min, 5.0);
  EXPECT_GE(r.quality.size_ratio_p50, 0.85);
  EXPECT_LE(r.quality.size_ratio_p50, 1.15);
  EXPECT_LE(r.quality.size_ratio_p99, 1.5);
  EXPECT_GT(r.quality.cfl_efficiency, 0.0);
  // The node box of the model: 111 x 55 x 63 cells of 80 m.
  EXPECT_NEAR(r.conformity.volume, 111.0 * 55 * 63 * 80 * 80 * 80, 1e-6 * r.conformity.volume);
}

}  // namespace
}  // namespace seistet
