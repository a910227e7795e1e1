// SPDX-License-Identifier: AGPL-3.0-or-later
#include "interfaces/velocity_sampler.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace seistet::interfaces {

double RegionVelocity::at(std::int32_t region, const double* p) const {
  const std::array<std::int64_t, 3> n{grid_.nx, grid_.ny, grid_.nz};
  const std::array<double, 3> d{grid_.dx, grid_.dy, grid_.dz};
  std::array<std::int64_t, 3> base;
  std::array<double, 3> frac;
  for (int k = 0; k < 3; ++k) {
    const double u = std::clamp(p[k] / d[k], 0.0, static_cast<double>(n[k] - 1));
    base[k] = std::min<std::int64_t>(static_cast<std::int64_t>(u), std::max<std::int64_t>(n[k] - 2, 0));
    frac[k] = u - base[k];
  }
  double sum = 0, weight = 0;
  for (int c = 0; c < 8; ++c) {
    std::array<std::int64_t, 3> q;
    double w = 1;
    for (int k = 0; k < 3; ++k) {
      const int bit = (c >> k) & 1;
      q[k] = std::min(base[k] + bit, n[k] - 1);
      w *= bit ? frac[k] : 1 - frac[k];
    }
    const std::size_t i = grid_.index(q[0], q[1], q[2]);
    if (seg_.label[i] != region) continue;
    sum += w * grid_.velocity[i];
    weight += w;
  }
  if (weight > 1e-12) return sum / weight;
  // Nearest node of the region within two cells.
  double best = std::numeric_limits<double>::infinity(), value = seg_.regions.at(region).v_mean;
  for (std::int64_t dy = -2; dy <= 3; ++dy) {
    for (std::int64_t dx = -2; dx <= 3; ++dx) {
      for (std::int64_t dz = -2; dz <= 3; ++dz) {
        const std::array<std::int64_t, 3> q{base[0] + dx, base[1] + dy, base[2] + dz};
        if (q[0] < 0 || q[1] < 0 || q[2] < 0 || q[0] >= n[0] || q[1] >= n[1] || q[2] >= n[2]) {
          continue;
        }
        const std::size_t i = grid_.index(q[0], q[1], q[2]);
        if (seg_.label[i] != region) continue;
        double dist2 = 0;
        for (int k = 0; k < 3; ++k) dist2 += std::pow(q[k] * d[k] - p[k], 2);
        if (dist2 < best) {
          best = dist2;
          value = grid_.velocity[i];
        }
      }
    }
  }
  return value;
}

}  // namespace seistet::interfaces
