// SPDX-License-Identifier: AGPL-3.0-or-later
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "core/errors.h"
#include "interfaces/segmentation.h"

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

/// A grid of unit spacing with every node in label 0, for make_manifold cases.
struct LabelGrid {
  Grid grid;
  std::vector<std::int32_t> label;
  LabelGrid(Index nx, Index ny, Index nz) {
    grid = make_grid(nx, ny, nz, 1, 1, 1, [](Index, Index, Index) { return 1000.0f; });
    label.assign(grid.node_count(), 0);
  }
  std::int32_t& at(Index ix, Index iy, Index iz) { return label[grid.index(ix, iy, iz)]; }
};

double box_volume(const Grid& grid) {
  const auto extent = grid.extent();
  return extent[0] * extent[1] * extent[2];
}

/// Volume of the node's cell clipped to the node box, computed independently of the library.
double node_volume(const Grid& grid, Index ix, Index iy, Index iz) {
  const auto length = [](Index i, Index n, double d) {
    if (n == 1) return 0.0;
    return (i == 0 || i == n - 1) ? d / 2 : d;
  };
  return length(ix, grid.nx, grid.dx) * length(iy, grid.ny, grid.dy) * length(iz, grid.nz, grid.dz);
}

double air_volume(const Grid& grid, const std::vector<std::int32_t>& label) {
  double volume = 0;
  for (Index iy = 0; iy < grid.ny; ++iy) {
    for (Index ix = 0; ix < grid.nx; ++ix) {
      for (Index iz = 0; iz < grid.nz; ++iz) {
        if (label[grid.index(ix, iy, iz)] == kAir) volume += node_volume(grid, ix, iy, iz);
      }
    }
  }
  return volume;
}

double total_volume(const Segmentation& s) {
  double volume = 0;
  for (const Region& r : s.regions) volume += r.volume;
  return volume;
}

