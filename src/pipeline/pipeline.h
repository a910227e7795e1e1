// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// The mesher, end to end in one process: velocity grid in, conforming sized tet mesh out.

#include <array>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/grid.h"
#include "core/tet_mesh.h"
#include "interfaces/blocks.h"
#include "interfaces/interface_complex.h"
#include "interfaces/segmentation.h"
#include "interfaces/size_field.h"
#include "interfaces/surface_remesh.h"
#include "io/easi.h"
#include "merge/merge.h"
#include "pipeline/stage_log.h"
#include "quality/quality.h"
#include "quality/time_step.h"
#include "subdomain/subdomain.h"
#include "subdomain/task.h"

namespace seistet {

/// One options struct per stage; defaults give a good mesh for a 5 Hz survey at 4 elements per
/// wavelength.
/// Where the volume leaves a tet below the angle floor (a place too thin or too tight for the
/// target size: two surfaces a fraction of h apart, a crease, a short curve edge), the sizes
/// are lowered around that subdomain's worst tet and the surfaces and volume made again.
struct RetryOptions {
  double below_deg = 5;      ///< a subdomain whose smallest dihedral is below this; 0: never
  int rounds = 3;            ///< at most this many times
  double size_factor = 0.5;  ///< h times this (again each round a place stays bad) ...
  double radius_sizes = 3;   ///< ... within this many local h of its worst tet
};

struct MeshOptions {
  interfaces::SegmentationOptions segmentation;  ///< min_region_volume < 0: h_min^3
  interfaces::SizeOptions size;
  interfaces::SurfaceNetsOptions surface_nets;
  interfaces::RemeshOptions remesh;
  interfaces::BlockOptions blocks;
  subdomain::VolumeOptions volume;
  RetryOptions retry;
  /// Threads for the grid passes and the patches, and subdomain processes at once (the mesh does
  /// not depend on it).
  int threads = 2;
  bool check = false;  ///< run the invariant checkers of every stage (slower)
  MeshOptions() { segmentation.min_region_volume = -1; }
};

/// One volume-meshing task as it ran.
struct SubdomainSummary {
  std::uint32_t id = 0;
  std::int32_t region = 0;
  int rank = 0;  ///< the MPI rank that meshed it (0 in a single process)
  double expected_tets = 0;
  std::uint64_t tets = 0, interior_vertices = 0;
  double volume = 0, seconds = 0;
};

/// What one MPI rank did in the volume stage.
struct RankSummary {
  int rank = 0;
  int subdomains = 0;
  std::uint64_t tets = 0;
  double seconds = 0;      ///< summed over its subdomains
  double peak_rss_mb = 0;  ///< of the whole run
};

struct RegionSummary {
  std::int32_t id = 0;
  std::int32_t material = -1;  ///< its --labels material, -1 without one
  std::string material_name;   ///< the material's name in a --materials table, else empty
  double grid_volume = 0;   ///< volume of the region's node cells
  double shell_volume = 0;  ///< volume enclosed by its sized boundary
  double mesh_volume = 0;   ///< volume of its tets
  std::uint64_t tets = 0;
  double v_min = 0, v_max = 0;
  /// Ranges (min, max) of vs and density over its nodes, where the model has them.
  std::optional<std::array<double, 2>> vs_range, rho_range;
  double mesh_seconds = 0;  ///< summed over its subdomains
  int subdomains = 0;
};

struct MeshResult {
  TetMesh mesh;  ///< the whole mesh where it was assembled (single process, or gathered)
  quality::QualityReport quality;
  quality::TimeStepReport time_step;  ///< model coordinates
  merge::ConformityReport conformity;  ///< filled only with MeshOptions::check
  interfaces::RemeshStats surface;
  std::vector<RegionSummary> regions;
  std::vector<SubdomainSummary> subdomains;  ///< canonical order
  std::vector<RankSummary> ranks;            ///< filled by the MPI driver
  std::vector<interfaces::BlockCut> block_cuts;  ///< positions in model coordinates
  std::vector<interfaces::ThinTransfer> thin_transfers;  ///< by --min-thickness
  /// The sizes lowered by retries (RetryOptions), model coordinates, in the order applied.
  std::vector<interfaces::SizeSpot> retry_spots;
  std::vector<interfaces::SmallRegionMerge> small_merges;  ///< by --min-region
  double min_region_volume = 0;                            ///< m^3, as used
  std::size_t fine_triangles = 0, sized_triangles = 0;
  /// Tets holding, strictly inside, grid nodes of another region farther than one grid spacing
  /// from the discontinuity, and such nodes (checked only with `check`; -1 otherwise).
  std::int64_t straddling_tets = -1, misplaced_nodes = -1;
  std::vector<std::array<double, 4>> misplaced_examples;  ///< x, y, z (model) and node region
  std::vector<StageRecord> stages;
  /// The model grid's place in the world when its axes are not the world's (Grid::frame): the
  /// mesh is in the grid's own frame.
  std::optional<Grid::Frame> frame;
  /// The mesh files' coordinates: z down as in the model, or z up (depth negative).
  bool z_up = false;
};

/// What the surface stages hand to volume meshing: the subdomains (a region or a block of one)
/// with their closed boundaries, and what is needed to cut each one's window out of the model.
struct PreparedModel {
  interfaces::Segmentation seg;  ///< regions
  double min_region_volume = 0;  ///< m^3: the --min-region the segmentation used
  std::vector<interfaces::SizeSpot> spots;  ///< the retries' (RetryOptions), local coordinates
  interfaces::Blocks blocks;     ///< subdomain labels
  std::unique_ptr<interfaces::SizeField> size;
  interfaces::SurfaceComplex sized;
  std::vector<subdomain::SubdomainInput> inputs;  ///< one per block, canonical order
  std::vector<double> expected_tets;              ///< per block: integral of 6 sqrt(2) / h^3
  std::vector<std::size_t> order;                 ///< blocks by decreasing expected tets
  interfaces::RemeshStats surface;
  std::size_t fine_triangles = 0;
};

/// Size field, segmentation, thickness bound, blocks, interfaces and sized surfaces; the patch
/// remeshing runs on `patch_runner` (default: options.threads threads), which does not change
/// the result. `spots` lower the sizes after the blocks are cut (a retry keeps the blocks).
/// Throws InputError for bad options, MeshingError when a stage fails.
PreparedModel prepare_subdomains(const Grid& grid, const MeshOptions& options, StageLog& log,
                                 const interfaces::PatchRunner& patch_runner = {},
                                 const std::vector<interfaces::SizeSpot>& spots = {});

/// The retries of one run (RetryOptions): after each round of surfaces and volume, `next` says
/// whether the stages run again and with which spots. A round below the floor adds one ball
/// around the worst tet of each subdomain below it (subdomain order). The driver keeps the
/// round for which `last_is_best` holds (by smallest dihedral, the earliest on a tie) and ends
/// on it, so the result is never worse than without retries and no round runs twice.
class RetryPlan {
 public:
  explicit RetryPlan(const RetryOptions& options) : options_(options) {}

