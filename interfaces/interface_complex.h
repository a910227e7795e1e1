// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// The interface complex: triangulated surfaces between regions, at grid resolution (fine) and
// at target size (sized). Plain arrays with documented shapes.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "core/grid.h"
#include "interfaces/segmentation.h"

namespace seistet::interfaces {

/// Side labels besides region ids (>= 0) and kAir (-1): the six faces of the node box.
inline constexpr std::int32_t kBoxXMin = -2, kBoxXMax = -3, kBoxYMin = -4, kBoxYMax = -5,
                              kBoxZMin = -6, kBoxZMax = -7;
inline bool is_outside(std::int32_t label) { return label < 0; }

/// The two sides of a surface triangle. `below` < `above`; the triangle normal (right-hand rule)
/// points from `below` into `above`, i.e. outward for region `below`, inward for `above`.
struct SidePair {
  std::int32_t below = 0, above = 0;
  bool operator==(const SidePair& o) const { return below == o.below && above == o.above; }
  bool operator<(const SidePair& o) const {
    return below != o.below ? below < o.below : above < o.above;
  }
};

/// Triangle complex in local coordinates (metres from the first grid node).
struct SurfaceComplex {
  std::vector<double> points;            ///< 3 per vertex
  std::vector<std::uint32_t> triangles;  ///< 3 vertex indices per triangle
  std::vector<SidePair> sides;           ///< one per triangle

  std::size_t vertex_count() const { return points.size() / 3; }
  std::size_t triangle_count() const { return sides.size(); }
};

struct SurfaceNetsOptions {
  /// Taubin smoothing rounds (a shrinking and an inflating step each) of the dual vertices,
  /// each kept inside its grid cell.
  int smoothing_iterations = 8;
  /// Fraction of its cell's width that a feature-curve vertex keeps, while smoothed, off each
  /// face its cell shares with a curve neighbour's cell: pressed against that face from both
  /// sides, the two would be a needle's length apart, and every sized triangle at their chord
  /// a needle.
  double curve_margin = 0.2;
  /// Fraction of its cell's width that every vertex keeps, while smoothed, off each face of its
  /// cell inside the grid (box faces excepted): vertices of two cells that meet at a grid node
  /// or edge, pulled together around a layer's one-node tip, would otherwise end a needle's
  /// length apart on two different interfaces, and every tet between them a sliver.
  double cell_margin = 0.1;
  int threads = 1;  ///< threads for the grid passes (the complex does not depend on it)
};

/// Multi-label surface nets (Frisken 2022) on the labels padded by the box-face labels: one
/// vertex per grid cell with several labels, one quad (two triangles) per pair of neighbouring
/// nodes with different labels, except between two outside labels. Vertices start at the mean of
/// the label crossings on the cell's edges (midway between nodes; on the node for a box face),
/// are smoothed within their cell (surface vertices over all neighbours, feature-curve vertices
/// along their curve, corners fixed) and stay on the box faces. Every region's triangles form a
/// closed surface when the labels are manifold (make_manifold).
SurfaceComplex extract_fine_complex(const Grid& grid, const std::vector<std::int32_t>& label,
                                    const SurfaceNetsOptions& options);

/// An edge (a < b) where triangles of more than one SidePair meet, with the id of the set of
/// SidePairs around it: equal ids, equal sets (ids numbered in edge order, deterministic).
struct FeatureEdge {
  std::uint32_t a = 0, b = 0;
  int signature = 0;
};

/// (a, b, triangle) for every triangle edge (a < b) both of whose ends lie on triangles of
/// several side pairs (the only edges that can be feature edges), sorted.
std::vector<std::array<std::uint32_t, 3>> edges_between_mixed_vertices(
    const SurfaceComplex& complex);

/// Every feature edge, sorted by (a, b).
std::vector<FeatureEdge> classify_feature_edges(const SurfaceComplex& complex);

/// The vertex pairs of classify_feature_edges, sorted.
std::vector<std::array<std::uint32_t, 2>> feature_edges(const SurfaceComplex& complex);

/// Checks that the triangles of every region form a closed, consistently oriented surface:
/// each edge of region r's outward-oriented triangles is used exactly once in each direction.
/// Returns an empty string when valid, else a description of the first problem.
std::string check_region_shells(const SurfaceComplex& complex, std::int32_t region_count);

/// The winding number around `p` of closed surfaces (`points`: 3 per vertex; `triangles`: 3
/// vertex indices per face, oriented outward): 1 inside, 0 outside, -1 inside a shell turned
/// inside out (the triangles' solid angles over 4 pi; Van Oosterom and Strackee).
double winding_number(const std::vector<double>& points,
                      const std::vector<std::uint32_t>& triangles, const std::array<double, 3>& p);

}  // namespace seistet::interfaces

namespace seistet::interfaces {

/// A pair of triangles of a complex that intersect other than in their shared vertices / edge.
struct TriangleIntersection {
  std::uint32_t first = 0, second = 0;
  std::array<double, 3> at{0, 0, 0};  ///< centroid of `first`, local coordinates
};

/// Intersecting triangle pairs (exact predicates; boxes by CGAL::box_intersection_d), at most
/// `max_pairs`, sorted; among the triangles listed in `among` only, when given. Triangles
/// sharing a vertex intersect when an edge of one opposite the shared vertex meets the other;
/// triangles sharing an edge when they fold onto each other.
std::vector<TriangleIntersection> find_self_intersections(
    const SurfaceComplex& complex, std::size_t max_pairs = 100,
    const std::vector<std::uint32_t>* among = nullptr);

/// A region's opening at a feature edge: the angle, through the region, from one of its two
/// triangles there to the other about the edge. No tet of the region at that edge can have a
/// larger dihedral angle there.
struct RegionWedge {
  std::uint32_t a = 0, b = 0;  ///< the edge, a < b
  std::int32_t region = 0;
  std::uint32_t first = 0, second = 0;  ///< the two triangles bounding the region at the edge
  double degrees = 0;                   ///< 0 .. 360
};

/// The opening of every region (not air or a box side) at every feature edge of `complex` (an
/// edge whose triangles lie on several side pairs) where exactly two triangles bound it, sorted
/// by edge and region. Triangles are oriented from `below` into `above`.
std::vector<RegionWedge> region_wedges(const SurfaceComplex& complex);

/// The intersecting pairs, as find_self_intersections, that hold a triangle of `listed`: where
/// only those triangles moved, the only new crossings a complex can have.
std::vector<TriangleIntersection> find_intersections_of(const SurfaceComplex& complex,
                                                        const std::vector<std::uint32_t>& listed,
                                                        std::size_t max_pairs = 100);

/// Per vertex of `complex`: the distance to the nearest triangle of the complex (of any patch)
/// none of whose vertices lies within `rings` edges of it, capped at `reach`, leaving out the
/// triangles of the vertex's own patches (side pairs) that face the way it does there. Near a
/// vertex the surface is excluded that way, and so is its own sheet farther off, so what is
/// left is another surface (a neighbouring patch, the other face of a thin body or a fold,
/// whose triangles face the other way, a region's far side at a pinch-out): the room a
/// remeshed surface has there before it could meet another. Deterministic for any `threads`.
std::vector<float> surface_clearance(const SurfaceComplex& complex, double reach, int rings,
                                     int threads);

}  // namespace seistet::interfaces
