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
};

}  // namespace seistet
