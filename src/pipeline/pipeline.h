// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// The mesher, end to end in one process: velocity grid in, conforming sized tet mesh out.

#include <array>
#include <string>
#include <vector>

#include "core/grid.h"
#include "core/tet_mesh.h"
#include "interfaces/segmentation.h"
#include "interfaces/size_field.h"
#include "interfaces/interface_complex.h"
#include "interfaces/surface_remesh.h"
#include "merge/merge.h"
#include "pipeline/stage_log.h"
#include "quality/quality.h"
#include "subdomain/subdomain.h"

namespace seistet {

/// One options struct per stage; defaults give a good mesh for a 5 Hz survey at 4 elements per
/// wavelength.
struct MeshOptions {
  interfaces::SegmentationOptions segmentation;  ///< min_region_volume < 0: (2 h_min)^3
  interfaces::SizeOptions size;
  interfaces::SurfaceNetsOptions surface_nets;
  interfaces::RemeshOptions remesh;
  subdomain::VolumeOptions volume;
  int threads = 2;     ///< worker threads for patches and subdomains (mesh independent of it)
  bool check = false;  ///< run the invariant checkers of every stage (slower)
  MeshOptions() { segmentation.min_region_volume = -1; }
};

struct RegionSummary {
  std::int32_t id = 0;
  double grid_volume = 0;   ///< volume of the region's node cells
  double shell_volume = 0;  ///< volume enclosed by its sized boundary
  double mesh_volume = 0;   ///< volume of its tets
  std::uint64_t tets = 0;
  double v_min = 0, v_max = 0;
  double mesh_seconds = 0;
};

struct MeshResult {
  TetMesh mesh;
  quality::QualityReport quality;
  merge::ConformityReport conformity;  ///< filled only with MeshOptions::check
  interfaces::RemeshStats surface;
  std::vector<RegionSummary> regions;
  std::size_t relabelled_nodes = 0;
  std::size_t fine_triangles = 0, sized_triangles = 0;
  /// Tets holding, strictly inside, grid nodes of another region farther than one grid spacing
  /// from the discontinuity, and such nodes (checked only with `check`; -1 otherwise).
  std::int64_t straddling_tets = -1, misplaced_nodes = -1;
  std::vector<std::array<double, 4>> misplaced_examples;  ///< x, y, z (model) and node region
  std::vector<StageRecord> stages;
};

/// Runs every stage; throws InputError for bad options, MeshingError when a stage fails.
MeshResult mesh_model(const Grid& grid, const MeshOptions& options, StageLog& log);

/// The report (JSON text): options, regions, surface and volume statistics, quality, stages.
std::string report_json(const MeshResult& result, const MeshOptions& options,
                        const std::string& model);

}  // namespace seistet
