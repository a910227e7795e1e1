// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// Spring-relaxed isotropic remeshing of the interface complex to the target size.

#include <array>
#include <cstdint>
#include <vector>

#include "interfaces/feature_curves.h"
#include "interfaces/interface_complex.h"
#include "interfaces/size_field.h"

namespace seistet::interfaces {

struct RemeshOptions {
  int iterations = 8;            ///< rounds of split / collapse / flip / relax per patch
  double split_above = 4.0 / 3;  ///< split edges longer than this times h (Botsch-Kobbelt)
  double collapse_below = 0.8;   ///< collapse edges shorter than this times h
  int relaxation_steps = 2;      ///< spring relaxation sweeps per round
  double spring_step = 0.15;     ///< fraction of the net spring force moved per sweep
  double max_normal_turn_deg = 60;  ///< an operation may not turn a triangle normal further
  /// Largest distance (m) of a sized edge's midpoint from the fine surface: longer chords are
  /// split, collapses that would make one are refused. 0 disables; negative (the default) lets
  /// the pipeline set 0.75 of the smallest grid spacing, so interfaces stay within a grid
  /// spacing of the data.
  double max_deviation = -1;
  int threads = 2;               ///< patches remeshed concurrently (result independent of it)
};

struct RemeshStats {
  std::size_t patches = 0;
  std::size_t curves = 0;
  std::size_t curve_vertices_kept = 0;
  int curve_rounds = 0;  ///< passes needed until every patch could coarsen its curves
  double min_angle_deg = 0, mean_min_angle_deg = 0;  ///< of the sized triangles
  std::size_t triangles_below_20_deg = 0;
  std::array<double, 3> worst_triangle_at{0, 0, 0};  ///< centroid, local coordinates
  SidePair worst_triangle_sides;
  /// Sized edge length / h at its midpoint: percentiles.
  double edge_ratio_p05 = 0, edge_ratio_p50 = 0, edge_ratio_p95 = 0;
};

/// Remeshes every patch (the triangles of one SidePair) of the fine complex to the size field.
/// First every feature curve is resampled once (resample_curves) and each patch collapses its
/// curve vertices onto the kept ones, so neighbouring patches share the sized curves exactly;
/// a curve vertex that some patch cannot remove safely is kept everywhere and all patches are
/// redone. Then, with the curves fixed: edge split and collapse to the target length, valence
/// flips, and the seismic paper's truss relaxation (each edge a spring with rest length h at its
/// midpoint) with vertices projected back onto the fine patch. Sized vertices are numbered
/// canonically: kept curve vertices by fine index, then each patch's vertices in patch order.
/// Throws MeshingError when a patch cannot be built (non-manifold input).
SurfaceComplex remesh_complex(const SurfaceComplex& fine, const CurveNetwork& network,
                              const SizeField& size, const RemeshOptions& options,
                              RemeshStats* stats = nullptr);

}  // namespace seistet::interfaces