  /// The spots of the round to run now (local coordinates).
  const std::vector<interfaces::SizeSpot>& spots() const { return spots_; }

  /// After a round made with spots(): `parts` are its subdomains' qualities (canonical order,
  /// local coordinates), sizes looked up in `model`. True when the stages run again.
  bool next(const PreparedModel& model, const std::vector<quality::QualityReport>& parts);

  /// Whether the round `next` just judged is the best so far: the one to keep.
  bool last_is_best() const { return last_is_best_; }

  /// For the volume stage's log line: what the last `next` decided ("" when nothing).
  const std::string& note() const { return note_; }

 private:
  RetryOptions options_;
  std::vector<interfaces::SizeSpot> spots_;
  double best_dihedral_ = -1;
  int rounds_ = 0;
  bool last_is_best_ = false;
  std::string note_;
};

/// The self-contained task of subdomain s: its boundary and its window of the model.
subdomain::SubdomainTask make_task(const Grid& grid, const PreparedModel& model, std::size_t s);

/// Fills the region table, subdomain table and combined quality of `result` from the finished
/// subdomains (`subdomains` and `parts` in canonical order) and the global vertex count.
void summarise(const Grid& grid, const PreparedModel& model,
               const std::vector<SubdomainSummary>& subdomains,
               const std::vector<quality::QualityReport>& parts, std::uint64_t vertex_count,
               MeshResult& result);

/// The PUML groups for SeisSol's material file (io::easi_material), one per region with its
/// material name and, where vp, vs and density are constant over it, their values; empty when
/// the model has no density (SeisSol's materials need one).
std::vector<io::EasiGroup> easi_groups(const MeshResult& result);

/// The physical volume name of each region for MSH: its material's name, or empty.
std::vector<std::string> region_names(const MeshResult& result);

/// Tets holding a grid node of another region strictly inside (barycentric coordinates all
/// above a small margin), and such nodes, counting only nodes that are more than one grid
/// spacing from the discontinuity: none of their 26 neighbours (the 3 x 3 x 3 block around
/// them) belongs to the tet's region. (A node next to a node of the tet's region, along an axis
/// or a diagonal, is ambiguous: the discontinuity lies somewhere between the two, and the
/// surface is placed there to sub-node accuracy. The staircase corners a 6-neighbour test
/// counted lay 0.03-0.32 spacing from the region's faces in the 10 of 300 random meshes it
/// flagged.) `mesh` in local coordinates, `label` one region per grid node.
struct Straddling {
  std::int64_t tets = 0, nodes = 0;
  std::vector<std::array<double, 4>> examples;  ///< (x, y, z, region of the node), local
};
Straddling count_straddling(const TetMesh& mesh, const Grid& grid,
                            const std::vector<std::int32_t>& label);

/// The invariant checks of --check on the assembled mesh: conformity (throws MeshingError when it
/// fails) and the interfaces-followed count.
void check_mesh(const Grid& grid, const PreparedModel& model, MeshResult& result);

/// Every stage in this process (subdomains on `threads` threads); the same mesh as any number of
/// MPI ranks gives. Throws InputError for bad options, MeshingError when a stage fails.
MeshResult mesh_model(const Grid& grid, const MeshOptions& options, StageLog& log);

/// The report (JSON text): options, regions, surface and volume statistics, quality, stages.
/// The conformity figures as a JSON object (report.json's "conformity", inspect's "checks").
std::string to_json(const merge::ConformityReport& report);

std::string report_json(const MeshResult& result, const MeshOptions& options,
                        const std::string& model);

}  // namespace seistet
