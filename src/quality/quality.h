// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// Element quality measures (Table 1 of the medical paper) and size / time-step figures.

#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "core/tet_mesh.h"

namespace seistet::quality {

struct TetShape {
  double volume = 0;        ///< signed, positive for (v1-v0)x(v2-v0).(v3-v0) > 0
  double min_dihedral = 0;  ///< degrees
  double max_dihedral = 0;  ///< degrees
  double inradius = 0;
  double circumradius = 0;
  double radius_ratio = 0;  ///< 3 r / R, 1 for the regular tet
  double aspect_ratio = 0;  ///< R / (3 r), 1 for the regular tet
  double mean_edge = 0;
};

/// Shape of the tet with corners p[0..3] (each x, y, z). Orientation only changes the sign of
/// the volume: angles, radii and ratios use |volume|. A degenerate (flat or collapsed) tet has
/// inradius 0, circumradius +inf, aspect_ratio +inf and radius_ratio 0; dihedral angles next to
/// a zero-area face count as 0.
TetShape tet_shape(const std::array<const double*, 4>& p);

struct MinMeanMax {
  double min = 0, mean = 0, max = 0;
};

/// Tets whose smallest dihedral angle is below this are counted as slivers.
inline constexpr double kSliverDihedralDegrees = 10;

/// Whole-mesh figures. Per-tet arrays of the mesh (region, velocity, target_size) may be empty;
/// the figures that need them are then left empty / 0. An empty mesh gives an all-zero report.
struct QualityReport {
  std::uint64_t tets = 0, vertices = 0;
  std::vector<std::pair<std::int32_t, std::uint64_t>> tets_per_region;  ///< sorted by region
  double volume = 0;                ///< sum of signed volumes (inverted tets subtract)
  std::uint64_t inverted_tets = 0;  ///< volume <= 0
  std::uint64_t sliver_tets = 0;    ///< min dihedral < kSliverDihedralDegrees
  /// Degrees. min = smallest angle in the mesh, mean = mean over tets of each tet's smallest
  /// angle, max = largest angle in the mesh.
  MinMeanMax dihedral;
  /// Over tets. A degenerate tet makes the aspect ratio max and mean +inf (null in JSON).
  MinMeanMax aspect_ratio, radius_ratio;
  /// Achieved / target size per tet: mean edge length over TetMesh::target_size; nearest-rank
  /// percentiles. Tets without a positive finite target are left out.
  double size_ratio_p01 = 0, size_ratio_p50 = 0, size_ratio_p99 = 0;
  double size_ratio_min = 0, size_ratio_max = 0;
  /// min_e(r_in/v) / min_e(h_target/(sqrt(24) v)): achieved explicit time step over the one a mesh
  /// of regular tets of target size would allow (1 = ideal; 1/sqrt(24) ~ 0.2041 is r_in/edge of
  /// the regular tet). Needs velocity and target_size; tets without a positive finite velocity and
  /// target are left out.
  double cfl_efficiency = 0;
  /// Centroid of the tet with the smallest dihedral angle, model coordinates (origin added).
  std::array<double, 3> worst_dihedral_at{0, 0, 0};

  /// Raw figures that let reports of disjoint tet sets be combined: the two minima behind
  /// cfl_efficiency (+inf when undefined), and the size ratios counted in kRatioBins bins of
  /// log2(ratio) of width 1 / kRatioBinsPerOctave centred on ratio 1 (outliers in the end bins).
  double min_inradius_over_velocity = 0, min_target_over_velocity = 0;
  std::vector<std::uint64_t> size_ratio_histogram;
};

inline constexpr int kRatioBinsPerOctave = 256;
inline constexpr int kRatioBins = 16 * kRatioBinsPerOctave;  ///< ratios 1/256 .. 256

/// Single serial pass plus a selection for the percentiles. Throws std::invalid_argument when a
/// non-empty per-tet array does not have one entry per tet or a vertex index is out of range.
QualityReport assess(const TetMesh& mesh);

/// The report of the union of disjoint tet sets, combined in the given order (so the result does
/// not depend on how the sets were spread over ranks). Percentiles come from the histograms and
/// are exact to a bin (0.27 %), clamped to the exact min and max; `vertices` is the sum (the
/// caller sets it when sets share vertices); everything else is exact.
QualityReport combine(const std::vector<QualityReport>& parts);

/// JSON object text (pretty-printed) of the report.
std::string to_json(const QualityReport& report);
/// A few lines for stdout.
std::string summary(const QualityReport& report);

}  // namespace seistet::quality
