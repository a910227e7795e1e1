// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// Target edge length h(x) on the grid: velocity-proportional, clamped, graded.

#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include "core/grid.h"

namespace seistet::interfaces {

struct SizeOptions {
  double fmax = 5.0;  ///< highest frequency to propagate, Hz
  double epw = 4.0;   ///< elements per (minimum) wavelength
  double hmin = 0.0;  ///< lower clamp of h, m
  double hmax = std::numeric_limits<double>::infinity();  ///< upper clamp of h, m
  double grading = 0.3;  ///< bound on |grad h|
  /// h is also bounded by this times the local thickness of the region (0: no bound), so that a
  /// layer or a body's rim thinner than h still gets elements across it. Applied by the pipeline
  /// (thickness_size_bound) once the regions are known.
  double thickness_factor = 1.0;
  /// The thickness bound never goes below this many of the smallest grid spacings (nor below
  /// hmin). A bed one or two nodes thick has a bound of 1 spacing (twice the half spacing from
  /// its nodes to its interfaces), so this sets its elements. With 2, beds that the smoothed
  /// surfaces make 0.2-1 spacing thick got tets two spacings long: flat tets of four vertices of
  /// one surface, with no room for a point inside. 1.5 on 300 random models at 4 cells: pass
  /// 248 -> 260, median solver work over the ideal 14.1x -> 17.1x; 1: 262 pass but 24.5x.
  double thickness_floor_spacings = 1.5;
  /// Where the grid has vs (Grid::vs): v is vs where vs > 0, the slowest wave that propagates,
  /// and vp in fluids (vs = 0); false sizes by vp everywhere.
  bool size_by_vs = true;
};

/// h at node = clamp(v / (fmax * epw), hmin, hmax) (v: vp, or vs, see size_by_vs), then lowered
/// until h(x) <= h(y) + g |x - y| between nodes (26-neighbour chamfer sweeps, Persson 2006). Air
/// nodes take the graded value of their neighbours. The slower side of an interface governs to
/// within g * spacing, since the faster node next to it is graded down to h_slow + g * spacing.
/// A ball (local coordinates, m) in which the sizes are scaled by `factor`.
struct SizeSpot {
  std::array<double, 3> centre{0, 0, 0};
  double radius = 0;
  double factor = 1;
};

class SizeField {
 public:
  SizeField(const Grid& grid, const SizeOptions& options);

  /// Trilinear h at n points (local coordinates, 3 doubles each), clamped to the node box.
  /// Pure and thread-safe.
  void size_at(const double* points, std::size_t n, double* h_out) const;
  double size_at(double x, double y, double z) const;

  /// Lowers the node sizes to `upper` (one value per node, Grid::index order) where that is
  /// smaller, then grades again. Throws std::invalid_argument on a size mismatch.
  void limit(const std::vector<float>& upper);

  /// Scales the node sizes within each spot by its factor (the factors of spots that overlap
  /// multiply), then grades again.
  void shrink(const std::vector<SizeSpot>& spots);

  const std::vector<float>& node_sizes() const { return node_h_; }
  std::array<std::int64_t, 3> node_count() const { return {nx_, ny_, nz_}; }
  std::array<double, 3> spacing() const { return {dx_, dy_, dz_}; }
  double min_size() const { return min_h_; }
  double max_size() const { return max_h_; }

 private:
  void grade();  // enforces the gradation bound, updates min/max

  std::int64_t nx_, ny_, nz_;
  double dx_, dy_, dz_;
  double grading_;
  std::vector<float> node_h_;  // Grid::index order
  double min_h_ = 0, max_h_ = 0;
};

}  // namespace seistet::interfaces
