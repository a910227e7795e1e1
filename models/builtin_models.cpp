// SPDX-License-Identifier: AGPL-3.0-or-later
#include "models/builtin_models.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>

#include "core/errors.h"

namespace seistet::models {
namespace {

constexpr double kPi = 3.14159265358979323846;

Grid make_box(std::int64_t nx, std::int64_t ny, std::int64_t nz, double spacing) {
  Grid grid;
  grid.nx = nx;
  grid.ny = ny;
  grid.nz = nz;
  grid.dx = grid.dy = grid.dz = spacing;
  grid.velocity.resize(grid.node_count());
  return grid;
}

/// Fills every node with velocity(x, y, z), z (depth) innermost to follow the memory order.
template <typename VelocityAt>
Grid fill_box(std::int64_t nx, std::int64_t ny, std::int64_t nz, double spacing,
              VelocityAt velocity_at) {
  Grid grid = make_box(nx, ny, nz, spacing);
  for (std::int64_t iy = 0; iy < ny; ++iy) {
    for (std::int64_t ix = 0; ix < nx; ++ix) {
      for (std::int64_t iz = 0; iz < nz; ++iz) {
        grid.velocity[grid.index(ix, iy, iz)] =
            static_cast<float>(velocity_at(ix * spacing, iy * spacing, iz * spacing));
      }
    }
  }
  return grid;
}

// ---- seed: the model of Figure 1 of the seismic mesher paper ------------------------------

// Physical extent of the paper's 447 x 223 x 256 grid at 20 m.
constexpr double kSeedExtentX = 8920;
constexpr double kSeedExtentY = 4440;
constexpr double kSeedExtentZ = 5100;

/// Depth of an interface: mean + ax sin(2 pi x / wx + px) + ay cos(2 pi y / wy + py).
struct Undulation {
  double mean, ax, wx, px, ay, wy, py;
  double depth(double x, double y) const {
    return mean + ax * std::sin(2 * kPi * x / wx + px) + ay * std::cos(2 * kPi * y / wy + py);
  }
};

// Interfaces from top to bottom, with their depth ranges (mean +- (ax + ay)): seafloor
// 300..600, sediment interfaces 880..1120, 1550..1850, 2350..2650, 3150..3450, hard layer top
// 4230..4470. Neighbouring ranges are >= 280 m apart, so interfaces never cross and every layer
// is at least 280 m thick.
constexpr std::array<Undulation, 6> kSeedInterfaces = {{
    {450, 100, 7000, 0.4, 50, 5000, 1.0},
    {1000, 80, 5500, 1.3, 40, 4000, 0.2},
    {1700, 100, 6000, 2.1, 50, 3500, 0.7},
    {2500, 110, 4500, 0.5, 40, 4500, 2.5},
    {3300, 100, 5000, 3.0, 50, 3000, 1.6},
    {4350, 80, 6500, 1.9, 40, 4000, 0.9},
}};
constexpr double kWaterVelocity = 1500;
// Velocity at the top of each sediment layer (below interfaces 0..4).
constexpr std::array<double, 5> kSedimentTopVelocity = {1800, 2200, 2700, 3200, 3800};
// Velocity increase with depth below a sediment layer's top (m/s per m). The thickest layer
// (1320 m) gains 132 m/s, so every layer's fastest node is still > 10 % slower than the next
// layer (and the salt), while neighbouring nodes differ by < 0.5 % even at 80 m spacing.
constexpr double kSedimentGradient = 0.1;
constexpr double kHardLayerVelocity = 5000;
constexpr double kSaltVelocity = 4500;

// Salt: a cap (flattened ellipsoid) on a stem (vertical cylinder with a hemispherical foot),
// 1200..3900 m deep: below the first sediment interface, above the hard layer, away from the
// box faces (x 1500..3500, y 1420..3020).
constexpr double kSaltCentreX = 2500;
constexpr double kSaltCentreY = 2220;
constexpr double kSaltCapDepth = 1500;
constexpr double kSaltCapRadiusX = 1000;
constexpr double kSaltCapRadiusY = 800;
constexpr double kSaltCapRadiusZ = 300;
constexpr double kSaltStemRadius = 400;
constexpr double kSaltStemFootDepth = 3500;  // centre of the hemispherical foot

struct DepthInterval {
  double top = 0, bottom = -1;  // empty when bottom < top
  bool contains(double z) const { return z >= top && z <= bottom; }
};

/// The salt's extent in the vertical column at (x, y). The stem lies inside the cap's
/// footprint and starts at the cap's centre, so the union is a single interval.
DepthInterval salt_column(double x, double y) {
  const double u = (x - kSaltCentreX) / kSaltCapRadiusX;
  const double v = (y - kSaltCentreY) / kSaltCapRadiusY;
  const double cap = 1 - u * u - v * v;
  if (cap < 0) return {};
  const double cap_half_height = kSaltCapRadiusZ * std::sqrt(cap);
  DepthInterval salt{kSaltCapDepth - cap_half_height, kSaltCapDepth + cap_half_height};
  const double r2 =
      (x - kSaltCentreX) * (x - kSaltCentreX) + (y - kSaltCentreY) * (y - kSaltCentreY);
  const double stem2 = kSaltStemRadius * kSaltStemRadius - r2;
  if (stem2 >= 0) salt.bottom = std::max(salt.bottom, kSaltStemFootDepth + std::sqrt(stem2));
  return salt;
}

std::int64_t seed_node_count(double extent, double spacing) {
  // The small tolerance keeps exact multiples (8920 / 20) from rounding down.
  return static_cast<std::int64_t>(std::floor(extent / spacing + 1e-9)) + 1;
}

/// The seed geometry sampled at `spacing`; a node exactly on an interface belongs to the layer
/// below it.
Grid make_seed(double spacing) {
  Grid grid =
      make_box(seed_node_count(kSeedExtentX, spacing), seed_node_count(kSeedExtentY, spacing),
               seed_node_count(kSeedExtentZ, spacing), spacing);
  constexpr std::size_t kLayerBelowAll = kSeedInterfaces.size();
  std::array<double, kSeedInterfaces.size()> depth;
  for (std::int64_t iy = 0; iy < grid.ny; ++iy) {
    const double y = iy * spacing;
    for (std::int64_t ix = 0; ix < grid.nx; ++ix) {
      const double x = ix * spacing;
      for (std::size_t k = 0; k < depth.size(); ++k) depth[k] = kSeedInterfaces[k].depth(x, y);
      const DepthInterval salt = salt_column(x, y);
      float* column = &grid.velocity[grid.index(ix, iy, 0)];
      std::size_t layer = 0;  // number of interfaces above the node: 0 = water
      for (std::int64_t iz = 0; iz < grid.nz; ++iz) {
        const double z = iz * spacing;
        while (layer < kLayerBelowAll && z >= depth[layer]) ++layer;
        double v;
        if (salt.contains(z)) {
          v = kSaltVelocity;
        } else if (layer == 0) {
          v = kWaterVelocity;
        } else if (layer == kLayerBelowAll) {
          v = kHardLayerVelocity;
        } else {
          v = kSedimentTopVelocity[layer - 1] + kSedimentGradient * (z - depth[layer - 1]);
        }
        column[iz] = static_cast<float>(v);
      }
    }
  }
  return grid;
}

// ---- small models with known geometry, for tests ------------------------------------------

// "layers": nodes at 0, 50, ..., 1500 m deep; the interfaces lie midway between nodes.
constexpr double kLayersInterfaceDepth1 = 475;
constexpr double kLayersInterfaceDepth2 = 975;

Grid make_layers() {
  return fill_box(21, 21, 31, 50, [](double, double, double z) {
    return z < kLayersInterfaceDepth1 ? 1500 : z < kLayersInterfaceDepth2 ? 2500 : 3500;
  });
}

Grid make_sphere() {
  return fill_box(41, 41, 41, 25, [](double x, double y, double z) {
    const double r2 = (x - 500) * (x - 500) + (y - 500) * (y - 500) + (z - 500) * (z - 500);
    return r2 <= 300.0 * 300.0 ? 3000 : 2000;
  });
}

Grid make_topo() {
  return fill_box(31, 21, 31, 50, [](double x, double y, double z) {
    const double surface =
        200 + 60 * std::sin(2 * kPi * x / 1500) + 40 * std::cos(2 * kPi * y / 1000);
    const double interface =
        900 + 80 * std::sin(2 * kPi * x / 1000 + 0.5) + 40 * std::sin(2 * kPi * y / 1000);
    return z < surface ? 0 : z < interface ? 2000 : 3000;
  });
}

// "wedge": nodes at 0, 40, ..., 960 m; both interfaces at 500 m, midway between nodes.
Grid make_wedge() {
  return fill_box(25, 25, 25, 40, [](double x, double, double z) {
    return z < 500 ? 1800 : x < 500 ? 2600 : 3400;
  });
}

struct BuiltinModel {
  const char* name;
  const char* description;
  Grid (*make)();
};

const BuiltinModel kModels[] = {
    {"seed",
     "Figure 1 of the seismic mesher paper: 447 x 223 x 256 nodes at 20 m; water (1500 m/s) over "
     "an undulating seafloor, 5 graded sediment layers (1800-3930 m/s), a mushroom-shaped salt "
     "body (4500 m/s) at x = 1.5-3.5 km, a hard layer (5000 m/s) below ~4.35 km",
     [] { return make_seed(20); }},
    {"seed-small", "the seed geometry sampled at 80 m: 112 x 56 x 64 nodes",
     [] { return make_seed(80); }},
    {"layers",
     "3 flat layers, 21 x 21 x 31 nodes at 50 m: 1500 m/s above z = 475 m, 2500 m/s to "
     "z = 975 m, 3500 m/s below",
     make_layers},
    {"sphere",
     "a 3000 m/s sphere of radius 300 m centred in a 1 km cube of 2000 m/s, 41^3 nodes at 25 m",
     make_sphere},
    {"topo",
     "air above a smooth topography (100-300 m deep), 2000 m/s over an undulating interface "
     "(780-1020 m), 3000 m/s below; 31 x 21 x 31 nodes at 50 m",
     make_topo},
    {"wedge",
     "T junction, 25^3 nodes at 40 m: 1800 m/s above z = 500 m; below, 2600 m/s for x < 500 m "
     "and 3400 m/s for x > 500 m",
     make_wedge},
};

}  // namespace

std::vector<ModelInfo> builtin_models() {
  std::vector<ModelInfo> models;
  for (const BuiltinModel& model : kModels) models.push_back({model.name, model.description});
  return models;
}

Grid make_builtin_model(const std::string& name) {
  std::string known;
  for (const BuiltinModel& model : kModels) {
    if (name == model.name) return model.make();
    known += known.empty() ? model.name : std::string(", ") + model.name;
  }
  throw InputError("unknown built-in model '" + name + "' (known: " + known + ")");
}

}  // namespace seistet::models
