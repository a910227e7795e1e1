// SPDX-License-Identifier: AGPL-3.0-or-later
#include "interfaces/model_window.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <tuple>

namespace seistet::interfaces {
namespace {

/// Cell (whole-grid index) and fraction of coordinate u = p / spacing, clamped to the node box
/// exactly as SizeField does it.
void locate(double coordinate, double spacing, std::int64_t grid_count, std::int64_t& cell,
            double& fraction) {
  const double u = std::clamp(coordinate / spacing, 0.0, static_cast<double>(grid_count - 1));
  cell = std::min(static_cast<std::int64_t>(u), std::max<std::int64_t>(grid_count - 2, 0));
  fraction = u - static_cast<double>(cell);
}

/// An empty window: the nodes around [lo, hi] widened by `margin`, clipped to the grid.
ModelWindow window_around(const std::array<std::int64_t, 3>& grid_count,
                          const std::array<double, 3>& spacing, const std::array<double, 3>& lo,
                          const std::array<double, 3>& hi, std::int64_t margin) {
  ModelWindow w;
  w.grid_count = grid_count;
  w.spacing = spacing;
  for (int k = 0; k < 3; ++k) {
    const auto first = static_cast<std::int64_t>(std::floor(lo[k] / spacing[k])) - margin;
    const auto last = static_cast<std::int64_t>(std::ceil(hi[k] / spacing[k])) + margin;
    w.first[k] = std::clamp<std::int64_t>(first, 0, grid_count[k] - 1);
    w.count[k] = std::clamp<std::int64_t>(last, 0, grid_count[k] - 1) - w.first[k] + 1;
  }
  return w;
}

}  // namespace

double ModelWindow::size_at(const double* p) const {
  if (std::isnan(p[0]) || std::isnan(p[1]) || std::isnan(p[2])) {
    return std::numeric_limits<double>::quiet_NaN();
  }
  std::array<std::int64_t, 3> cell;
  std::array<double, 3> f;
  for (int k = 0; k < 3; ++k) {
    locate(p[k], spacing[k], grid_count[k], cell[k], f[k]);
    cell[k] =
        std::clamp<std::int64_t>(cell[k] - first[k], 0, std::max<std::int64_t>(count[k] - 2, 0));
  }
  // On a single-node axis the fraction is 0 and the second node is never weighted.
  const std::int64_t stride_x = count[2], stride_y = count[2] * count[0];
  const std::int64_t step_x = count[0] > 1 ? stride_x : 0, step_y = count[1] > 1 ? stride_y : 0,
                     step_z = count[2] > 1 ? 1 : 0;
  const float* h = size.data() + cell[2] + stride_x * cell[0] + stride_y * cell[1];
  const auto along_z = [&](std::int64_t offset) {
    return h[offset] + f[2] * (static_cast<double>(h[offset + step_z]) - h[offset]);
  };
  const double y0 = along_z(0) + f[0] * (along_z(step_x) - along_z(0));
  const double y1 = along_z(step_y) + f[0] * (along_z(step_y + step_x) - along_z(step_y));
  return y0 + f[1] * (y1 - y0);
}

double ModelWindow::velocity_at(const double* p) const {
  return member_value_at(velocity, mean_velocity, p);
}

double ModelWindow::vs_at(const double* p) const { return member_value_at(vs, mean_vs, p); }

double ModelWindow::rho_at(const double* p) const { return member_value_at(rho, mean_rho, p); }

double ModelWindow::member_value_at(const std::vector<float>& values, double fallback,
                                    const double* p) const {
  std::array<std::int64_t, 3> base;  // window indices
  std::array<double, 3> frac;
  for (int k = 0; k < 3; ++k) {
    locate(p[k], spacing[k], grid_count[k], base[k], frac[k]);
    base[k] -= first[k];
  }
  const auto inside = [&](const std::array<std::int64_t, 3>& q) {
    for (int k = 0; k < 3; ++k) {
      if (q[k] < 0 || q[k] >= count[k]) return false;
    }
    return true;
  };
  double sum = 0, weight = 0;
  for (int c = 0; c < 8; ++c) {
    std::array<std::int64_t, 3> q;
    double w = 1;
    for (int k = 0; k < 3; ++k) {
      const int bit = (c >> k) & 1;
      q[k] = std::min(base[k] + bit, grid_count[k] - 1 - first[k]);
      w *= bit ? frac[k] : 1 - frac[k];
    }
    if (!inside(q)) continue;
    const std::size_t i = index(q[0], q[1], q[2]);
    if (!member[i]) continue;
    sum += w * values[i];
    weight += w;
  }
  if (weight > 1e-12) return sum / weight;
  // Nearest member node within two cells.
  double best = std::numeric_limits<double>::infinity(), value = fallback;
  for (std::int64_t dy = -2; dy <= 3; ++dy) {
    for (std::int64_t dx = -2; dx <= 3; ++dx) {
      for (std::int64_t dz = -2; dz <= 3; ++dz) {
        const std::array<std::int64_t, 3> q{base[0] + dx, base[1] + dy, base[2] + dz};
        if (!inside(q)) continue;
        const std::size_t i = index(q[0], q[1], q[2]);
        if (!member[i]) continue;
        double dist2 = 0;
        for (int k = 0; k < 3; ++k) dist2 += std::pow((q[k] + first[k]) * spacing[k] - p[k], 2);
        if (dist2 < best) {
          best = dist2;
          value = values[i];
        }
      }
    }
  }
  return value;
}

ModelWindow extract_window(const Grid& grid, const std::vector<std::int32_t>& label,
                           std::int32_t member_label, double mean_velocity,
                           const std::array<double, 3>& lo, const std::array<double, 3>& hi,
                           std::int64_t margin, const SizeField* size) {
  ModelWindow w = window_around({grid.nx, grid.ny, grid.nz}, {grid.dx, grid.dy, grid.dz}, lo, hi,
                                margin);
  w.mean_velocity = mean_velocity;
  const std::size_t n = w.node_count();
  w.velocity.resize(n);
  w.member.resize(n);
  if (size) w.size.resize(n);
  for (std::int64_t wy = 0; wy < w.count[1]; ++wy) {
    for (std::int64_t wx = 0; wx < w.count[0]; ++wx) {
      const std::size_t row = grid.index(wx + w.first[0], wy + w.first[1], w.first[2]);
      const std::size_t out = w.index(wx, wy, 0);
      for (std::int64_t wz = 0; wz < w.count[2]; ++wz) {
        w.velocity[out + wz] = grid.velocity[row + wz];
        // An air node that manifold cleaning gave to the region carries no velocity: it must
        // not pull a tet's velocity toward 0 (a tet on a topography got 0 m/s from it).
        w.member[out + wz] =
            label[row + wz] == member_label && !Grid::is_air(grid.velocity[row + wz]);
        if (size) w.size[out + wz] = size->node_sizes()[row + wz];
      }
    }
  }
  // The elastic properties where the grid has them, with their mean over the members as the
  // last fallback (as mean_velocity is for the velocity).
  for (auto [values, window_values, mean] :
       {std::tuple{&grid.vs, &w.vs, &w.mean_vs}, std::tuple{&grid.rho, &w.rho, &w.mean_rho}}) {
    if (values->size() != grid.node_count()) continue;
    window_values->resize(n);
    double sum = 0;
    std::size_t members = 0;
    for (std::int64_t wy = 0; wy < w.count[1]; ++wy) {
      for (std::int64_t wx = 0; wx < w.count[0]; ++wx) {
        const std::size_t row = grid.index(wx + w.first[0], wy + w.first[1], w.first[2]);
        const std::size_t out = w.index(wx, wy, 0);
        for (std::int64_t wz = 0; wz < w.count[2]; ++wz) {
          (*window_values)[out + wz] = (*values)[row + wz];
          if (w.member[out + wz]) {
            sum += (*values)[row + wz];
            ++members;
          }
        }
      }
    }
    *mean = members ? sum / static_cast<double>(members) : 0;
  }
  return w;
}

void encode(const ModelWindow& window, ByteWriter& out) {
  out.put(window.grid_count);
  out.put(window.first);
  out.put(window.count);
  out.put(window.spacing);
  out.put_vector(window.size);
  out.put_vector(window.velocity);
  out.put_vector(window.member);
  out.put(window.mean_velocity);
  out.put_vector(window.vs);
  out.put_vector(window.rho);
  out.put(window.mean_vs);
  out.put(window.mean_rho);
}

ModelWindow decode_model_window(ByteReader& in) {
  ModelWindow w;
  w.grid_count = in.get<std::array<std::int64_t, 3>>();
  w.first = in.get<std::array<std::int64_t, 3>>();
  w.count = in.get<std::array<std::int64_t, 3>>();
  w.spacing = in.get<std::array<double, 3>>();
  bool consistent = true;
  for (int k = 0; k < 3; ++k) {
    consistent = consistent && w.spacing[k] > 0 && w.count[k] >= 1 && w.first[k] >= 0 &&
                 w.first[k] + w.count[k] <= w.grid_count[k];
  }
  if (!consistent) throw std::runtime_error("model window: its box is not inside its grid");
  w.size = in.get_vector<float>();
  w.velocity = in.get_vector<float>();
  w.member = in.get_vector<std::uint8_t>();
  w.mean_velocity = in.get<double>();
  w.vs = in.get_vector<float>();
  w.rho = in.get_vector<float>();
  w.mean_vs = in.get<double>();
  w.mean_rho = in.get<double>();
  const std::size_t n = w.node_count();
  const auto fits = [n](std::size_t size) { return size == 0 || size == n; };
  if (w.size.size() != n || !fits(w.velocity.size()) || !fits(w.member.size()) ||
      !fits(w.vs.size()) || !fits(w.rho.size())) {
    throw std::runtime_error("model window: its arrays do not match its node count");
  }
  return w;
}

ModelWindow extract_size_window(const SizeField& size, const std::array<double, 3>& lo,
                                const std::array<double, 3>& hi, std::int64_t margin) {
  const auto grid_count = size.node_count();
  ModelWindow w = window_around(grid_count, size.spacing(), lo, hi, margin);
  w.size.resize(w.node_count());
  const auto& node_h = size.node_sizes();
  for (std::int64_t wy = 0; wy < w.count[1]; ++wy) {
    for (std::int64_t wx = 0; wx < w.count[0]; ++wx) {
      // Grid::index order: z fastest, then x, then y.
      const auto row = static_cast<std::size_t>(
          w.first[2] + grid_count[2] * ((wx + w.first[0]) + grid_count[0] * (wy + w.first[1])));
      std::copy_n(node_h.begin() + static_cast<std::ptrdiff_t>(row), w.count[2],
                  w.size.begin() + static_cast<std::ptrdiff_t>(w.index(wx, wy, 0)));
    }
  }
  return w;
}

}  // namespace seistet::interfaces
