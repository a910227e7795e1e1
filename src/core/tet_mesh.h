// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// The volume mesh handed to writers and the quality report.

#include <array>
#include <cstdint>
#include <vector>

namespace seistet {

/// Conforming tetrahedral mesh. Coordinates are local (relative to `origin`, metres, x y z with
/// z = depth as in the model); add `origin` to get model coordinates.
struct TetMesh {
  std::array<double, 3> origin{0, 0, 0};
  std::vector<double> coords;         ///< 3 per vertex (x, y, z)
  std::vector<std::uint64_t> tets;    ///< 4 vertex indices per tet, positively oriented
  std::vector<std::int32_t> region;   ///< one per tet
  std::vector<float> velocity;        ///< one per tet: model velocity at the centroid, m/s
  std::vector<float> target_size;     ///< one per tet: target edge length at the centroid, m

  std::size_t vertex_count() const { return coords.size() / 3; }
  std::size_t tet_count() const { return tets.size() / 4; }

  /// (v1-v0)x(v2-v0).(v3-v0) / 6 of tet t, in floating point (orientation decisions use exact
  /// predicates instead).
  double signed_volume(std::size_t t) const {
    const std::uint64_t* v = &tets[4 * t];
    const double* a = &coords[3 * v[0]];
    double u[3][3];
    for (int c = 0; c < 3; ++c) {
      for (int k = 0; k < 3; ++k) u[c][k] = coords[3 * v[c + 1] + k] - a[k];
    }
    return (u[0][0] * (u[1][1] * u[2][2] - u[1][2] * u[2][1]) -
            u[0][1] * (u[1][0] * u[2][2] - u[1][2] * u[2][0]) +
            u[0][2] * (u[1][0] * u[2][1] - u[1][1] * u[2][0])) / 6.0;
  }
};

}  // namespace seistet
