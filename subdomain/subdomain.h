// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// Subdomains: each region's closed boundary, and its tetrahedralization as an independent task.

#include <algorithm>
#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "core/vec3.h"
#include "interfaces/interface_complex.h"
#include "interfaces/size_field.h"

namespace seistet::subdomain {

/// A triangle's three vertex ids in ascending order: the key of a face whichever tet or
/// triangle it is read from.
inline std::array<std::uint32_t, 3> sorted_face(std::uint32_t a, std::uint32_t b,
                                                std::uint32_t c) {
  std::array<std::uint32_t, 3> f{a, b, c};
  std::sort(f.begin(), f.end());
  return f;
}

/// Input of one independent volume-meshing task.
struct SubdomainInput {
  std::int32_t region = 0;                ///< the label (region or block) it fills
  std::vector<std::uint64_t> vertex_ids;  ///< global ids of the boundary vertices, ascending
  std::vector<double> points;             ///< 3 per boundary vertex, in vertex_ids order
  std::vector<std::uint32_t> triangles;   ///< 3 per face, indices into points, outward normals
  std::vector<std::int32_t> neighbour;    ///< per face: the label on its other side (or a box face)
  std::vector<double> holes;              ///< 3 per cavity (inner shell): a point inside it
  double enclosed_volume = 0;             ///< volume inside the shells (outer minus cavities)
};

/// Assembles each region's outward-oriented boundary from the patches of the sized complex
/// (triangles with the region `below` as they are, `above` reversed). Shells with negative
/// enclosed volume are cavities (inclusions of other regions) and get a hole point.
/// Throws MeshingError if a region has no boundary.
std::vector<SubdomainInput> assemble_subdomains(const interfaces::SurfaceComplex& sized,
                                                std::int32_t region_count);

/// 4 v^2 sum_i |grad phi_i|^2 of the tet p[0..3] in a medium of velocity v: the trace of its
/// own lumped M_e^-1 K_e, which bounds its largest eigenvalue within a factor 3 and so the step
/// the tet allows. +inf when flat.
double tet_stiffness(const std::array<const double*, 4>& p, double velocity);

/// 6 V grad phi_i of the tet p[0..3] for each corner i (into `g`), V its signed volume; returns
/// 6 V. For the P1 stiffness: K_ij = g_i . g_j / (36 |V|).
double scaled_corner_gradients(const std::array<const double*, 4>& p, std::array<Vec3, 4>& g);

/// The tet p[0..3]'s shares of the mass-lumped P1 acoustic operator at its corners, in a medium
/// of velocity v: each corner's diagonal stiffness K_ii = |V| |grad phi_i|^2 (into `k`), and the
/// lumped mass |V| / (4 v^2) each corner gets (returned). Summed over a vertex's tets, K_ii / m_i
/// is the Rayleigh quotient of M^-1 K there, a lower bound of its largest eigenvalue.
double corner_stiffness_and_mass(const std::array<const double*, 4>& p, double velocity,
                                 std::array<double, 4>& k);

/// The cosine of the smallest dihedral angle of the tet p[0..3] (the largest of its six
/// cosines, so a cap's angle near 180 degrees does not hide its small ones); 1 when flat.
double smallest_dihedral_cosine(const std::array<const double*, 4>& p);

/// Interior vertex smoothing after TetGen, aimed at the explicit time step: each sweep visits
/// the `share` of interior vertices whose stars hold the stiffest tets (largest
/// 4 v^2 sum |grad phi|^2, the trace of the tet's own lumped M^-1 K), stiffest first, and moves
/// each where its star's stiffest tet is least stiff (among the centroid of its neighbours and
/// steps away from that tet's opposite face), never leaving a tet that is not positively
/// oriented (exact predicate), nor a star whose smallest dihedral angle is below both its own
/// before the move and 25 degrees. Boundary vertices never move.
struct SmoothingOptions {
  int sweeps = 3;      ///< 0: none
  double share = 0.2;  ///< of the interior vertices, per sweep
};

/// Smooths `interior_points` (3 per interior vertex) of the oriented tets `tets` (4 per tet;
/// vertex v < B is boundary vertex v of `boundary_points`, B + k interior vertex k), each tet in
/// a medium of `velocity` (one per tet). Deterministic. Returns the moves made.
std::size_t smooth_for_time_step(const std::vector<double>& boundary_points,
                                 std::vector<double>& interior_points,
                                 const std::vector<std::uint32_t>& tets,
                                 const std::vector<double>& velocity,
                                 const SmoothingOptions& options);

/// Sliver relief (relief_points, relieve_slivers): where TetGen, which may not add boundary
/// vertices (-Y), left a flat tet whose four corners are all on the boundary, an interior
/// vertex inserted beside it can replace it and its neighbours by better tets.
struct ReliefOptions {
  double below_deg = 15;  ///< tets whose smallest dihedral angle is below this get relief; 0: none
  /// Heights tried from the flat tet's centre along each direction (relief_points), in its mean
  /// edge length.
  std::array<double, 2> heights{0.5, 0.3};
  double clearance = 0.2;  ///< distance a point keeps from the boundary, in the tet's mean edge
  /// For tets below `thin_below_deg` also this height, with `thin_clearance`: room in a layer
  /// about a grid node thick, where the heights above reach its far side. Such a point is
  /// close to the boundary and stiff, so it is tried only where the angle floor is at stake,
  /// and there either guard on the step suffices (`free_stiffness_share`, or no new tet
  /// stiffer than the sliver). Lower heights (0.075, 0.0375) relieved two more of 300 random
  /// models but set the step in others (seed 1173: 0.101 -> 0.047 of the ideal lattice's).
  double thin_height = 0.15, thin_clearance = 0.1, thin_below_deg = 5;
  /// No vertex of a cavity, nor the point, may end with a larger K_ii / m_i than the largest
  /// among the cavity's vertices before or this share of the subdomain's largest at the start:
  /// a point close to the boundary gets few small tets and would set the time step.
  double free_stiffness_share = 0.5;
  /// Candidates kept per flat tet, the farthest from the boundary first: each is tried.
  std::size_t alternatives = 4;
};

/// A relief point and the tet it relieves.
struct ReliefPoint {
  std::array<double, 3> at;
  std::size_t tet;         ///< the sliver
  std::size_t inside_tet;  ///< the tet that holds the point
  double clearance;        ///< the distance it keeps from the boundary and from other points
};

/// The points that may relieve the flat boundary tets of a mesh: per tet below
/// `options.below_deg` with four boundary corners, in tet order, up to `options.alternatives`
/// candidates (its centre plus a height along the inward normal of its boundary faces, or plus
/// or minus one along the normal of its largest face) inside the mesh and at least the
/// clearance from the boundary triangles and the corners of the tet around them, the farthest
/// from the boundary first. `points`: 3 per vertex, the first `boundary_vertex_count` on the
/// boundary; `boundary_triangles`: 3 vertex indices each; `tets`: 4 per tet.
std::vector<ReliefPoint> relief_points(const std::vector<double>& points,
                                       std::size_t boundary_vertex_count,
                                       const std::vector<std::uint32_t>& boundary_triangles,
                                       const std::vector<std::uint32_t>& tets,
                                       const ReliefOptions& options);

/// Flips after TetGen and the relief (improve_by_flips): each tet whose smallest dihedral angle
/// is below `below_deg`, worst first, is replaced with its neighbours by the best of the 2-3
/// flips across its faces and the removals of its edges (the ring of tets around an edge
/// retriangulated, Klincsek's dynamic programme over the ring polygon), when that raises the
/// smallest angle of the tets it replaces and leaves no vertex it touches with a larger
/// K_ii / m_i (mass-lumped P1 acoustic operator, `velocity` at the tets' centroids; the
/// Rayleigh quotient of M^-1 K at the vertex) than the largest among them before or
/// `free_stiffness_share` of the subdomain's largest at the start: a vertex left with few tets
/// would set the time step. Then a second phase flips for the step (`step_share_visited`).
/// Faces of the subdomain's boundary are never flipped, edges on it never removed, no vertex
/// moves: conformity, the surfaces and the box stay exact. TetGen's own optimisation (-O) flips
/// by the largest dihedral angle and leaves flat tets whose largest angles sit at interior edges.
struct FlipOptions {
  double below_deg = 15;                   ///< 0: no angle phase
  std::size_t max_ring = 8;                ///< longest ring of an edge that is removed
  std::size_t max_operations_per_tet = 4;  ///< budget, per tet below `below_deg` at the start
  double min_gain_cosine = 1e-9;           ///< how much the replaced tets' worst must improve
  /// 0: no flip raises a vertex's K_ii / m_i above the largest of the vertices it touches.
  /// Measured on 300 random models: 0 gave 204 passing, 0.5 207 with the same median step,
  /// no guard 209 but the step down by over 1 % in 45 (to 0.54 of before).
  double free_stiffness_share = 0.5;
  /// Then the vertices whose K_ii / m_i is at least this share of the subdomain's largest get
  /// flips that lower it (0: no step phase).
  double step_share_visited = 0.5;
  /// Those flips may lower the smallest angle of the tets they replace only while it stays
  /// above this (as the smoothing), so the mesh's smallest angle cannot fall.
  double step_keeps_deg = 25;
};

struct VolumeOptions {
  /// TetGen -q radius-edge bound and minimum dihedral angle (degrees) for refinement.
  double max_radius_edge = 1.4;
  double min_dihedral_deg = 12;
  /// A tet is refined while its volume exceeds this times that of a regular tet with edge h at
  /// its centroid. Calibrated so that the mean edge length meets h (median ratio ~ 1).
  double volume_factor = 1.5;
  /// TetGen mesh optimisation level (-O), 0..10, and the largest dihedral angle (degrees) it
  /// leaves alone (-o/): slivers and needles have a large one, so this removes most of them.
  int optimisation_level = 7;
  double max_dihedral_deg = 140;
  ReliefOptions relief;
  FlipOptions flips;
  SmoothingOptions smoothing;
};

/// Tets of one subdomain. Vertex numbering: 0 .. B-1 are the input boundary vertices in input
/// order, B .. B+I-1 the interior vertices in `interior_points` order.
struct SubdomainMesh {
  std::int32_t region = 0;
  std::size_t boundary_vertex_count = 0;
  std::vector<double> interior_points;  ///< 3 per interior vertex
  std::vector<std::uint32_t> tets;      ///< 4 per tet, local numbering as above
  double seconds = 0;
};

/// Target edge length at a point (local coordinates).
using SizeLookup = std::function<double(const double* point)>;

/// The lookup of a whole-grid size field, which must outlive it.
inline SizeLookup lookup(const interfaces::SizeField& size) {
  return [&size](const double* p) { return size.size_at(p[0], p[1], p[2]); };
}

/// The first tet of `mesh` that is not positively oriented (exact predicate), or -1.
std::int64_t first_misoriented_tet(const SubdomainInput& input, const SubdomainMesh& mesh);

/// Tetrahedralizes the closed boundary with TetGen (-p -Y: boundary kept exactly, -q quality,
/// optimisation), refining by the size sampled at each tet's centroid; every tet positively
/// oriented (a folded TetGen mesh is made again with looser quality bounds). Callable from
/// several threads, but TetGen calls are serialised within a process. Throws MeshingError
/// naming the region when TetGen fails, changes the boundary or folds the mesh every time.
SubdomainMesh mesh_subdomain(const SubdomainInput& input, const SizeLookup& size,
                             const VolumeOptions& options);

/// Relieves the slivers of `mesh` (whose first vertices are `boundary_points`, bounded by
/// `boundary_triangles`): per sliver, of the points relief_points offers for it (each clear of
/// the points already in) and the points on the line from its centre through them at 0.5 to
/// 1.5 times the distance, the one whose insertion makes the best tets goes in by Bowyer and
/// Watson (the connected tets whose circumsphere holds it, from the tet around it, never
/// across the boundary, made star-shaped from it, are replaced by the point joined to their
/// hull) when the sliver is among those tets, every new tet has the mesh's orientation, no
/// vertex is lost, the new tets have a larger smallest dihedral angle than the old, and both
/// (below ReliefOptions::thin_below_deg: either) a smaller largest tet_stiffness (`velocity` at
/// the centroids) and no vertex's K_ii / m_i grown past the bound of
/// ReliefOptions::free_stiffness_share. The cavities are disjoint (a sliver whose cavity would
/// meet an earlier one stays). Returns the points inserted. Deterministic.
std::size_t relieve_slivers(const std::vector<double>& boundary_points,
                            const std::vector<std::uint32_t>& boundary_triangles,
                            SubdomainMesh& mesh, const SizeLookup& velocity,
                            const ReliefOptions& options);

/// Improves the tets `tets` (4 per tet, either orientation; vertex v < B is boundary vertex v of
/// `boundary_points`, B + k interior vertex k of `interior_points`), bounded by
/// `boundary_triangles`, by flips as FlipOptions says; the tets come out positively oriented
/// (a negative tet has its last two corners swapped). Deterministic. Returns the flips made.
std::size_t improve_by_flips(const std::vector<double>& boundary_points,
                             const std::vector<std::uint32_t>& boundary_triangles,
                             const std::vector<double>& interior_points,
                             std::vector<std::uint32_t>& tets, const SizeLookup& velocity,
                             const FlipOptions& options);

}  // namespace seistet::subdomain
