// SPDX-License-Identifier: AGPL-3.0-or-later
#include "interfaces/size_field.h"

#include <algorithm>
#include <stdexcept>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <sstream>
#include <string>

#include "core/errors.h"

namespace seistet::interfaces {
namespace {

using Index = std::int64_t;

[[noreturn]] void throw_option(const std::string& name, const std::string& rule, double value) {
  std::ostringstream msg;
  msg << name << " must be " << rule << " (got " << value << ")";
  throw InputError(msg.str());
}

void check_options(const SizeOptions& options) {
  if (!(options.fmax > 0) || std::isinf(options.fmax)) {
    throw_option("--fmax", "finite and > 0", options.fmax);
  }
  if (!(options.epw > 0) || std::isinf(options.epw)) {
    throw_option("--epw", "finite and > 0", options.epw);
  }
  if (!(options.hmin >= 0) || std::isinf(options.hmin)) {
    throw_option("--hmin", "finite and >= 0", options.hmin);
  }
  if (!(options.hmax > 0)) throw_option("--hmax", "> 0", options.hmax);
  if (!(options.grading > 0) || std::isinf(options.grading)) {
    throw_option("--grading", "finite and > 0", options.grading);
  }
  if (!(options.thickness_factor >= 0) || std::isinf(options.thickness_factor)) {
    throw_option("thickness factor", "finite and >= 0", options.thickness_factor);
  }
  if (!(options.thickness_floor_spacings >= 0) || std::isinf(options.thickness_floor_spacings)) {
    throw_option("thickness floor", "finite and >= 0 grid spacings",
                 options.thickness_floor_spacings);
  }
  if (options.hmin > options.hmax) {
    std::ostringstream msg;
    msg << "--hmin must be <= --hmax (got --hmin " << options.hmin << " > --hmax " << options.hmax
        << ")";
    throw InputError(msg.str());
  }
}

void check_grid(const Grid& grid) {
  if (grid.nx < 1 || grid.ny < 1 || grid.nz < 1 || grid.velocity.size() != grid.node_count()) {
    std::ostringstream msg;
    msg << "velocity grid of " << grid.nx << " x " << grid.ny << " x " << grid.nz << " nodes holds "
        << grid.velocity.size() << " values";
    throw InputError(msg.str());
  }
  for (const double spacing : {grid.dx, grid.dy, grid.dz}) {
    if (!(spacing > 0) || std::isinf(spacing)) {
      std::ostringstream msg;
      msg << "grid spacing must be finite and > 0 (got " << grid.dx << ", " << grid.dy << ", "
          << grid.dz << ")";
      throw InputError(msg.str());
    }
  }
}

/// a + b rounded towards -inf (a >= 0 or +inf, b > 0 finite), so that a relaxed size never
/// exceeds its bound even by rounding: h(p) <= h(q) + step holds exactly for the stored floats.
/// Branch-free (TwoSum error, then one ulp down if the rounded sum is too large) so the row
/// loops vectorize.
inline float add_round_down(float a, float b) {
  const float sum = a + b;
  const float b_part = sum - a;
  const float error = (a - (sum - b_part)) + (b - b_part);  // exact: a + b = sum + error
  std::int32_t bits;
  std::memcpy(&bits, &sum, sizeof bits);
  bits -= error < 0;  // sum > 0, so the next float below is one bit pattern lower
  float lowered;
  std::memcpy(&lowered, &bits, sizeof lowered);
  return lowered;  // +inf stays +inf: its error is NaN
}

/// g * |offset| for offsets in {-1, 0, 1}^3, rounded down to float.
struct Steps {
  /// step[|ox| + 2 |oy|][|oz|]
  float step[4][2];
  Steps(double dx, double dy, double dz, double grading) {
    for (int xy = 0; xy < 4; ++xy) {
      for (int z = 0; z < 2; ++z) {
        const double ox = (xy & 1) * dx, oy = (xy >> 1) * dy, oz = z * dz;
        const double exact = grading * std::sqrt(ox * ox + oy * oy + oz * oz);
        float rounded = static_cast<float>(exact);
        if (rounded > exact) rounded = std::nextafter(rounded, 0.0f);
        step[xy][z] = rounded;
      }
    }
  }
};

/// dst[i] = min(dst[i], src[i + oz] + step) over oz in {-1, 0, 1}; returns whether any
/// value dropped. `straight` is the step for oz = 0, `diagonal` for oz = +-1.
bool relax_from_row(float* dst, const float* src, Index n, float straight, float diagonal) {
  Index dropped = 0;  // a count rather than a flag: GCC vectorizes the sum, not the or
  const auto relax = [&](Index i, float candidate) {
    const float old = dst[i];
    dropped += candidate < old;
    dst[i] = std::min(old, candidate);
  };
  if (n == 1) {
    relax(0, add_round_down(src[0], straight));
    return dropped != 0;
  }
  relax(0, std::min(add_round_down(src[0], straight), add_round_down(src[1], diagonal)));
  for (Index i = 1; i < n - 1; ++i) {
    const float from_side =
        std::min(add_round_down(src[i - 1], diagonal), add_round_down(src[i + 1], diagonal));
    relax(i, std::min(add_round_down(src[i], straight), from_side));
  }
  relax(n - 1,
        std::min(add_round_down(src[n - 1], straight), add_round_down(src[n - 2], diagonal)));
  return dropped != 0;
}

/// One raster sweep over the grid, forward (direction +1: each node relaxed from its 13
/// neighbours earlier in index order) or backward (-1: from the 13 later ones). Returns whether
/// any value dropped.
bool sweep(std::vector<float>& h, Index nx, Index ny, Index nz, const Steps& steps, int direction) {
  bool dropped = false;
  const Index first_y = direction > 0 ? 0 : ny - 1, first_x = direction > 0 ? 0 : nx - 1;
  const Index behind = -direction;
  // Rows (x, y) visited before row (ix, iy): the whole previous y plane, then the previous x.
  constexpr int kRowOffsets[4][2] = {{-1, -1}, {0, -1}, {1, -1}, {-1, 0}};
  for (Index iy = first_y; iy >= 0 && iy < ny; iy += direction) {
    for (Index ix = first_x; ix >= 0 && ix < nx; ix += direction) {
      float* row = h.data() + nz * (ix + nx * iy);
      for (const auto& offset : kRowOffsets) {
        const Index sx = ix + direction * offset[0], sy = iy + direction * offset[1];
        if (sx < 0 || sx >= nx || sy < 0 || sy >= ny) continue;
        const int xy = (offset[0] != 0) + 2 * (offset[1] != 0);
        dropped |= relax_from_row(row, h.data() + nz * (sx + nx * sy), nz, steps.step[xy][0],
                                  steps.step[xy][1]);
      }
      // Within the row the dependency is sequential.
      const float step_z = steps.step[0][1];
      const Index first_z = direction > 0 ? 1 : nz - 2;
      for (Index iz = first_z; iz >= 0 && iz < nz; iz += direction) {
        const float candidate = add_round_down(row[iz + behind], step_z);
        if (candidate < row[iz]) {
          row[iz] = candidate;
          dropped = true;
        }
      }
    }
  }
  return dropped;
}

}  // namespace

SizeField::SizeField(const Grid& grid, const SizeOptions& options)
    : nx_(grid.nx), ny_(grid.ny), nz_(grid.nz), dx_(grid.dx), dy_(grid.dy), dz_(grid.dz),
      grading_(options.grading) {
  check_options(options);
  check_grid(grid);

  // Air starts unbounded (or at hmax) and takes the graded size of the domain next to it.
  const float air_size = static_cast<float>(options.hmax);
  const double per_velocity = 1.0 / (options.fmax * options.epw);
  node_h_.resize(grid.node_count());
  bool any_velocity = false;
  const bool by_vs = options.size_by_vs && grid.vs.size() == grid.node_count();
  for (std::size_t i = 0; i < node_h_.size(); ++i) {
    const float vp = grid.velocity[i];
    if (Grid::is_air(vp)) {
      node_h_[i] = air_size;
    } else {
      const float v = by_vs && grid.vs[i] > 0 ? grid.vs[i] : vp;
      node_h_[i] = static_cast<float>(std::clamp(v * per_velocity, options.hmin, options.hmax));
      any_velocity = true;
    }
  }
  // Grading spreads finite sizes to every node of the (connected) grid, so only a grid
  // without velocity would keep air unbounded.
  if (!any_velocity) {
    throw InputError("velocity grid holds no velocity node (every value is <= 0 or NaN)");
  }

  grade();
}

void SizeField::limit(const std::vector<float>& upper) {
  if (upper.size() != node_h_.size()) throw std::invalid_argument("SizeField::limit: size mismatch");
  for (std::size_t i = 0; i < node_h_.size(); ++i) node_h_[i] = std::min(node_h_[i], upper[i]);
  grade();
}

void SizeField::shrink(const std::vector<SizeSpot>& spots) {
  if (spots.empty()) return;
  const double spacing[3] = {dx_, dy_, dz_};
  const Index count[3] = {nx_, ny_, nz_};
  for (const SizeSpot& spot : spots) {
    // The nodes of the ball's bounding box, clamped to the grid.
    Index lo[3], hi[3];
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::clamp<Index>(
          static_cast<Index>(std::ceil((spot.centre[k] - spot.radius) / spacing[k])), 0, count[k]);
      hi[k] = std::clamp<Index>(
          static_cast<Index>(std::floor((spot.centre[k] + spot.radius) / spacing[k])), -1,
          count[k] - 1);
    }
    for (Index iy = lo[1]; iy <= hi[1]; ++iy) {
      for (Index ix = lo[0]; ix <= hi[0]; ++ix) {
        for (Index iz = lo[2]; iz <= hi[2]; ++iz) {
          const double d[3] = {ix * dx_ - spot.centre[0], iy * dy_ - spot.centre[1],
                               iz * dz_ - spot.centre[2]};
          if (d[0] * d[0] + d[1] * d[1] + d[2] * d[2] > spot.radius * spot.radius) continue;
          float& h = node_h_[static_cast<std::size_t>(iz + nz_ * (ix + nx_ * iy))];
          h = static_cast<float>(h * spot.factor);
        }
      }
    }
  }
  grade();
}

