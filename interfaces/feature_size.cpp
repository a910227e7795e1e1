// SPDX-License-Identifier: AGPL-3.0-or-later
#include "interfaces/feature_size.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "core/parallel.h"
#include "interfaces/segmentation.h"

namespace seistet::interfaces {

std::vector<float> thickness_size_bound(const Grid& grid, const std::vector<std::int32_t>& label,
                                        double factor, double radius, double floor, int threads) {
  const std::int64_t nx = grid.nx, ny = grid.ny, nz = grid.nz;
  const std::array<double, 3> d{grid.dx, grid.dy, grid.dz};
  const std::array<std::int64_t, 3> stride{nz, nz * nx, 1};  // linear index step along x, y, z
  constexpr float kInf = std::numeric_limits<float>::infinity();
  const std::size_t n = grid.node_count();
  auto inside = [&](std::int64_t x, std::int64_t y, std::int64_t z) {
    return x >= 0 && y >= 0 && z >= 0 && x < nx && y < ny && z < nz;
  };
  // Nodes at least one node away from every face of the box: all 26 neighbours exist.
  auto deep = [&](std::int64_t x, std::int64_t y, std::int64_t z) {
    return x > 0 && y > 0 && z > 0 && x + 1 < nx && y + 1 < ny && z + 1 < nz;
  };

  // Distance to another label: seeds half a spacing from each node next to another label.
  std::vector<float> dist(n, kInf);
  run_parallel_ranges(ny, threads, [&](std::int64_t y0, std::int64_t y1) {
    for (std::int64_t iy = y0; iy < y1; ++iy) {
      for (std::int64_t ix = 0; ix < nx; ++ix) {
        for (std::int64_t iz = 0; iz < nz; ++iz) {
          const std::size_t i = grid.index(ix, iy, iz);
          if (label[i] == kAir) continue;
          const std::array<std::int64_t, 3> at{ix, iy, iz};
          const std::array<std::int64_t, 3> count{nx, ny, nz};
          for (int axis = 0; axis < 3; ++axis) {
            for (int sign : {-1, 1}) {
              const std::int64_t q = at[axis] + sign;
              if (q < 0 || q >= count[axis]) continue;
              if (label[i + sign * stride[axis]] != label[i]) {
                dist[i] = std::min(dist[i], static_cast<float>(0.5 * d[axis]));
              }
            }
          }
        }
      }
    }
  });
  // Chamfer sweeps through same-label nodes: forward over the 13 earlier neighbours, backward
  // over the 13 later ones. Only distances below `radius` matter below. Each sweep depends on
  // its own earlier results, so it runs on one thread.
  struct Offset {
    std::int64_t x, y, z, linear;
    float length;
  };
  std::vector<Offset> earlier;
  for (std::int64_t oy = -1; oy <= 1; ++oy) {
    for (std::int64_t ox = -1; ox <= 1; ++ox) {
      for (std::int64_t oz = -1; oz <= 1; ++oz) {
        if (oz + 3 * (ox + 3 * oy) >= 0) continue;
        const double length =
            std::sqrt(std::pow(ox * d[0], 2) + std::pow(oy * d[1], 2) + std::pow(oz * d[2], 2));
        earlier.push_back({ox, oy, oz, ox * stride[0] + oy * stride[1] + oz * stride[2],
                           static_cast<float>(length)});
      }
    }
  }
  const auto cap = static_cast<float>(radius);
  auto sweep = [&](std::int64_t direction) {
    for (std::int64_t sy = 0; sy < ny; ++sy) {
      const std::int64_t iy = direction > 0 ? sy : ny - 1 - sy;
      for (std::int64_t sx = 0; sx < nx; ++sx) {
        const std::int64_t ix = direction > 0 ? sx : nx - 1 - sx;
        for (std::int64_t sz = 0; sz < nz; ++sz) {
          const std::int64_t iz = direction > 0 ? sz : nz - 1 - sz;
          const std::size_t i = grid.index(ix, iy, iz);
          if (label[i] == kAir) continue;
          float best = dist[i];
          const bool all_inside = deep(ix, iy, iz);
          for (const Offset& o : earlier) {
            if (!all_inside &&
                !inside(ix + direction * o.x, iy + direction * o.y, iz + direction * o.z)) {
              continue;
            }
            const std::size_t j = i + direction * o.linear;
            if (dist[j] < cap && label[j] == label[i]) best = std::min(best, dist[j] + o.length);
          }
          dist[i] = best;
        }
      }
    }
  };
  sweep(+1);
  sweep(-1);

  // Largest distance within `radius` through the region: repeated 6-neighbour maxima. Nodes
  // deeper than `radius` already hold a large enough value and are skipped.
  const double step = std::min({d[0], d[1], d[2]});
  const int rounds = static_cast<int>(std::ceil(radius / step));
  std::vector<std::size_t> near;  // nodes closer than `radius` to another label
  for (std::size_t i = 0; i < n; ++i) {
    if (label[i] != kAir && dist[i] < cap) near.push_back(i);
  }
  std::vector<float> widest = dist, updated(near.size());
  dist = {};
  for (int r = 0; r < rounds; ++r) {
    run_parallel_ranges(static_cast<std::int64_t>(near.size()), threads,
                        [&](std::int64_t k0, std::int64_t k1) {
                          for (std::int64_t k = k0; k < k1; ++k) {
                            const std::size_t i = near[k];
                            const auto [ix, iy, iz] = grid.node_of(i);
                            const std::array<std::int64_t, 3> at{ix, iy, iz};
                            const std::array<std::int64_t, 3> count{nx, ny, nz};
                            float best = widest[i];
                            for (int axis = 0; axis < 3; ++axis) {
                              for (int sign : {-1, 1}) {
                                const std::int64_t q = at[axis] + sign;
                                if (q < 0 || q >= count[axis]) continue;
                                const std::size_t j = i + sign * stride[axis];
                                if (label[j] == label[i]) best = std::max(best, widest[j]);
                              }
                            }
                            updated[k] = best;
                          }
                        });
    for (std::size_t k = 0; k < near.size(); ++k) widest[near[k]] = updated[k];
  }
  std::vector<float> bound(n, kInf);
  run_parallel_ranges(static_cast<std::int64_t>(n), threads, [&](std::int64_t i0, std::int64_t i1) {
    for (std::int64_t i = i0; i < i1; ++i) {
      if (label[i] == kAir) continue;
      bound[i] = static_cast<float>(std::max(floor, factor * 2.0 * widest[i]));
    }
  });
  return bound;
}

}  // namespace seistet::interfaces
