// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// Private to the surface remesher, which is split by job over surface_remesh.cpp (the rounds),
// patch_remesher.cpp (one patch), patch_tasks.cpp (task extraction) and patch_wire.cpp: what
// more than one of them uses. No CGAL here, so that task extraction builds without it; the
// kernel types are in surface_remesh_geometry.h.

#include <algorithm>
#include <array>
#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

#include "core/vec3.h"
#include "interfaces/surface_remesh.h"

namespace seistet::interfaces::detail {

constexpr std::uint32_t kNoFineVertex = 0xffffffffu;

/// No remeshing operation may narrow a fold (fold_cos: the angle between two adjacent
/// triangles of one patch, on the side of one region) below this (degrees) unless it was
/// narrower before: every tet in a fold is as flat as the fold (a layer one node thick whose
/// sized tip had closed to 1.4 deg).
constexpr double kMinFoldDeg = 15;

/// Vertex v of a coordinate array (x, y, z per vertex).
inline Vec3 at(const std::vector<double>& points, std::uint32_t v) {
  return {points[3 * v], points[3 * v + 1], points[3 * v + 2]};
}

/// (vertex, curve) for every vertex of every curve, sorted and unique.
std::vector<std::pair<std::uint32_t, std::uint32_t>> curves_by_vertex(const CurveNetwork& network);

/// What every patch task is cut from (whole-complex numbering).
struct WholeComplex {
  const SurfaceComplex& fine;
  const CurveNetwork& network;
  const SizeField& size;
  const RemeshOptions& options;
  const std::vector<std::uint8_t>& keep;
  const std::vector<std::uint8_t>& frozen;       ///< per fine vertex
  const std::vector<float>& clearance;           ///< per fine vertex, or empty
  const std::vector<std::uint32_t>& generation;  ///< per patch
  const std::vector<std::pair<std::uint32_t, std::uint32_t>>& vertex_curves;
  std::array<double, 3> box_extent;
  const std::vector<std::vector<std::uint32_t>>& patch_curves;  ///< per patch, sorted
  const std::vector<std::vector<std::uint32_t>>& siblings;      ///< per patch, sorted
};

/// The patches: each side pair with its triangles in the fine complex, in SidePair order.
using PatchList = std::vector<std::pair<SidePair, std::vector<std::uint32_t>>>;

/// Per patch, the curves that bound it (those with an edge of one of its triangles), sorted.
std::vector<std::vector<std::uint32_t>> curves_of_patches(const SurfaceComplex& fine,
                                                          const CurveNetwork& network,
                                                          const PatchList& patches);

/// Per patch, the other patches that share a region with it (box sides do not count), sorted.
std::vector<std::vector<std::uint32_t>> sibling_patches(const PatchList& patches);

/// The self-contained task of one patch: its triangles and curve vertices `curve_vertices`
/// (sorted), renumbered by ascending fine index.
PatchTask make_patch_task(const WholeComplex& whole, std::uint32_t patch, SidePair sides,
                          const std::vector<std::uint32_t>& triangles,
                          const std::vector<std::uint32_t>& curve_vertices);

/// A box (lowest x, y, z, then highest) around sized triangles that crossed, in which the
/// repair froze the fine vertices, and how many times the place had crossed before.
struct RepairZone {
  std::array<double, 6> box;
  int level = 0;
};

/// Appends one zone per crossing pair of `sized` to `zones`: the pair's bounding box grown on
/// every side by its longest edge times 2^level, where the level is one more than the highest
/// of the zones already there that the bounding box meets (0 when it meets none). So a zone
/// grows only where crossings come back: a patch remeshed again around its frozen vertices may
/// cross at new places, which need no more than a first zone.
void add_repair_zones(const SurfaceComplex& sized,
                      const std::vector<TriangleIntersection>& crossings,
                      std::vector<RepairZone>& zones);

/// Per fine vertex: its id in the sized complex when it is a kept curve vertex (the sized
/// complex numbers those first, by fine index), else kNoFineVertex.
std::vector<std::uint32_t> sized_ids_of_kept_curve_vertices(const CurveNetwork& network,
                                                            const std::vector<std::uint8_t>& keep);

/// Slides each kept curve vertex of `sized` that is not a curve end (sized ids as
/// assemble_sized numbers them: kept curve vertices first, by fine index) along its fine curve,
/// between where its two kept neighbours on the curve are, to the place that most raises the
/// smallest angle of the sized triangles around it, in `sweeps` passes over the curves in order.
/// Curve coarsening keeps a fine vertex wherever a patch could not remove it, often one fine
/// edge from the next kept one, and every triangle on that chord is a needle. A slide turns no
/// triangle around the vertex by more than 30 degrees, no chord to a neighbour passes farther
/// than `max_deviation` (when positive) from a fine curve vertex it spans, and the vertex stays
/// on the fine curve (on a box face or a block cut when the curve is). Returns the number of
/// vertices moved.
/// Deterministic; only positions change. The caller checks for crossings.
std::size_t slide_curve_vertices(SurfaceComplex& sized, const SurfaceComplex& fine,
                                 const CurveNetwork& network, const std::vector<std::uint8_t>& keep,
                                 int sweeps, double max_deviation);

/// The node box of the fine complex (its extent: lowest x, y, z, then highest), whose faces
/// the box faces of the sized complex lie in exactly.
inline std::array<double, 6> node_box(const SurfaceComplex& fine) {
  std::array<double, 6> box{};
  for (int k = 0; k < 3; ++k) {
    box[k] = std::numeric_limits<double>::infinity();
    box[k + 3] = -box[k];
  }
  for (std::size_t i = 0; i < fine.points.size(); ++i) {
    box[i % 3] = std::min(box[i % 3], fine.points[i]);
    box[i % 3 + 3] = std::max(box[i % 3 + 3], fine.points[i]);
  }
  return box;
}

constexpr int kNoBoxFace = -1;

/// The face of `box` (node_box) that all corners of triangle t lie in exactly, as 2 axis +
/// side (0 lowest, 1 highest), or kNoBoxFace.
inline int box_face_of(const SurfaceComplex& complex, std::uint32_t t,
                       const std::array<double, 6>& box) {
  for (int axis = 0; axis < 3; ++axis) {
    for (int side = 0; side < 2; ++side) {
      const double plane = box[3 * side + axis];
      bool all = true;
      for (int c = 0; c < 3 && all; ++c)
        all = complex.points[3 * complex.triangles[3 * t + c] + axis] == plane;
      if (all) return 2 * axis + side;
    }
  }
  return kNoBoxFace;
}

/// What collapse_curve_vertices did: the fine ids of the curve vertices it removed, and the
/// sized triangles (new numbering) that now have another corner, each with the collapsed
/// vertex that changed it.
struct CurveCollapses {
  std::vector<std::uint32_t> collapsed;
  std::vector<std::uint32_t> changed, changed_by;
};

/// Collapses kept curve vertices of `sized` (numbered as for slide_curve_vertices) that are not
/// curve ends and lie, with the neighbour they go into, in one face of the node box (a box edge,
/// or where an interface meets a box face) into a kept neighbour on their curve, in one pass
/// along each curve, where their edge is shorter than RemeshOptions::collapse_below times h and
/// the collapse raises the smallest angle of the triangles around the vertex, or where the edge
/// is shorter than half of h (a chord that sets the time step): then the smallest angle may not
/// fall below the lower of its own and 25 degrees, unless every triangle around the vertex lies
/// in a box face, whose flips and smoothing (improve_box_faces) come after. That is the lone
/// vertex a patch could not remove one fine edge from the next kept one (a needle chord), or a
/// curve vertex a short chord from a box corner. A collapse needs the two to share only the
/// triangles on their edge (no pinch, no doubled triangle), turns no remaining triangle by more
/// than 30 degrees nor flattens one, makes no edge longer than RemeshOptions::split_above times
/// h, keeps the chord across within the patches' deviation bound of the fine curve
/// (max_deviation, lowered by `clearance` per fine vertex when given, see
/// RemeshOptions::separation) and each moved triangle off the box faces within half of that
/// bound of the ones around the vertex before, and leaves each curve an interior vertex (two
/// curves with the same ends stay apart). Fine vertices marked in `forbidden` stay. Clears
/// `keep` of the collapsed vertices and drops them and the triangles on their collapsed edges
/// from `sized`. Deterministic; the caller checks for crossings.
CurveCollapses collapse_curve_vertices(SurfaceComplex& sized, const SurfaceComplex& fine,
                                       const CurveNetwork& network, std::vector<std::uint8_t>& keep,
                                       const std::vector<std::uint8_t>& forbidden,
                                       const std::vector<float>& clearance, const SizeField& size,
                                       const RemeshOptions& options);

/// Whether the centroid and side midpoints of `triangle` lie within sqrt(room2) of `others`:
/// a changed triangle that stays this close to the triangles it replaces keeps within that
/// much of their surface.
inline bool near_triangles(const std::array<Vec3, 3>& triangle,
                           const std::vector<std::array<Vec3, 3>>& others, double room2) {
  const auto mean = [](const Vec3& a, const Vec3& b, const Vec3& c, double wc) {
    const double w = 0.5 * (1 - wc);
    return Vec3{w * (a[0] + b[0]) + wc * c[0], w * (a[1] + b[1]) + wc * c[1],
                w * (a[2] + b[2]) + wc * c[2]};
  };
  const auto& [a, b, c] = triangle;
  const Vec3 samples[4] = {mean(a, b, c, 1.0 / 3), mean(a, b, c, 0), mean(b, c, a, 0),
                           mean(c, a, b, 0)};
  for (const Vec3& p : samples) {
    double nearest = std::numeric_limits<double>::infinity();
    for (const auto& o : others)
      nearest = std::min(nearest, squared_distance_to_triangle(p, o[0], o[1], o[2]));
    if (nearest > room2) return false;
  }
  return true;
}

/// Moves each vertex of `sized` inside one interface patch (every edge from it has two
/// triangles on one side pair; none of its coordinates on the node box `box`) whose triangles
/// have an angle below 25 degrees toward its neighbours' centroid brought back onto its
/// triangles (the nearest point of them; all, half or a quarter of the way), in `sweeps` passes
/// in vertex order, where that raises the smallest angle around it, turns no triangle by more
/// than 20 degrees, and keeps the centroid and side midpoints of each moved triangle within
/// `room` of the triangles around it before the move: each move shifts the surface by less than
/// `room` (and keeps the vertex on it), so `sweeps` passes by less than `sweeps` times `room`.
/// Vertices marked in `frozen` (per sized vertex; the rest when shorter) stay. Returns the
/// triangles changed. Deterministic; the caller checks for crossings.
std::vector<std::uint32_t> smooth_interface_vertices(SurfaceComplex& sized,
                                                     const std::array<double, 6>& box, double room,
                                                     int sweeps,
                                                     const std::vector<std::uint8_t>& frozen = {});

/// Edge flips and smoothing of the triangles of `sized` that lie in a face of the node box
/// `box` (lowest x, y, z, then highest; a triangle lies in a face when its corners have that
/// coordinate exactly), in `sweeps` passes of: every edge inside one patch of one face (two
/// triangles, same face, same side pair) flipped where that raises the smallest angle of its
/// two triangles and keeps both the same way round; then every vertex inside one such patch
/// moved to its neighbours' centroid in the plane where that raises the smallest angle around
/// it and turns no triangle over. Curve vertices and the face coordinate stay exactly. Returns
/// the triangles changed. Deterministic; the caller checks for crossings.
std::vector<std::uint32_t> improve_box_faces(SurfaceComplex& sized,
                                             const std::array<double, 6>& box, int sweeps);

}  // namespace seistet::interfaces::detail
