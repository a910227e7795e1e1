// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// Small 3-vector helpers for geometry on plain coordinate arrays (x, y, z).

#include <array>
#include <cmath>

namespace seistet {

using Vec3 = std::array<double, 3>;

/// a - b for points given as 3 doubles each.
inline Vec3 sub(const double* a, const double* b) {
  return {a[0] - b[0], a[1] - b[1], a[2] - b[2]};
}
inline Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
inline double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
inline double norm(const Vec3& a) { return std::sqrt(dot(a, a)); }

}  // namespace seistet
