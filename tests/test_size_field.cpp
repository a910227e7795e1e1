// SPDX-License-Identifier: AGPL-3.0-or-later
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "core/errors.h"
#include "interfaces/size_field.h"

namespace seistet::interfaces {
namespace {

using Index = std::int64_t;
using VelocityAt = std::function<float(Index ix, Index iy, Index iz)>;

Grid make_grid(Index nx, Index ny, Index nz, double dx, double dy, double dz,
               const VelocityAt& velocity) {
  Grid grid;
  grid.nx = nx;
  grid.ny = ny;
  grid.nz = nz;
  grid.dx = dx;
  grid.dy = dy;
  grid.dz = dz;
  grid.velocity.resize(grid.node_count());
  for (Index iy = 0; iy < ny; ++iy) {
    for (Index ix = 0; ix < nx; ++ix) {
      for (Index iz = 0; iz < nz; ++iz) {
        grid.velocity[grid.index(ix, iy, iz)] = velocity(ix, iy, iz);
      }
    }
  }
  return grid;
}

SizeOptions options_with(double fmax, double epw, double hmin, double hmax, double grading) {
  SizeOptions options;
  options.fmax = fmax;
  options.epw = epw;
  options.hmin = hmin;
  options.hmax = hmax;
  options.grading = grading;
  return options;
}

/// Checks h(p) <= h(q) + g |p - q| for every 26-neighbour pair; returns the number of
/// violations.
int count_grading_violations(const Grid& grid, const std::vector<float>& h, double grading) {
  int violations = 0;
  for (Index iy = 0; iy < grid.ny; ++iy) {
    for (Index ix = 0; ix < grid.nx; ++ix) {
      for (Index iz = 0; iz < grid.nz; ++iz) {
        for (int oy = -1; oy <= 1; ++oy) {
          for (int ox = -1; ox <= 1; ++ox) {
            for (int oz = -1; oz <= 1; ++oz) {
              const Index jx = ix + ox, jy = iy + oy, jz = iz + oz;
              if (jx < 0 || jy < 0 || jz < 0 || jx >= grid.nx || jy >= grid.ny || jz >= grid.nz) {
                continue;
              }
              const double distance =
                  std::sqrt(ox * ox * grid.dx * grid.dx + oy * oy * grid.dy * grid.dy +
                            oz * oz * grid.dz * grid.dz);
              const double hp = h[grid.index(ix, iy, iz)], hq = h[grid.index(jx, jy, jz)];
              if (std::abs(hp - hq) > grading * distance * (1 + 1e-6)) ++violations;
            }
          }
        }
      }
    }
  }
  return violations;
}

template <typename Call>
std::string input_error_message(Call&& call) {
  try {
    call();
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no InputError)";
}

TEST(SizeField, ConstantVelocityGivesConstantSize) {
  const Grid grid = make_grid(6, 5, 7, 10, 20, 5, [](Index, Index, Index) { return 3000.0f; });
  const SizeField field(grid, options_with(5, 4, 0, std::numeric_limits<double>::infinity(), 0.3));
  for (const float h : field.node_sizes()) EXPECT_EQ(h, 150.0f);
  EXPECT_EQ(field.min_size(), 150.0);
  EXPECT_EQ(field.max_size(), 150.0);
  EXPECT_DOUBLE_EQ(field.size_at(12.5, 33.0, 7.0), 150.0);
}

TEST(SizeField, ShrinkScalesTheBallAndGradesAround) {
  // h = 150 everywhere; a spot halves it within 25 m of (50, 40, 30), node spacing 10 m.
  const Grid grid = make_grid(11, 9, 7, 10, 10, 10, [](Index, Index, Index) { return 3000.0f; });
  const double grading = 0.3;
  SizeField field(grid, options_with(5, 4, 0, std::numeric_limits<double>::infinity(), grading));
  field.shrink({});
  for (const float h : field.node_sizes()) EXPECT_EQ(h, 150.0f);
  field.shrink({{{50, 40, 30}, 25, 0.5}});
  const std::vector<float>& h = field.node_sizes();
  EXPECT_EQ(count_grading_violations(grid, h, grading), 0);
  for (Index iy = 0; iy < grid.ny; ++iy) {
    for (Index ix = 0; ix < grid.nx; ++ix) {
      for (Index iz = 0; iz < grid.nz; ++iz) {
        const double d = std::sqrt(std::pow(ix * 10.0 - 50, 2) + std::pow(iy * 10.0 - 40, 2) +
                                   std::pow(iz * 10.0 - 30, 2));
        const float node = h[grid.index(ix, iy, iz)];
        if (d <= 25) {
          EXPECT_EQ(node, 75.0f) << ix << " " << iy << " " << iz;
        } else {
          // Graded up from the ball: never above the old size, never below 75 + g * distance.
          EXPECT_LE(node, 150.0f);
          EXPECT_GE(node, 75.0f + grading * (d - 25) - 1e-3) << ix << " " << iy << " " << iz;
        }
      }
    }
  }
  EXPECT_EQ(field.min_size(), 75.0);
  // A second spot on the same place halves again (the factors multiply); one outside the
  // grid changes nothing.
  field.shrink({{{50, 40, 30}, 5, 0.5}, {{500, 40, 30}, 50, 0.1}});
  EXPECT_EQ(h[grid.index(5, 4, 3)], 37.5f);
  EXPECT_EQ(field.min_size(), 37.5);
}

TEST(SizeField, ClampsToHminAndHmax) {
  // v / 20 runs from 50 to 250 with the depth; the gradient 0.5 per metre is within grading 1.
  const Grid grid = make_grid(3, 3, 41, 10, 10, 10, [](Index, Index, Index iz) {
    return 1000.0f + 100.0f * static_cast<float>(iz);
  });
  const SizeField field(grid, options_with(5, 4, 80, 200, 1.0));
  for (Index iz = 0; iz < grid.nz; ++iz) {
    const double expected = std::clamp((1000.0 + 100.0 * iz) / 20, 80.0, 200.0);
    EXPECT_FLOAT_EQ(field.node_sizes()[grid.index(1, 1, iz)], expected) << "iz " << iz;
  }
  EXPECT_FLOAT_EQ(field.min_size(), 80.0);
  EXPECT_FLOAT_EQ(field.max_size(), 200.0);
}

TEST(SizeField, VelocityStepIsGraded) {
  const double grading = 0.3;
  const auto step = [](Index, Index, Index iz) { return iz < 10 ? 1500.0f : 6000.0f; };
  const Grid grid = make_grid(4, 3, 40, 10, 10, 10, step);
  const SizeField field(grid,
                        options_with(5, 4, 0, std::numeric_limits<double>::infinity(), grading));
  const std::vector<float>& h = field.node_sizes();
  EXPECT_EQ(count_grading_violations(grid, h, grading), 0);
  for (Index iz = 0; iz < grid.nz; ++iz) {
    const float node = h[grid.index(2, 1, iz)];
    EXPECT_LE(node, step(0, 0, iz) / 20.0f);
    if (iz < 10) {
      EXPECT_EQ(node, 75.0f) << "slow side changed at iz " << iz;
    } else {
      // Graded up from the interface by g * dz per node.
      EXPECT_NEAR(node, 75.0 + grading * 10 * static_cast<double>(iz - 9), 1e-3) << "iz " << iz;
    }
  }
}

TEST(SizeField, SlowInclusionIsGradedInThreeDimensions) {
  const double grading = 0.25;
  const auto velocity = [](Index ix, Index iy, Index iz) {
    const double x = ix - 8.0, y = iy - 6.0, z = iz - 9.0;
    return x * x + y * y + z * z <= 9 ? 1500.0f : 6000.0f;
  };
  const Grid grid = make_grid(17, 13, 19, 10, 12.5, 7.5, velocity);
  const SizeField field(grid, options_with(2, 5, 0, 400, grading));
  const std::vector<float>& h = field.node_sizes();
  EXPECT_EQ(count_grading_violations(grid, h, grading), 0);
  for (Index iy = 0; iy < grid.ny; ++iy) {
    for (Index ix = 0; ix < grid.nx; ++ix) {
      for (Index iz = 0; iz < grid.nz; ++iz) {
        const float ungraded = std::min(velocity(ix, iy, iz) / 10.0f, 400.0f);
        const float node = h[grid.index(ix, iy, iz)];
        EXPECT_LE(node, ungraded);
        if (velocity(ix, iy, iz) == 1500.0f) {
          EXPECT_EQ(node, 150.0f);  // the slow side is never lowered
        }
      }
    }
  }
  EXPECT_EQ(field.min_size(), 150.0);
  EXPECT_LT(field.max_size(), 400.0);
}

TEST(SizeField, AirTakesTheGradedSizeOfItsNeighbours) {
  const auto velocity = [](Index, Index, Index iz) { return iz < 4 ? 0.0f : 2000.0f; };
  const Grid grid = make_grid(5, 5, 12, 10, 10, 10, velocity);
  for (const double hmax : {std::numeric_limits<double>::infinity(), 500.0}) {
    const SizeField field(grid, options_with(5, 4, 0, hmax, 0.5));
    const std::vector<float>& h = field.node_sizes();
    EXPECT_EQ(count_grading_violations(grid, h, 0.5), 0);
    for (Index iz = 0; iz < grid.nz; ++iz) {
      const double expected = iz < 4 ? 100.0 + 0.5 * 10 * static_cast<double>(4 - iz) : 100.0;
      EXPECT_NEAR(h[grid.index(2, 2, iz)], expected, 1e-3) << "iz " << iz << " hmax " << hmax;
    }
    EXPECT_NEAR(field.max_size(), 120.0, 1e-3);
  }
}

TEST(SizeField, SizeAtInterpolatesTrilinearly) {
  const Grid grid = make_grid(5, 4, 6, 10, 20, 5, [](Index ix, Index iy, Index iz) {
    return static_cast<float>(2000 + 100 * ix + 37 * iy * iy + 11 * iz * ix);
  });
  const SizeField field(grid, options_with(5, 4, 0, std::numeric_limits<double>::infinity(), 100));
  const std::vector<float>& h = field.node_sizes();
  const auto node = [&](Index ix, Index iy, Index iz) {
    return static_cast<double>(h[grid.index(ix, iy, iz)]);
  };
  for (Index iy = 0; iy < grid.ny; ++iy) {
    for (Index ix = 0; ix < grid.nx; ++ix) {
      for (Index iz = 0; iz < grid.nz; ++iz) {
        EXPECT_DOUBLE_EQ(field.size_at(ix * 10.0, iy * 20.0, iz * 5.0), node(ix, iy, iz));
      }
    }
  }
  // Linear along an edge.
  for (const double t : {0.25, 0.5, 0.8}) {
    EXPECT_NEAR(field.size_at(10 + 10 * t, 20, 5), (1 - t) * node(1, 1, 1) + t * node(2, 1, 1),
                1e-9);
  }
  // Trilinear inside a cell.
  const double fx = 0.3, fy = 0.6, fz = 0.9;
  double expected = 0;
  for (int cy = 0; cy < 2; ++cy) {
    for (int cx = 0; cx < 2; ++cx) {
      for (int cz = 0; cz < 2; ++cz) {
        expected += (cx ? fx : 1 - fx) * (cy ? fy : 1 - fy) * (cz ? fz : 1 - fz) *
                    node(2 + cx, 1 + cy, 3 + cz);
      }
    }
  }
  EXPECT_NEAR(field.size_at(23, 32, 19.5), expected, 1e-9);
  // Points outside the node box are clamped onto it.
  EXPECT_DOUBLE_EQ(field.size_at(-5, -1, -100), node(0, 0, 0));
  EXPECT_DOUBLE_EQ(field.size_at(1e9, 25, 2.5), field.size_at(40, 25, 2.5));

  const std::vector<double> points = {0, 0, 0, 23, 32, 19.5, 40, 60, 25, 7, 3, 1};
  std::vector<double> batched(4);
  field.size_at(points.data(), 4, batched.data());
  for (std::size_t p = 0; p < 4; ++p) {
    EXPECT_EQ(batched[p], field.size_at(points[3 * p], points[3 * p + 1], points[3 * p + 2]));
  }
}

TEST(SizeField, FlatAxisInterpolatesInTheOthers) {
  const Grid grid = make_grid(3, 1, 2, 10, 10, 10, [](Index ix, Index, Index iz) {
    return static_cast<float>(2000 + 200 * ix + 100 * iz);
  });
  const SizeField field(grid, options_with(5, 4, 0, std::numeric_limits<double>::infinity(), 10));
  EXPECT_NEAR(field.size_at(5, 3, 5), (100 + 110 + 105 + 115) / 4.0, 1e-4);
}

TEST(SizeField, InvalidOptionsNameTheOption) {
  const Grid grid = make_grid(2, 2, 2, 1, 1, 1, [](Index, Index, Index) { return 1000.0f; });
  const double inf = std::numeric_limits<double>::infinity();
  const auto message = [&](const SizeOptions& options) {
    return input_error_message([&] { SizeField field(grid, options); });
  };
  EXPECT_NE(message(options_with(-1, 4, 0, inf, 0.3)).find("--fmax"), std::string::npos);
  EXPECT_NE(message(options_with(-1, 4, 0, inf, 0.3)).find("-1"), std::string::npos);
  EXPECT_NE(message(options_with(inf, 4, 0, inf, 0.3)).find("--fmax"), std::string::npos);
  EXPECT_NE(message(options_with(5, 0, 0, inf, 0.3)).find("--epw"), std::string::npos);
  EXPECT_NE(message(options_with(5, 4, -1, inf, 0.3)).find("--hmin"), std::string::npos);
  EXPECT_NE(message(options_with(5, 4, std::nan(""), inf, 0.3)).find("--hmin"), std::string::npos);
  EXPECT_NE(message(options_with(5, 4, 0, 0, 0.3)).find("--hmax"), std::string::npos);
  EXPECT_NE(message(options_with(5, 4, 0, std::nan(""), 0.3)).find("--hmax"), std::string::npos);
  EXPECT_NE(message(options_with(5, 4, 50, 20, 0.3)).find("--hmin"), std::string::npos);
  EXPECT_NE(message(options_with(5, 4, 0, inf, 0)).find("--grading"), std::string::npos);
  EXPECT_NE(message(options_with(5, 4, 0, inf, inf)).find("--grading"), std::string::npos);
  EXPECT_EQ(message(options_with(5, 4, 10, 10, 0.3)), "(no InputError)");
}

TEST(SizeField, AllAirThrows) {
  const Grid grid = make_grid(3, 3, 3, 1, 1, 1, [](Index, Index, Index) { return -1.0f; });
  EXPECT_THROW(SizeField(grid, SizeOptions{}), InputError);
}

}  // namespace
}  // namespace seistet::interfaces
