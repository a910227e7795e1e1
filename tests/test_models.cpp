// SPDX-License-Identifier: AGPL-3.0-or-later
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "core/errors.h"
#include "models/builtin_models.h"

namespace seistet::models {
namespace {

constexpr float kSaltVelocity = 4500.0f;
constexpr float kWaterVelocity = 1500.0f;

struct ExpectedShape {
  std::int64_t nx, ny, nz;
  double spacing;
};

const std::map<std::string, ExpectedShape>& expected_shapes() {
  static const std::map<std::string, ExpectedShape> shapes = {
      {"seed", {447, 223, 256, 20}}, {"seed-small", {112, 56, 64, 80}},
      {"layers", {21, 21, 31, 50}},  {"sphere", {41, 41, 41, 25}},
      {"topo", {31, 21, 31, 50}},    {"wedge", {25, 25, 25, 40}},
  };
  return shapes;
}

double relative_jump(float a, float b) {
  return std::abs(static_cast<double>(a) - b) / std::min(a, b);
}

TEST(BuiltinModels, ListsEveryModelWithDescription) {
  std::set<std::string> listed;
  for (const ModelInfo& model : builtin_models()) {
    EXPECT_FALSE(model.description.empty()) << model.name;
    listed.insert(model.name);
  }
  std::set<std::string> expected;
  for (const auto& [name, shape] : expected_shapes()) expected.insert(name);
  EXPECT_EQ(listed, expected);
}

TEST(BuiltinModels, ShapesAndDeterminism) {
  for (const auto& [name, shape] : expected_shapes()) {
    SCOPED_TRACE(name);
    const Grid grid = make_builtin_model(name);
    EXPECT_EQ(grid.nx, shape.nx);
    EXPECT_EQ(grid.ny, shape.ny);
    EXPECT_EQ(grid.nz, shape.nz);
    EXPECT_EQ(grid.dx, shape.spacing);
    EXPECT_EQ(grid.dy, shape.spacing);
    EXPECT_EQ(grid.dz, shape.spacing);
    EXPECT_EQ(grid.ox, 0);
    EXPECT_EQ(grid.oy, 0);
    EXPECT_EQ(grid.oz, 0);
    ASSERT_EQ(grid.velocity.size(), grid.node_count());
    EXPECT_TRUE(std::all_of(grid.velocity.begin(), grid.velocity.end(),
                            [](float v) { return std::isfinite(v); }));
    EXPECT_TRUE(grid.velocity == make_builtin_model(name).velocity);
  }
}

TEST(BuiltinModels, UnknownNameListsKnownOnes) {
  try {
    make_builtin_model("marmousi");
    FAIL() << "no InputError";
  } catch (const InputError& error) {
    const std::string message = error.what();
    EXPECT_NE(message.find("marmousi"), std::string::npos) << message;
    for (const ModelInfo& model : builtin_models()) {
      EXPECT_NE(message.find(model.name), std::string::npos) << message;
    }
  }
}

class SeedModel : public ::testing::TestWithParam<std::string> {};

TEST_P(SeedModel, WaterOnTopHardLayerAtFiveKilometres) {
  const Grid grid = make_builtin_model(GetParam());
  const auto iz_5km = std::min<std::int64_t>(std::lround(5000 / grid.dz), grid.nz - 1);
  for (std::int64_t iy = 0; iy < grid.ny; ++iy) {
    for (std::int64_t ix = 0; ix < grid.nx; ++ix) {
      ASSERT_EQ(grid.velocity[grid.index(ix, iy, 0)], kWaterVelocity) << ix << " " << iy;
      ASSERT_EQ(grid.velocity[grid.index(ix, iy, iz_5km)], 5000.0f) << ix << " " << iy;
    }
  }
}

TEST_P(SeedModel, SaltIsInsideAndBelowTheSeafloorAndCutsSeveralLayers) {
  const Grid grid = make_builtin_model(GetParam());
  std::size_t salt_nodes = 0;
  std::int64_t deepest_water = 0, shallowest_salt = grid.nz;
  // Sediment layers touching the salt, identified by their velocity range (top .. top + 10 %).
  std::set<int> neighbour_layers;
  const float layer_tops[] = {1800, 2200, 2700, 3200, 3800};
  for (std::size_t i = 0; i < grid.velocity.size(); ++i) {
    const auto [ix, iy, iz] = grid.node_of(i);
    if (grid.velocity[i] == kWaterVelocity) deepest_water = std::max(deepest_water, iz);
    if (grid.velocity[i] != kSaltVelocity) continue;
    ++salt_nodes;
    shallowest_salt = std::min(shallowest_salt, iz);
    ASSERT_TRUE(ix > 0 && ix < grid.nx - 1 && iy > 0 && iy < grid.ny - 1 && iz > 0 &&
                iz < grid.nz - 1)
        << "salt on the box face at " << ix << " " << iy << " " << iz;
    // Salt sits on the left: x within 1.5 .. 3.5 km.
    EXPECT_GE(ix * grid.dx, 1500);
    EXPECT_LE(ix * grid.dx, 3500);
    const auto row = static_cast<std::size_t>(grid.nz);
    for (const std::size_t j : {i - 1, i + 1, i - row, i + row}) {
      for (int layer = 0; layer < 5; ++layer) {
        const float v = grid.velocity[j];
        if (v >= layer_tops[layer] && v < 1.1f * layer_tops[layer]) neighbour_layers.insert(layer);
      }
    }
  }
  EXPECT_GT(salt_nodes, 0u);
  EXPECT_GT(shallowest_salt, deepest_water + 1);
  EXPECT_GE(neighbour_layers.size(), 3u);
}

/// Every 6-neighbour pair is clearly within a layer (< 1 %) or clearly across an interface
/// (> 10 %, the segmentation's default threshold): no ambiguous jumps.
TEST_P(SeedModel, JumpsAreEitherTinyOrAboveThreshold) {
  const Grid grid = make_builtin_model(GetParam());
  std::size_t ambiguous = 0, interface_pairs = 0;
  double max_small_jump = 0;
  const auto check = [&](std::size_t a, std::size_t b) {
    const double jump = relative_jump(grid.velocity[a], grid.velocity[b]);
    if (jump > 0.1) {
      ++interface_pairs;
    } else {
      max_small_jump = std::max(max_small_jump, jump);
      if (jump >= 0.01) ++ambiguous;
    }
  };
  for (std::int64_t iy = 0; iy < grid.ny; ++iy) {
    for (std::int64_t ix = 0; ix < grid.nx; ++ix) {
      for (std::int64_t iz = 0; iz < grid.nz; ++iz) {
        const std::size_t i = grid.index(ix, iy, iz);
        if (iz + 1 < grid.nz) check(i, grid.index(ix, iy, iz + 1));
        if (ix + 1 < grid.nx) check(i, grid.index(ix + 1, iy, iz));
        if (iy + 1 < grid.ny) check(i, grid.index(ix, iy + 1, iz));
      }
    }
  }
  EXPECT_EQ(ambiguous, 0u);
  EXPECT_LT(max_small_jump, 0.01);
  EXPECT_GT(interface_pairs, 0u);
}

INSTANTIATE_TEST_SUITE_P(BuiltinModels, SeedModel, ::testing::Values("seed", "seed-small"),
                         [](const auto& info) {
                           return info.param == "seed" ? std::string("Full") : std::string("Small");
                         });

TEST(BuiltinModels, LayersHaveInterfacesMidwayBetweenNodes) {
  const Grid grid = make_builtin_model("layers");
  // Interfaces at z = 475 m (between nodes 9 and 10) and 975 m (between nodes 19 and 20).
  for (std::int64_t iy = 0; iy < grid.ny; ++iy) {
    for (std::int64_t ix = 0; ix < grid.nx; ++ix) {
      for (std::int64_t iz = 0; iz < grid.nz; ++iz) {
        const float expected = iz <= 9 ? 1500.0f : iz <= 19 ? 2500.0f : 3500.0f;
        ASSERT_EQ(grid.velocity[grid.index(ix, iy, iz)], expected) << ix << " " << iy << " " << iz;
      }
    }
  }
}

TEST(BuiltinModels, SphereAtTheCentre) {
  const Grid grid = make_builtin_model("sphere");
  EXPECT_EQ(grid.velocity[grid.index(20, 20, 20)], 3000.0f);
  EXPECT_EQ(grid.velocity[grid.index(20, 20, 32)], 3000.0f);  // exactly 300 m from the centre
  EXPECT_EQ(grid.velocity[grid.index(20, 20, 33)], 2000.0f);
  EXPECT_EQ(grid.velocity[grid.index(8, 20, 20)], 3000.0f);
  EXPECT_EQ(grid.velocity[grid.index(7, 20, 20)], 2000.0f);
  EXPECT_EQ(grid.velocity[grid.index(0, 0, 0)], 2000.0f);
  EXPECT_EQ(grid.velocity[grid.index(40, 40, 40)], 2000.0f);
}

TEST(BuiltinModels, TopoHasAirOnTopOnly) {
  const Grid grid = make_builtin_model("topo");
  for (std::int64_t iy = 0; iy < grid.ny; ++iy) {
    for (std::int64_t ix = 0; ix < grid.nx; ++ix) {
      EXPECT_TRUE(Grid::is_air(grid.velocity[grid.index(ix, iy, 0)]));
      EXPECT_EQ(grid.velocity[grid.index(ix, iy, grid.nz - 1)], 3000.0f);
      // Down each column: air, then 2000, then 3000, each present.
      std::vector<float> sequence;
      for (std::int64_t iz = 0; iz < grid.nz; ++iz) {
        const float v = grid.velocity[grid.index(ix, iy, iz)];
        if (sequence.empty() || sequence.back() != v) sequence.push_back(v);
      }
      EXPECT_EQ(sequence, (std::vector<float>{0.0f, 2000.0f, 3000.0f})) << ix << " " << iy;
    }
  }
}

TEST(BuiltinModels, WedgeIsATJunction) {
  const Grid grid = make_builtin_model("wedge");
  // Both interfaces at 500 m: between nodes 12 (480 m) and 13 (520 m).
  for (std::int64_t iy = 0; iy < grid.ny; ++iy) {
    EXPECT_EQ(grid.velocity[grid.index(0, iy, 12)], 1800.0f);
    EXPECT_EQ(grid.velocity[grid.index(24, iy, 12)], 1800.0f);
    EXPECT_EQ(grid.velocity[grid.index(12, iy, 13)], 2600.0f);
    EXPECT_EQ(grid.velocity[grid.index(13, iy, 13)], 3400.0f);
    EXPECT_EQ(grid.velocity[grid.index(0, iy, 24)], 2600.0f);
    EXPECT_EQ(grid.velocity[grid.index(24, iy, 24)], 3400.0f);
  }
}

}  // namespace
}  // namespace seistet::models
