// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// Spring-relaxed isotropic remeshing of the interface complex to the target size.

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "core/bytes.h"
#include "interfaces/feature_curves.h"
#include "interfaces/interface_complex.h"
#include "interfaces/model_window.h"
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
  /// split, collapses and flips that would make one are refused. 0 disables; negative (the
  /// default) lets the pipeline set 0.75 of the smallest grid spacing, so interfaces stay
  /// within a grid spacing of the data.
  double max_deviation = -1;
  /// Per axis (x, y, z): how much farther a fine triangle facing that axis may be followed
  /// than max_deviation. A triangle's bound is max_deviation times the length of its unit
  /// normal with each component scaled by these, so with the grid's spacings over the
  /// smallest one it is 0.75 of the spacing along the normal: on a grid four times coarser
  /// across than in depth a steep interface's fine surface is stepped four times as coarsely,
  /// and bounding it by the depth spacing made chords follow the steps. The clearance reach
  /// grows with the largest scale, so the separation below holds as before. (1, 1, 1) bounds
  /// every triangle alike; the pipeline sets the grid's ratios.
  std::array<double, 3> deviation_axis_scale = {1, 1, 1};
  /// Where another fine surface is near (the other face of a thin body, a neighbouring patch
  /// at a pinch-out or a shallow wedge: surface_clearance, measured up to max_deviation /
  /// separation), the deviation is bounded by this fraction of the clearance, but not below
  /// `separation_floor` times max_deviation; there no vertex moves onto, and no chord sags onto,
  /// a part of the fine surface that faces the other way, and every operation is bounded from
  /// the first round on. So two sized surfaces, wherever each was remeshed, cannot meet where
  /// their fine ones are more than 2 * separation_floor * max_deviation apart (1.2 grid
  /// spacings by default); closer still, bounding harder cost more angle than it won
  /// (docs/design.md) and the repair rounds remain. 0 disables; only with max_deviation > 0.
  double separation = 0.3;
  double separation_floor = 0.8;
  /// Passes that slide the sized curve vertices along their curves, once the patches fit
  /// together, to raise the smallest angle beside them (detail::slide_curve_vertices); a slide
  /// that makes triangles cross is undone. 0 disables.
  int curve_slide_sweeps = 3;
  /// Collapse short sized curve edges of curves in the faces of the node box (its edges, and
  /// where interfaces meet it), before the slides (detail::collapse_curve_vertices); undone
  /// where they make a defect.
  bool box_curve_collapses = true;
  /// Passes of edge flips and smoothing over the sized triangles in the faces of the node box,
  /// last (detail::improve_box_faces): planar, so nothing leaves its face; undone if it makes
  /// a defect. 0 disables.
  int box_face_sweeps = 4;
  /// Passes that move the sized interface vertices inside their patches toward their
  /// neighbours' centroid on the sized surface where an angle there is below 25 degrees, after
  /// the slides (detail::smooth_interface_vertices): each move within half of separation_floor
  /// times max_deviation of the surface before it; a defect freezes its place and the pass
  /// runs again. 0 disables.
  int interface_smoothing_sweeps = 3;
  /// Where a region closes at a curve (a pinch-out, a wedge between faults) its sized opening
  /// there may not fall below this (degrees) while the fine one is more than a degree wider:
  /// such a place is repaired like a crossing, given back its fine triangles. No tet in an
  /// opening can have a larger dihedral angle there. 0 disables.
  double min_wedge_deg = 8;
  int threads = 2;               ///< patches remeshed concurrently (result independent of it)
};