/// Independent check of the manifold rules on the grid padded by one layer of outside nodes:
/// every 2x2 face and every 2x2x2 cell. Returns the number of violations found.
int count_manifold_violations(const Grid& grid, const std::vector<std::int32_t>& label) {
  constexpr std::int32_t kPad = std::numeric_limits<std::int32_t>::min();
  const auto at = [&](Index x, Index y, Index z) {
    if (x < 0 || y < 0 || z < 0 || x >= grid.nx || y >= grid.ny || z >= grid.nz) return kPad;
    return label[grid.index(x, y, z)];
  };
  // Whether the corners (given as offsets) marked in `in` form one 6-connected set.
  const auto connected = [](const std::vector<std::array<int, 3>>& corners) {
    if (corners.empty()) return true;
    std::vector<bool> reached(corners.size(), false);
    std::vector<std::size_t> stack = {0};
    reached[0] = true;
    while (!stack.empty()) {
      const auto c = corners[stack.back()];
      stack.pop_back();
      for (std::size_t o = 0; o < corners.size(); ++o) {
        const int distance = std::abs(c[0] - corners[o][0]) + std::abs(c[1] - corners[o][1]) +
                             std::abs(c[2] - corners[o][2]);
        if (!reached[o] && distance == 1) {
          reached[o] = true;
          stack.push_back(o);
        }
      }
    }
    for (const bool r : reached) {
      if (!r) return false;
    }
    return true;
  };

  int violations = 0;
  for (Index cy = -1; cy < grid.ny; ++cy) {
    for (Index cx = -1; cx < grid.nx; ++cx) {
      for (Index cz = -1; cz < grid.nz; ++cz) {
        std::array<std::int32_t, 8> corner_label;
        std::array<std::array<int, 3>, 8> offset;
        for (int k = 0; k < 8; ++k) {
          offset[k] = {k & 1, (k >> 1) & 1, (k >> 2) & 1};
          corner_label[k] = at(cx + offset[k][0], cy + offset[k][1], cz + offset[k][2]);
        }
        for (const std::int32_t l : corner_label) {
          if (l == kPad) continue;
          std::vector<std::array<int, 3>> own, others;
          for (int k = 0; k < 8; ++k) (corner_label[k] == l ? own : others).push_back(offset[k]);
          if (!connected(own) || !connected(others)) ++violations;
        }
        // The three faces through corner 0 and the three through corner 7, each as a cycle.
        for (int axis = 0; axis < 3; ++axis) {
          for (int side = 0; side < 2; ++side) {
            const int a = (axis + 1) % 3, b = (axis + 2) % 3;
            std::array<std::int32_t, 4> face;
            const int cycle[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
            for (int c = 0; c < 4; ++c) {
              std::array<int, 3> o{};
              o[axis] = side;
              o[a] = cycle[c][0];
              o[b] = cycle[c][1];
              face[c] = at(cx + o[0], cy + o[1], cz + o[2]);
            }
            for (int c = 0; c < 2; ++c) {
              const std::int32_t l = face[c];
              if (l != kPad && face[c + 2] == l && face[c + 1] != l && face[(c + 3) % 4] != l) {
                ++violations;
              }
            }
          }
        }
      }
    }
  }
  return violations;
}

// ---- Regions and volumes -----------------------------------------------------------------

TEST(Segmentation, TwoLayersHaveExactVolumes) {
  const Grid grid = make_grid(5, 4, 10, 10, 20, 5,
                              [](Index, Index, Index iz) { return iz < 4 ? 1500.0f : 3000.0f; });
  const Segmentation s = segment(grid, {});
  ASSERT_EQ(s.regions.size(), 2u);
  const double area = 40.0 * 60.0;
  EXPECT_EQ(s.regions[0].volume, area * 3.5 * 5);  // z in [0, 17.5]
  EXPECT_EQ(s.regions[1].volume, area * (45 - 17.5));
  EXPECT_EQ(s.regions[0].node_count, 5 * 4 * 4);
  EXPECT_EQ(s.regions[1].node_count, 5 * 4 * 6);
  EXPECT_EQ(s.regions[0].v_min, 1500.0f);
  EXPECT_EQ(s.regions[1].v_max, 3000.0f);
  EXPECT_DOUBLE_EQ(s.regions[1].v_mean, 3000.0);
  EXPECT_EQ(total_volume(s), box_volume(grid));
  for (Index iz = 0; iz < grid.nz; ++iz) {
    EXPECT_EQ(s.label[grid.index(2, 1, iz)], iz < 4 ? 0 : 1);
  }
}

TEST(Segmentation, ThreeLayersHaveExactVolumes) {
  const Grid grid = make_grid(3, 3, 12, 8, 8, 4, [](Index, Index, Index iz) {
    return iz < 4 ? 1500.0f : (iz < 8 ? 2500.0f : 4000.0f);
  });
  const Segmentation s = segment(grid, {});
  ASSERT_EQ(s.regions.size(), 3u);
  const double area = 16.0 * 16.0;
  EXPECT_EQ(s.regions[0].volume, area * 3.5 * 4);
  EXPECT_EQ(s.regions[1].volume, area * 4 * 4);
  EXPECT_EQ(s.regions[2].volume, area * 3.5 * 4);
  EXPECT_EQ(total_volume(s), box_volume(grid));
}

TEST(Segmentation, SmoothGradientIsNotSplit) {
  const auto gradient = [](Index, Index, Index iz) {
    return static_cast<float>(2000.0 * std::pow(1.01, static_cast<double>(iz)));
  };
  EXPECT_EQ(segment(make_grid(4, 4, 40, 10, 10, 10, gradient), {}).regions.size(), 1u);

  const auto gradient_with_step = [&](Index ix, Index iy, Index iz) {
    return gradient(ix, iy, iz) * (iz < 20 ? 1.0f : 2.0f);
  };
  const Segmentation s = segment(make_grid(4, 4, 40, 10, 10, 10, gradient_with_step), {});
  ASSERT_EQ(s.regions.size(), 2u);
  EXPECT_EQ(s.regions[0].node_count, 4 * 4 * 20);
}

// Salt at 4.5 km/s inside a sediment graded from 4.0 km/s by 0.25 % per node: the 7-10 % jump
// is below --jump but far above the variation around it, so the salt keeps its own region. The
// salt is a ball: lines through its rim cross it in one node, whose far face must not count as
// variation (the salt would leak into the sediment there).
TEST(Segmentation, SharpSmallStepAmongGradientsIsAnInterface) {
  const auto is_salt = [](Index ix, Index iy, Index iz) {
    const double x = ix - 6.0, y = iy - 6.0, z = (iz - 14.0) / 1.5;
    return x * x + y * y + z * z < 4.3 * 4.3;
  };
  std::int64_t salt_nodes = 0;
  const auto salt_in_gradient = [&](Index ix, Index iy, Index iz) {
    salt_nodes += is_salt(ix, iy, iz);
    return static_cast<float>(
        is_salt(ix, iy, iz) ? 4500.0 : 4000.0 * std::pow(1.0025, static_cast<double>(iz)));
  };
  const Grid grid = make_grid(13, 13, 28, 10, 10, 10, salt_in_gradient);
  const Segmentation s = segment(grid, {});
  ASSERT_EQ(s.regions.size(), 2u);
  EXPECT_EQ(s.regions[1].node_count, salt_nodes);
  EXPECT_FLOAT_EQ(s.regions[1].v_min, 4500.0f);
  SegmentationOptions jump_only;
  jump_only.sharp_jump = 0;
  EXPECT_EQ(segment(grid, jump_only).regions.size(), 1u);
}

// A step smoothed over a few nodes is a gradient, and noise of 1 % per node encloses nothing
// (a spike is a node alone, not a body: its faces are not sharp steps).
TEST(Segmentation, SmoothedStepsAndNoiseStayOneRegion) {
  const auto smoothed_step = [](Index, Index, Index iz) {
    return static_cast<float>(3000.0 * (1.0 + 0.04 * (1.0 + std::tanh((iz - 15.0) / 2.0))));
  };
  EXPECT_EQ(segment(make_grid(6, 6, 30, 10, 10, 10, smoothed_step), {}).regions.size(), 1u);

  std::mt19937 random(7);
  std::normal_distribution<double> noise(0.0, 0.01);
  const auto noisy = [&](Index, Index, Index iz) {
    return static_cast<float>(3000.0 * (1.0 + 0.002 * static_cast<double>(iz)) *
                              (1.0 + noise(random)));
  };
  EXPECT_EQ(segment(make_grid(24, 24, 24, 10, 10, 10, noisy), {}).regions.size(), 1u);
}

TEST(Segmentation, SphereVolumeMatchesBall) {
  const Index n = 41;
  const double radius = 15;
  const Grid grid = make_grid(n, n, n, 1, 1, 1, [&](Index ix, Index iy, Index iz) {
    const double x = ix - 20.0, y = iy - 20.0, z = iz - 20.0;
    return std::sqrt(x * x + y * y + z * z) <= radius ? 4000.0f : 2000.0f;
  });
  const Segmentation s = segment(grid, {});
  ASSERT_EQ(s.regions.size(), 2u);
  EXPECT_EQ(s.label[0], 0);  // the outside holds node 0
  const double ball = 4.0 / 3.0 * std::acos(-1.0) * radius * radius * radius;
  EXPECT_NEAR(s.regions[1].volume, ball, 0.02 * ball);
  EXPECT_EQ(s.regions[0].volume + s.regions[1].volume, box_volume(grid));
  EXPECT_EQ(count_manifold_violations(grid, s.label), 0);
}

TEST(Segmentation, AirAboveTopographyIsLabelledAir) {
  // A ramp: the air-ground contact is a staircase in x, without saddles.
  const Grid grid = make_grid(12, 5, 16, 10, 10, 10, [](Index ix, Index iy, Index iz) {
    if (iz < 2 + ix / 2) return ix % 2 ? std::numeric_limits<float>::quiet_NaN() : 0.0f;
    return 2000.0f + 10.0f * static_cast<float>(iz);
  });
  const Segmentation s = segment(grid, {});
  ASSERT_EQ(s.regions.size(), 1u);
  for (std::size_t i = 0; i < s.label.size(); ++i) {
    EXPECT_EQ(s.label[i] == kAir, Grid::is_air(grid.velocity[i])) << "node " << i;
  }
  EXPECT_EQ(s.regions[0].volume + air_volume(grid, s.label), box_volume(grid));
  EXPECT_GE(s.regions[0].v_min, 2000.0f);
}

TEST(Segmentation, RegionIdsAreCanonical) {
  // Four blocks of distinct velocity in y-x quadrants, plus a deep layer.
  const Grid grid = make_grid(8, 8, 8, 1, 1, 1, [](Index ix, Index iy, Index iz) {
    if (iz >= 6) return 6000.0f;
    return 1000.0f * static_cast<float>(1 + (ix >= 4) + 2 * (iy >= 4));
  });
  const Segmentation s = segment(grid, {});
  ASSERT_EQ(s.regions.size(), 5u);
  EXPECT_EQ(s.label[0], 0);
  std::int32_t next = 0;
  for (const std::int32_t l : s.label) {
    ASSERT_LE(l, next) << "a region first appears before a lower id";
    if (l == next) ++next;
  }
  for (std::size_t r = 0; r < s.regions.size(); ++r) EXPECT_EQ(s.regions[r].id, r);
}

TEST(Segmentation, IsDeterministic) {
  std::mt19937 random(7);
  std::uniform_real_distribution<float> noise(0.8f, 1.25f);
  const Grid grid = make_grid(20, 17, 23, 5, 5, 5, [&](Index ix, Index iy, Index iz) {
    const float base = iz < 8 + ix / 4 ? 1500.0f : 3000.0f;
    return (ix + iy + iz) % 5 == 0 ? base * noise(random) : base;
  });
  const Segmentation a = segment(grid, {0.1, 200});
  const Segmentation b = segment(grid, {0.1, 200});
  EXPECT_EQ(a.label, b.label);
  ASSERT_EQ(a.regions.size(), b.regions.size());
  for (std::size_t r = 0; r < a.regions.size(); ++r) {
    EXPECT_EQ(a.regions[r].volume, b.regions[r].volume);
    EXPECT_EQ(a.regions[r].node_count, b.regions[r].node_count);
  }
  EXPECT_EQ(count_manifold_violations(grid, a.label), 0);
  EXPECT_EQ(total_volume(a) + air_volume(grid, a.label), box_volume(grid));
}

TEST(Segmentation, AllAirThrows) {
  const Grid zero = make_grid(3, 3, 3, 1, 1, 1, [](Index, Index, Index) { return 0.0f; });
  EXPECT_THROW(segment(zero, {}), InputError);
  const Grid nan = make_grid(3, 3, 3, 1, 1, 1, [](Index, Index, Index) {
    return std::numeric_limits<float>::quiet_NaN();
  });
  EXPECT_THROW(segment(nan, {}), InputError);
}

TEST(Segmentation, InvalidOptionsThrow) {
  const Grid grid = make_grid(3, 3, 3, 1, 1, 1, [](Index, Index, Index) { return 1000.0f; });
  EXPECT_THROW(segment(grid, {-0.1, 0}), InputError);
  EXPECT_THROW(segment(grid, {0.1, -1}), InputError);
  EXPECT_THROW(segment(grid, {std::nan(""), 0}), InputError);
}

// ---- Small-region merging ----------------------------------------------------------------

TEST(Segmentation, SmallBlobMergesIntoHost) {
  const Grid grid = make_grid(9, 9, 9, 1, 1, 1, [](Index ix, Index iy, Index iz) {
    return ix == 4 && iy == 4 && (iz == 4 || iz == 5) ? 3000.0f : 2000.0f;
  });
  // The blob is one node wide: min_thickness 0 keeps it for the merging to decide.
  const Segmentation kept = segment(grid, {0.1, 0, 0});
  ASSERT_EQ(kept.regions.size(), 2u);
  EXPECT_EQ(kept.regions[1].volume, 2.0);

  // "Below" is strict: a blob of exactly the minimum volume stays.
  EXPECT_EQ(segment(grid, {0.1, 2.0, 0}).regions.size(), 2u);

  EXPECT_TRUE(kept.small_merges.empty());

  const Segmentation merged = segment(grid, {0.1, 2.5, 0});
  ASSERT_EQ(merged.regions.size(), 1u);
  EXPECT_EQ(merged.regions[0].volume, box_volume(grid));
  for (const std::int32_t l : merged.label) EXPECT_EQ(l, 0);
  // Reported as it was: two nodes, 2 m^3, 3000 m/s, now in region 0.
  ASSERT_EQ(merged.small_merges.size(), 1u);
  const SmallRegionMerge& m = merged.small_merges[0];
  EXPECT_EQ(m.nodes, 2);
  EXPECT_EQ(m.volume, 2.0);
  EXPECT_EQ(m.v_min, 3000.0f);
  EXPECT_EQ(m.v_max, 3000.0f);
  EXPECT_EQ(m.into, 0);
}

TEST(Segmentation, SmallBlobMergesIntoNeighbourSharingMostFaces) {
  // Layers 2000 (iz < 5) and 4000 (iz >= 5); a 3000 blob at (4, 4, iz) for iz in [4, top).
  const auto grid_with_blob = [](Index top) {
    return make_grid(9, 9, 10, 1, 1, 1, [top](Index ix, Index iy, Index iz) {
      if (ix == 4 && iy == 4 && iz >= 4 && iz < top) return 3000.0f;
      return iz < 5 ? 2000.0f : 4000.0f;
    });
  };
  // Three nodes: 5 faces with the upper layer, 9 with the lower one.
  const Grid three = grid_with_blob(7);
  const Segmentation s3 = segment(three, {0.1, 5, 0});
  ASSERT_EQ(s3.regions.size(), 2u);
  EXPECT_EQ(s3.label[three.index(4, 4, 4)], s3.label[three.index(0, 0, 9)]);

  // Two nodes: 5 faces each, the tie goes to the lower id (the upper layer).
  const Grid two = grid_with_blob(6);
  const Segmentation s2 = segment(two, {0.1, 5, 0});
  ASSERT_EQ(s2.regions.size(), 2u);
  EXPECT_EQ(s2.label[two.index(4, 4, 5)], 0);
  EXPECT_EQ(s2.regions[0].node_count, 9 * 9 * 5 + 1);  // the layer lost one node, won two
  // The blob is what was merged (the layer it went into kept its id), in the final ids.
  ASSERT_EQ(s2.small_merges.size(), 1u);
  EXPECT_EQ(s2.small_merges[0].nodes, 2);
  EXPECT_EQ(s2.small_merges[0].v_min, 3000.0f);
  EXPECT_EQ(s2.small_merges[0].into, s2.label[two.index(4, 4, 5)]);
}

// Layers 2000 (iz < 4) and 4000 (iz >= 5 + extra), with a bed at iz = 4 .. 4 + extra of
// `bed` m/s between them; spacing 10 m in depth, 20 m across.
Grid bedded(float bed, Index extra) {
  return make_grid(6, 6, 12, 20, 20, 10, [bed, extra](Index, Index, Index iz) {
    if (iz < 4) return 2000.0f;
    return iz <= 4 + extra ? bed : 4000.0f;
  });
}

TEST(Segmentation, OneNodeBedGoesToTheNeighbourOfCloserVelocity) {
  const Grid grid = bedded(3300, 0);
  const Segmentation s = segment(grid, {0.1, 0, -1});
  ASSERT_EQ(s.regions.size(), 2u);
  EXPECT_EQ(s.label[grid.index(2, 2, 4)], s.label[grid.index(2, 2, 11)]);  // 3300 is nearer 4000
  ASSERT_EQ(s.thin_transfers.size(), 1u);
  const ThinTransfer& t = s.thin_transfers[0];
  EXPECT_EQ(t.from, -1);  // nothing of the bed is left
  EXPECT_EQ(t.to, s.label[grid.index(2, 2, 11)]);
  EXPECT_EQ(t.nodes, 36);
  EXPECT_DOUBLE_EQ(t.volume, 100.0 * 100.0 * 10.0);  // the node cells clipped to the box
  EXPECT_FLOAT_EQ(t.from_velocity, 3300.0f);

  // 0 (the default) keeps the bed; a bed two nodes thick is not thin at one spacing, but is
  // at 25 m.
  EXPECT_EQ(segment(grid, {0.1, 0, 0}).regions.size(), 3u);
  EXPECT_EQ(segment(bedded(3300, 1), {0.1, 0, -1}).regions.size(), 3u);
  const Grid thick = bedded(3300, 1);
  const Segmentation at25 = segment(thick, {0.1, 0, 25});
  ASSERT_EQ(at25.regions.size(), 2u);
  // Each node of the two-node bed goes to the nearer side.
  EXPECT_EQ(at25.label[thick.index(1, 1, 4)], at25.label[thick.index(1, 1, 0)]);
  EXPECT_EQ(at25.label[thick.index(1, 1, 5)], at25.label[thick.index(1, 1, 11)]);
}

TEST(Segmentation, ALayerBeginningInTheLastNodeRowGoesToTheOneAbove) {
  // 2000 m/s over 4000 m/s from iz = 11, the bottom row, where x < 3; from iz = 10 (two
  // nodes) where x = 3 and from iz = 7 (five nodes) where x > 3, steep. A fault at x = 3 cuts
  // a one-node bed at iz = 5.
  const auto velocity = [](Index ix, Index, Index iz) {
    if (iz == 5 && ix < 3) return 3000.0f;
    return iz >= (ix < 3 ? 11 : ix == 3 ? 10 : 7) ? 4000.0f : 2000.0f;
  };
  const Grid grid = make_grid(6, 5, 12, 20, 20, 10, velocity);
  // The default moves the bottom row's one-node part (a flat slab between an interface half
  // a cell off the face and the face), not the two-node part beside it, nor the bed inside the
  // grid.
  const Segmentation s = segment(grid, {});
  ASSERT_EQ(s.regions.size(), 3u);
  const std::int32_t upper = s.label[grid.index(0, 0, 0)];
  const std::int32_t lower = s.label[grid.index(4, 2, 11)];
  EXPECT_NE(lower, upper);
  for (Index iy = 0; iy < grid.ny; ++iy) {
    EXPECT_EQ(s.label[grid.index(0, iy, 11)], upper);
    EXPECT_EQ(s.label[grid.index(1, iy, 11)], upper);
    EXPECT_EQ(s.label[grid.index(2, iy, 11)], upper);
    EXPECT_EQ(s.label[grid.index(3, iy, 11)], lower);
  }
  EXPECT_NE(s.label[grid.index(1, 2, 5)], upper);
  ASSERT_EQ(s.thin_transfers.size(), 1u);
  const ThinTransfer& t = s.thin_transfers[0];
  EXPECT_EQ(t.from, lower);
  EXPECT_EQ(t.to, upper);
  EXPECT_EQ(t.nodes, 3 * 5);
  EXPECT_DOUBLE_EQ(t.volume, 50.0 * 80.0 * 5.0);  // the node cells clipped to the box
  EXPECT_EQ(total_volume(s), box_volume(grid));
  // A steep interface's last column (one node at the face, five beside it) stays.
  const Grid steep = make_grid(6, 5, 12, 20, 20, 10, [](Index ix, Index, Index iz) {
    return iz >= (ix < 2 ? 12 : ix == 2 ? 11 : 7) ? 4000.0f : 2000.0f;
  });
  const Segmentation at_steep = segment(steep, {});
  EXPECT_TRUE(at_steep.thin_transfers.empty());
  EXPECT_EQ(at_steep.label[steep.index(2, 2, 11)], at_steep.label[steep.index(5, 2, 11)]);
  // 0 keeps it; 20 m moves the two-node part too.
  SegmentationOptions keep;
  keep.min_face_thickness = 0;
  const Segmentation kept = segment(grid, keep);
  EXPECT_EQ(kept.label[grid.index(1, 2, 11)], kept.label[grid.index(4, 2, 11)]);
  EXPECT_TRUE(kept.thin_transfers.empty());
  const Grid slab = make_grid(6, 5, 12, 20, 20, 10, [](Index ix, Index, Index iz) {
    return iz >= (ix < 3 ? 11 : 10) ? 4000.0f : 2000.0f;
  });
  SegmentationOptions two_nodes;
  two_nodes.min_face_thickness = 20;
  EXPECT_EQ(segment(slab, {}).regions.size(), 2u);
  EXPECT_EQ(segment(slab, two_nodes).regions.size(), 1u);
  SegmentationOptions broken;
  broken.min_face_thickness = std::nan("");
  EXPECT_THROW(segment(grid, broken), InputError);
}

TEST(Segmentation, PointContactThroughALayerGoesToTheLayer) {
  // 2000 below iz = 4, 4000 from iz = 6, a 3000 layer at iz = 4, 5 with a hole at (3, 3): 2000
  // at iz = 4 and 4000 at iz = 5 there, so the outer regions touch through that one grid face.
  const Grid grid = make_grid(7, 7, 10, 1, 1, 1, [](Index ix, Index iy, Index iz) {
    if (ix == 3 && iy == 3 && iz == 4) return 2000.0f;
    if (ix == 3 && iy == 3 && iz == 5) return 4000.0f;
    return iz < 4 ? 2000.0f : iz < 6 ? 3000.0f : 4000.0f;
  });
  const Segmentation s = segment(grid, {0.1, 0, 0});
  ASSERT_EQ(s.regions.size(), 3u);
  const std::int32_t below = s.label[grid.index(0, 0, 0)], above = s.label[grid.index(0, 0, 9)];
  for (std::size_t i = 0; i < s.label.size(); ++i) {
    const auto [ix, iy, iz] = grid.node_of(i);
    if (iz + 1 < grid.nz && s.label[i] == below) {
      EXPECT_NE(s.label[grid.index(ix, iy, iz + 1)], above) << "contact left at " << i;
    }
  }
  const std::int32_t layer = s.label[grid.index(0, 0, 4)];
  EXPECT_TRUE(s.label[grid.index(3, 3, 4)] == layer || s.label[grid.index(3, 3, 5)] == layer);
}

/// The three-layer model of PointContactThroughALayerGoesToTheLayer with holes through the
/// layer at each (ix, iy) of `holes`: 2000 at iz = 4 and 4000 at iz = 5 there.
Grid holed_layer(const std::vector<std::pair<Index, Index>>& holes) {
  return make_grid(8, 8, 10, 1, 1, 1, [holes](Index ix, Index iy, Index iz) {
    const bool hole = std::find(holes.begin(), holes.end(), std::make_pair(ix, iy)) != holes.end();
    if (hole && iz == 4) return 2000.0f;
    if (hole && iz == 5) return 4000.0f;
    return iz < 4 ? 2000.0f : iz < 6 ? 3000.0f : 4000.0f;
  });
}

/// Grid faces between the regions of (0, 0, 0) and (0, 0, 9) left after segmentation.
int outer_contacts(const Grid& grid) {
  const Segmentation s = segment(grid, {0.1, 0, 0});
  const std::int32_t below = s.label[grid.index(0, 0, 0)], above = s.label[grid.index(0, 0, 9)];
  int contacts = 0;
  for (std::size_t i = 0; i < s.label.size(); ++i) {
    const auto [ix, iy, iz] = grid.node_of(i);
    contacts +=
        iz + 1 < grid.nz && s.label[i] == below && s.label[grid.index(ix, iy, iz + 1)] == above;
  }
  return contacts;
}

TEST(Segmentation, DiagonalPointContactsGoToTheLayer) {
  // Holes one node apart diagonally (a layer stepping diagonally as it pinches out leaves
  // such): each contact is a patch of one quad even though the other is within one node.
  EXPECT_EQ(outer_contacts(holed_layer({{3, 3}, {4, 4}})), 0);
  EXPECT_EQ(outer_contacts(holed_layer({{2, 5}, {3, 4}, {4, 3}})), 0);
  // Contacts sharing a grid square make one patch of several quads: kept.
  EXPECT_EQ(outer_contacts(holed_layer({{3, 3}, {3, 4}})), 2);
  EXPECT_EQ(outer_contacts(holed_layer({{3, 3}, {3, 4}, {4, 3}, {4, 4}})), 4);
}

TEST(Segmentation, ThinPartsNeverGoToAirAndKeepTheirRegionWhereOnlyAirIsBeside) {
  // Rock at iz >= 6 under air; a one-node crust at iz = 2 with air on both sides.
  const Grid grid = make_grid(5, 5, 10, 1, 1, 1, [](Index, Index, Index iz) {
    if (iz == 2) return 2500.0f;
    return iz >= 6 ? 3000.0f : 0.0f;
  });
  const Segmentation s = segment(grid, {0.1, 0, -1});
  ASSERT_EQ(s.regions.size(), 2u);
  EXPECT_NE(s.label[grid.index(2, 2, 2)], kAir);
  EXPECT_TRUE(s.thin_transfers.empty());
}

TEST(Segmentation, SmallRegionSurroundedByAirIsKept) {
  const Grid grid = make_grid(8, 8, 8, 1, 1, 1, [](Index ix, Index iy, Index iz) {
    if (iz >= 4) return 2000.0f;
    return ix == 4 && iy == 4 && iz == 1 ? 2000.0f : 0.0f;
  });
  const Segmentation s = segment(grid, {0.1, 10});
  ASSERT_EQ(s.regions.size(), 2u);
  EXPECT_EQ(s.label[grid.index(4, 4, 1)], 1);
  EXPECT_EQ(s.regions[1].node_count, 1);
}

// ---- Manifold cleaning -------------------------------------------------------------------

/// Two layers (label 0 above z = 3, label 1 below), the fixture for third-label defects.
LabelGrid two_layer_labels() {
  LabelGrid g(6, 6, 6);
  for (Index iy = 0; iy < 6; ++iy) {
    for (Index ix = 0; ix < 6; ++ix) {
      for (Index iz = 3; iz < 6; ++iz) g.at(ix, iy, iz) = 1;
    }
  }
  return g;
}

TEST(MakeManifold, CleanLabelsAreUntouched) {
  LabelGrid g = two_layer_labels();
  const auto before = g.label;
  EXPECT_EQ(count_manifold_violations(g.grid, g.label), 0);
  EXPECT_EQ(make_manifold(g.grid, g.label), 0u);
  EXPECT_EQ(g.label, before);
}

TEST(MakeManifold, FaceDiagonalPair) {
  LabelGrid g = two_layer_labels();
  g.at(2, 2, 1) = 2;
  g.at(3, 3, 1) = 2;
  ASSERT_GT(count_manifold_violations(g.grid, g.label), 0);
  EXPECT_EQ(make_manifold(g.grid, g.label), 1u);
  EXPECT_EQ(count_manifold_violations(g.grid, g.label), 0);
  EXPECT_EQ(g.at(2, 2, 1), 2);  // the lower-index node is kept
  EXPECT_EQ(g.at(3, 3, 1), 0);
}

TEST(MakeManifold, BodyDiagonalPair) {
  LabelGrid g = two_layer_labels();
  g.at(2, 2, 3) = 2;
  g.at(3, 3, 4) = 2;
  ASSERT_GT(count_manifold_violations(g.grid, g.label), 0);
  EXPECT_EQ(make_manifold(g.grid, g.label), 1u);
  EXPECT_EQ(count_manifold_violations(g.grid, g.label), 0);
}

/// Label 1 in two blocks, x in [1, 2] and [4, 5], both y and z in [1, 4], joined by one node
/// at x = 3.
LabelGrid bridged_blocks(Index bridge_y, Index bridge_z) {
  LabelGrid g(7, 6, 6);
  for (Index iy = 1; iy <= 4; ++iy) {
    for (Index iz = 1; iz <= 4; ++iz) {
      for (Index ix : {1, 2, 4, 5}) g.at(ix, iy, iz) = 1;
    }
  }
  g.at(3, bridge_y, bridge_z) = 1;
  return g;
}

TEST(MakeManifold, FaceAttachedBridgeIsManifold) {
  LabelGrid g = bridged_blocks(2, 2);
  EXPECT_EQ(count_manifold_violations(g.grid, g.label), 0);
  EXPECT_EQ(make_manifold(g.grid, g.label), 0u);
}

TEST(MakeManifold, EdgeAttachedBridge) {
  // Without the first block's node facing it, the bridge touches that block along four edges
  // only (and the second block face to face).
  LabelGrid g = bridged_blocks(2, 2);
  g.at(2, 2, 2) = 0;
  ASSERT_GT(count_manifold_violations(g.grid, g.label), 0);
  const std::size_t relabelled = make_manifold(g.grid, g.label);
  EXPECT_GE(relabelled, 1u);
  EXPECT_LE(relabelled, 3u);
  EXPECT_EQ(count_manifold_violations(g.grid, g.label), 0);
}

TEST(MakeManifold, CheckerboardBlock) {
  LabelGrid g(8, 8, 8);
  for (Index iy = 2; iy < 6; ++iy) {
    for (Index ix = 2; ix < 6; ++ix) {
      for (Index iz = 2; iz < 6; ++iz) {
        if ((ix + iy + iz) % 2) g.at(ix, iy, iz) = 1;
      }
    }
  }
  ASSERT_GT(count_manifold_violations(g.grid, g.label), 0);
  const std::size_t relabelled = make_manifold(g.grid, g.label);
  EXPECT_EQ(count_manifold_violations(g.grid, g.label), 0);
  EXPECT_LE(relabelled, 32u);  // never worse than wiping out the 32 checkerboard nodes
  EXPECT_GT(relabelled, 0u);
}

TEST(MakeManifold, DiagonalContactAtTheBoxCorner) {
  // Label 1 on a face diagonal at the box corner: the padding closes the non-1 corners off.
  LabelGrid g(4, 4, 4);
  g.at(0, 0, 0) = 1;
  g.at(1, 1, 0) = 1;
  ASSERT_GT(count_manifold_violations(g.grid, g.label), 0);
  EXPECT_EQ(make_manifold(g.grid, g.label), 1u);
  EXPECT_EQ(count_manifold_violations(g.grid, g.label), 0);
}

TEST(MakeManifold, RandomLabelsConvergeToManifold) {
  for (unsigned seed = 1; seed <= 6; ++seed) {
    std::mt19937 random(seed);
    std::uniform_int_distribution<int> pick(-1, 2);
    LabelGrid g(9, 8, 10);
    for (std::int32_t& l : g.label) l = pick(random);
    std::size_t relabelled = 0;
    const auto once = [&] {
      auto label = g.label;
      relabelled = make_manifold(g.grid, label);
      return label;
    };
    const auto cleaned = once();
    EXPECT_EQ(count_manifold_violations(g.grid, cleaned), 0) << "seed " << seed;
    EXPECT_EQ(once(), cleaned) << "seed " << seed;
    std::size_t differing = 0;
    for (std::size_t i = 0; i < cleaned.size(); ++i) differing += cleaned[i] != g.label[i];
    EXPECT_EQ(relabelled, differing) << "seed " << seed;
  }
}

TEST(MakeManifold, NoisyLayersNeedFewChanges) {
  // Layers with sparse single-node defects of a third label: each costs at most a few nodes.
  std::mt19937 random(3);
  std::uniform_int_distribution<int> coordinate(0, 15);
  LabelGrid g(16, 16, 16);
  for (Index i = 0; i < static_cast<Index>(g.label.size()); ++i) {
    g.label[i] = g.grid.node_of(static_cast<std::size_t>(i))[2] < 8 ? 0 : 1;
  }
  for (int defect = 0; defect < 40; ++defect) {
    g.at(coordinate(random), coordinate(random), coordinate(random)) = 2;
  }
  const std::size_t relabelled = make_manifold(g.grid, g.label);
  EXPECT_EQ(count_manifold_violations(g.grid, g.label), 0);
  EXPECT_LE(relabelled, 40u);
}

// ---- Region table ------------------------------------------------------------------------

TEST(RecomputeRegions, RenumbersCanonicallyAndDropsEmptyLabels) {
  const Grid grid = make_grid(2, 1, 4, 2, 2, 2, [](Index ix, Index, Index iz) {
    return static_cast<float>(1000 * (1 + ix) + iz);
  });
  // Node order: (x0: z0..z3), (x1: z0..z3).
  std::vector<std::int32_t> label = {5, 5, kAir, 2, 2, 2, 7, 7};
  const std::vector<Region> regions = recompute_regions(grid, label);
  EXPECT_EQ(label, (std::vector<std::int32_t>{0, 0, kAir, 1, 1, 1, 2, 2}));
  ASSERT_EQ(regions.size(), 3u);
  EXPECT_EQ(regions[1].node_count, 3);
  EXPECT_EQ(regions[1].v_min, 1003.0f);
  EXPECT_EQ(regions[1].v_max, 2001.0f);
  EXPECT_DOUBLE_EQ(regions[1].v_mean, (1003.0 + 2000.0 + 2001.0) / 3);
  // Flat y axis: no volume; the x and z node cells are clipped to the box.
  EXPECT_EQ(regions[0].volume, 0.0);
  EXPECT_EQ(regions[2].v_mean, 2002.5);
}

TEST(RecomputeRegions, AirRelabelledIntoARegionHasNoVelocity) {
  const Grid grid = make_grid(3, 3, 3, 1, 1, 1, [](Index ix, Index iy, Index iz) {
    return ix == 1 && iy == 1 && iz == 1 ? 0.0f : 1500.0f;
  });
  std::vector<std::int32_t> label(grid.node_count(), 0);
  const std::vector<Region> regions = recompute_regions(grid, label);
  ASSERT_EQ(regions.size(), 1u);
  EXPECT_EQ(regions[0].node_count, 27);
  EXPECT_EQ(regions[0].v_min, 1500.0f);
  EXPECT_DOUBLE_EQ(regions[0].v_mean, 1500.0);
  EXPECT_EQ(regions[0].volume, 8.0);
}

}  // namespace
}  // namespace seistet::interfaces
