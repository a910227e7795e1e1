// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// Feature curves of an interface complex and their resampling to the target size.

#include <array>
#include <cstdint>
#include <vector>

#include "interfaces/interface_complex.h"
#include "interfaces/size_field.h"

namespace seistet::interfaces {

/// Chains of feature edges (where triangles of different SidePairs meet: three or more regions,
/// or a region and two box faces). A curve runs between corners: vertices where the number of
/// feature edges is not two or where the set of SidePairs around the edges changes. A closed
/// loop without corner starts at its smallest vertex and repeats it at the end.
struct CurveNetwork {
  std::vector<std::vector<std::uint32_t>> curves;  ///< vertex chains of the fine complex
  std::vector<std::uint8_t> on_curve;              ///< per fine vertex: 1 on a feature curve
  std::vector<std::array<std::uint32_t, 2>> edges;  ///< the feature edges, sorted
};

CurveNetwork trace_feature_curves(const SurfaceComplex& fine);

/// Chooses the vertices each curve keeps: its ends, and interior vertices nearest to equal steps
/// of the normalised length integral(ds / h), so that sized edges are about h long. Vertices
/// already marked in `keep` stay kept. Two curves with the same ends keep at least one interior
/// vertex each, so no two sized curves collapse onto one edge. Returns per fine vertex 1 = kept.
std::vector<std::uint8_t> resample_curves(const SurfaceComplex& fine, const CurveNetwork& network,
                                          const SizeField& size, std::vector<std::uint8_t> keep);

}  // namespace seistet::interfaces
