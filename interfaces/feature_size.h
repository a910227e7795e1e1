// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// Local thickness of the regions: where a region is thinner than the target size, the size
// must shrink or the sized surfaces of its two sides cut through each other's region.

#include <cstdint>
#include <vector>

#include "core/grid.h"

namespace seistet::interfaces {

/// Per node, an upper bound on h from the thickness of the node's region around it:
/// `factor` * 2 * (largest distance to another label among the region's nodes within
/// `radius` metres, reached through the region). The distance to another label is a chamfer
/// distance seeded half a spacing from each node that has a neighbour of another label (the
/// interface lies midway); the box faces are not interfaces. Nodes of thick regions get a bound
/// of at least `factor` * 2 * `radius`, so choose `radius` >= h_max / 2. Bounds are never below
/// `floor`. Air nodes get +inf. `threads` share the passes that allow it (same result).
std::vector<float> thickness_size_bound(const Grid& grid, const std::vector<std::int32_t>& label,
                                        double factor, double radius, double floor,
                                        int threads = 1);

}  // namespace seistet::interfaces