struct RemeshStats {
  std::size_t patches = 0;
  std::size_t curves = 0;
  std::size_t curve_vertices_kept = 0;
  int curve_rounds = 0;  ///< passes needed until every patch could coarsen its curves
  std::size_t curve_vertices_slid = 0;  ///< see RemeshOptions::curve_slide_sweeps
  /// Kept curve vertices collapsed into a curve neighbour once the patches fit together.
  std::size_t curve_vertices_collapsed = 0;
  /// Sized triangles in the box faces that the flips and smoothing changed.
  std::size_t box_face_triangles_improved = 0;
  /// Sized interface triangles that the smoothing changed.
  std::size_t interface_triangles_smoothed = 0;
  /// Sized openings of a region at a curve that the remeshing had closed (RemeshOptions::
  /// min_wedge_deg), over all repair rounds, and those left at the end.
  std::size_t closed_wedges_repaired = 0, closed_wedges_left = 0;
  /// The smallest opening of a region at a curve (region_wedges), fine and sized (360 where
  /// there is no curve): no tet there can have a larger dihedral angle than the sized one.
  double min_fine_opening_deg = 360, min_sized_opening_deg = 360;
  /// Wall time of the patch remeshing, summed over all patches and rounds, and its critical
  /// path: the sum over the rounds of the slowest patch, below which no number of ranks gets.
  double patch_seconds = 0, patch_critical_seconds = 0;
  double min_angle_deg = 0, mean_min_angle_deg = 0;  ///< of the sized triangles
  std::size_t triangles_below_20_deg = 0;
  /// Repair rounds: after the curves were settled, the places where sized triangles of
  /// independently remeshed patches crossed were given back their fine triangles (with a wider
  /// margin each round) until none crossed. `frozen_vertices` counts the fine vertices kept so.
  int repair_rounds = 0;
  int crossing_repair_rounds = 0;  ///< of those, the rounds for crossings (not closed openings)
  std::size_t frozen_vertices = 0;
  /// Crossing sized triangles left when the repair could not go further (the fine complex
  /// itself crosses there): empty on success. At most a few, sorted.
  std::vector<TriangleIntersection> intersections;
  std::array<double, 3> worst_triangle_at{0, 0, 0};  ///< centroid, local coordinates
  SidePair worst_triangle_sides;
  /// Sized edge length / h at its midpoint: percentiles.
  double edge_ratio_p05 = 0, edge_ratio_p50 = 0, edge_ratio_p95 = 0;
};

/// Everything the remeshing of one patch (the fine triangles of one SidePair) reads, with no
/// reference to the whole complex, so it can run on any rank. Vertices are the patch's and those
/// of every feature curve through it, numbered in the order of their fine-complex indices: the
/// remesher then visits them in the same order as it would in the whole complex, and gives the
/// same result.
struct PatchTask {
  std::uint32_t patch = 0;  ///< index among the patches in SidePair order (for messages)
  SidePair sides;
  SurfaceComplex fine;     ///< the patch's triangles, the vertices above
  CurveNetwork network;    ///< the curves through the patch and their edges, local numbering
  std::vector<std::uint8_t> keep;          ///< per vertex: a curve vertex every patch keeps
  /// Per vertex: a fine vertex that stays where it is, with the fine triangles between such
  /// vertices kept as they are (where sized patches crossed, see RemeshStats::repair_rounds).
  std::vector<std::uint8_t> frozen;
  /// Per vertex: its surface_clearance in the whole complex (see RemeshOptions::separation),
  /// or empty when the deviation is not bounded by it.
  std::vector<float> clearance;
  /// How often this patch's frozen vertices changed: a snapshot is valid for one generation.
  std::uint32_t generation = 0;
  std::vector<std::uint32_t> fine_vertex;  ///< per vertex: its fine-complex index, ascending
  /// Per sibling patch (another patch of one of this patch's regions): the curves of `network`
  /// that bound it, sorted. Two siblings holding the same two curve vertices could both join
  /// them by an edge, which would pinch their region flat along it; see PatchRemesher.
  std::vector<std::vector<std::uint32_t>> sibling_curves;
  std::array<double, 3> box_extent{0, 0, 0};  ///< the domain box is [0, extent]
  RemeshOptions options;
  /// Target sizes: the whole field where the task was made, or (a decoded task) the window of
  /// it around the patch, which samples every point of the patch identically.
  const SizeField* size = nullptr;
  ModelWindow size_window;
};

/// The remeshed triangles of one patch. Each corner is (true, fine curve vertex) or (false,
/// index into `points`, the patch's own vertices, 3 coordinates each). When some curve vertex
/// could not be removed, `failed_curve_vertices` lists it (fine indices) and there are no
/// triangles.
struct PatchResult {
  std::vector<double> points;
  std::vector<std::pair<bool, std::uint32_t>> corners;  // 3 per triangle
  std::vector<std::uint32_t> failed_curve_vertices;
  double seconds = 0;  ///< wall time of remesh_patch, wherever it ran
};