void SizeField::grade() {
  const Steps steps(dx_, dy_, dz_, grading_);
  for (bool dropped = true; dropped;) {
    const bool forward = sweep(node_h_, nx_, ny_, nz_, steps, +1);
    const bool backward = sweep(node_h_, nx_, ny_, nz_, steps, -1);
    dropped = forward || backward;
  }
  const auto [min_it, max_it] = std::minmax_element(node_h_.begin(), node_h_.end());
  min_h_ = *min_it;
  max_h_ = *max_it;
}

void SizeField::size_at(const double* points, std::size_t n, double* h_out) const {
  // Cell index and fraction along one axis, the point clamped into the node box.
  const auto locate = [](double coordinate, double spacing, Index count, Index& cell,
                         double& fraction) {
    const double last = static_cast<double>(count - 1);
    const double u = std::clamp(coordinate / spacing, 0.0, last);
    cell = std::min(static_cast<Index>(u), std::max<Index>(count - 2, 0));
    fraction = u - static_cast<double>(cell);
  };
  const Index stride_x = nz_, stride_y = nz_ * nx_;
  for (std::size_t p = 0; p < n; ++p) {
    const double* point = points + 3 * p;
    if (std::isnan(point[0]) || std::isnan(point[1]) || std::isnan(point[2])) {
      h_out[p] = std::numeric_limits<double>::quiet_NaN();
      continue;
    }
    Index ix, iy, iz;
    double fx, fy, fz;
    locate(point[0], dx_, nx_, ix, fx);
    locate(point[1], dy_, ny_, iy, fy);
    locate(point[2], dz_, nz_, iz, fz);
    // On a single-node axis the fraction is 0 and the second node is never weighted.
    const Index step_x = nx_ > 1 ? stride_x : 0, step_y = ny_ > 1 ? stride_y : 0,
                step_z = nz_ > 1 ? 1 : 0;
    const float* h = node_h_.data() + iz + stride_x * ix + stride_y * iy;
    const auto along_z = [&](Index offset) {
      return h[offset] + fz * (static_cast<double>(h[offset + step_z]) - h[offset]);
    };
    const double y0 = along_z(0) + fx * (along_z(step_x) - along_z(0));
    const double y1 = along_z(step_y) + fx * (along_z(step_y + step_x) - along_z(step_y));
    h_out[p] = y0 + fy * (y1 - y0);
  }
}

double SizeField::size_at(double x, double y, double z) const {
  const double point[3] = {x, y, z};
  double h;
  size_at(point, 1, &h);
  return h;
}

}  // namespace seistet::interfaces