/// The meshes patches had after their rounds before the curves, which do not depend on which
/// curve vertices are kept: a patch remeshed again in a later round (once a neighbour kept one
/// of its curve vertices) starts from its snapshot instead of the fine patch, with the same
/// result and without half of the work. One store serves the rounds of one remesh_complex call,
/// in one process; thread-safe.
class PatchSnapshots {
 public:
  PatchSnapshots();
  ~PatchSnapshots();
  PatchSnapshots(const PatchSnapshots&) = delete;
  PatchSnapshots& operator=(const PatchSnapshots&) = delete;

  struct Store;  // keyed by PatchTask::patch; defined with the mesh type
  Store& store() { return *store_; }
  std::size_t reused() const;  ///< how many runs started from a snapshot

 private:
  std::unique_ptr<Store> store_;
};

/// Remeshes one patch, from its snapshot in `snapshots` when there is one, else from the fine
/// patch (then leaving a snapshot there); the result is the same. Throws MeshingError when the
/// patch is not a manifold surface.
PatchResult remesh_patch(const PatchTask& task, PatchSnapshots* snapshots = nullptr);

/// The task as bytes for another rank, with the size window around the patch cut out of
/// `task.size` (which must be set), and back. The decoders throw std::runtime_error on a
/// truncated or inconsistent buffer.
void encode(const PatchTask& task, ByteWriter& out);
PatchTask decode_patch_task(ByteReader& in);
void encode(const PatchResult& result, ByteWriter& out);
PatchResult decode_patch_result(ByteReader& in);

/// One round of patch remeshing as remesh_complex hands it to a runner: tasks 0 .. count-1,
/// largest first. Both functions are pure and thread-safe; `name` is cheap and never throws.
struct PatchRound {
  std::size_t count = 0;
  std::vector<std::uint32_t> patches;  ///< per task: its patch (PatchTask::patch)
  std::function<PatchTask(std::size_t k)> make_task;
  std::function<std::string(std::size_t k)> name;  ///< "interface patch 7 (between 2 and 5)"
  PatchSnapshots* snapshots = nullptr;  ///< for the tasks run in this process
};

/// Runs a round: the result of remesh_patch(round.make_task(k)) for every k, in order.
using PatchRunner = std::function<std::vector<PatchResult>(const PatchRound& round)>;

/// Remeshes every patch (the triangles of one SidePair) of the fine complex to the size field.
/// Patches are remeshed independently, so their sized triangles may cross where two fine
/// surfaces run closer than a chord's sag: once the curves are settled the sized complex is
/// checked (exact predicates) and every place where triangles cross is given back its fine
/// triangles and curve vertices, on every patch there, within a margin that doubles each round;
/// the fine complex does not cross itself, so this ends with a complex that does not either
/// unless the fine one was broken (then RemeshStats::intersections says where).
/// First every feature curve is resampled once (resample_curves) and each patch collapses its
/// curve vertices onto the kept ones, so neighbouring patches share the sized curves exactly;
/// a curve vertex that some patch cannot remove safely is kept everywhere and the patches that
/// hold it are redone in another round (from their snapshots). Then, with the curves fixed: edge
/// split and collapse to the target length, valence flips, and the seismic paper's truss relaxation
/// (each edge a spring with rest length h at its midpoint) with vertices projected back onto the
/// fine patch. Last, the kept curve vertices slide along their fine curves where that raises
/// the smallest angle beside them (RemeshOptions::curve_slide_sweeps), unless triangles would
/// cross. Sized vertices are numbered canonically: kept curve vertices by fine index, then
/// each patch's vertices in patch order. Each round's patches run on `runner`, by default on
/// options.threads threads; the result does not depend on it. Throws MeshingError when a patch
/// cannot be built (non-manifold input).
SurfaceComplex remesh_complex(const SurfaceComplex& fine, const CurveNetwork& network,
                              const SizeField& size, const RemeshOptions& options,
                              RemeshStats* stats = nullptr, const PatchRunner& runner = {});

}  // namespace seistet::interfaces
