// SPDX-License-Identifier: AGPL-3.0-or-later
#include "pipeline/pipeline.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <numeric>

#include "core/errors.h"
#include "core/parallel.h"
#include "interfaces/feature_curves.h"
#include "interfaces/feature_size.h"

namespace seistet {
namespace {

/// Expected tets in each node's cell: 6 sqrt(2) / h^3 times the cell volume (a regular tet of
/// edge h has volume h^3 / (6 sqrt(2))).
std::vector<double> expected_tets_per_node(const Grid& grid, const interfaces::SizeField& size) {
  const double cell = grid.dx * grid.dy * grid.dz;
  const auto& h = size.node_sizes();
  std::vector<double> cost(h.size());
  for (std::size_t i = 0; i < h.size(); ++i) {
    const double hi = h[i];
    cost[i] = 6 * std::sqrt(2.0) * cell / (hi * hi * hi);
  }
  return cost;
}

}  // namespace

Straddling count_straddling(const TetMesh& mesh, const Grid& grid,
                            const std::vector<std::int32_t>& label) {
  Straddling out;
  const double d[3] = {grid.dx, grid.dy, grid.dz};
  const std::int64_t n[3] = {grid.nx, grid.ny, grid.nz};
  for (std::size_t t = 0; t < mesh.tet_count(); ++t) {
    const double* p[4];
    double lo[3], hi[3];
    for (int k = 0; k < 3; ++k) lo[k] = 1e300, hi[k] = -1e300;
    for (int c = 0; c < 4; ++c) {
      p[c] = &mesh.coords[3 * mesh.tets[4 * t + c]];
      for (int k = 0; k < 3; ++k)
        lo[k] = std::min(lo[k], p[c][k]), hi[k] = std::max(hi[k], p[c][k]);
    }
    // Barycentric coordinates by the inverse of [p1-p0, p2-p0, p3-p0].
    double m[3][3];
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) m[r][c] = p[c + 1][r] - p[0][r];
    }
    const double det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
                       m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
                       m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    if (!(std::abs(det) > 0)) continue;
    double inv[3][3];
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) {
        const int r1 = (c + 1) % 3, r2 = (c + 2) % 3, c1 = (r + 1) % 3, c2 = (r + 2) % 3;
        inv[r][c] = (m[r1][c1] * m[r2][c2] - m[r1][c2] * m[r2][c1]) / det;
      }
    }
    std::int64_t i0[3], i1[3];
    for (int k = 0; k < 3; ++k) {
      i0[k] = std::max<std::int64_t>(0, static_cast<std::int64_t>(std::ceil(lo[k] / d[k])));
      i1[k] = std::min<std::int64_t>(n[k] - 1, static_cast<std::int64_t>(std::floor(hi[k] / d[k])));
    }
    bool straddles = false;
    for (std::int64_t iy = i0[1]; iy <= i1[1]; ++iy) {
      for (std::int64_t ix = i0[0]; ix <= i1[0]; ++ix) {
        for (std::int64_t iz = i0[2]; iz <= i1[2]; ++iz) {
          const double q[3] = {ix * d[0] - p[0][0], iy * d[1] - p[0][1], iz * d[2] - p[0][2]};
          double b[4];
          b[0] = 1;
          for (int r = 0; r < 3; ++r) {
            b[r + 1] = inv[r][0] * q[0] + inv[r][1] * q[1] + inv[r][2] * q[2];
            b[0] -= b[r + 1];
          }
          constexpr double kMargin = 1e-6;
          if (std::min({b[0], b[1], b[2], b[3]}) <= kMargin) continue;
          if (label[grid.index(ix, iy, iz)] == mesh.region[t]) continue;
          bool next_to_region = false;
          for (std::int64_t jy = std::max<std::int64_t>(iy - 1, 0);
               jy <= std::min(iy + 1, n[1] - 1); ++jy) {
            for (std::int64_t jx = std::max<std::int64_t>(ix - 1, 0);
                 jx <= std::min(ix + 1, n[0] - 1); ++jx) {
              for (std::int64_t jz = std::max<std::int64_t>(iz - 1, 0);
                   jz <= std::min(iz + 1, n[2] - 1); ++jz) {
                next_to_region = next_to_region || label[grid.index(jx, jy, jz)] == mesh.region[t];
              }
            }
          }
          if (!next_to_region) {
            ++out.nodes;
            straddles = true;
            if (out.examples.size() < 5) {
              out.examples.push_back({ix * d[0], iy * d[1], iz * d[2],
                                      static_cast<double>(label[grid.index(ix, iy, iz)])});
            }
          }
        }
      }
    }
    out.tets += straddles;
  }
  return out;
}

PreparedModel prepare_subdomains(const Grid& grid, const MeshOptions& options, StageLog& log,
                                 const interfaces::PatchRunner& patch_runner,
                                 const std::vector<interfaces::SizeSpot>& spots) {
  PreparedModel model;
  if (options.threads < 1) throw InputError("--threads must be >= 1");

  log.begin("size field");
  model.size = std::make_unique<interfaces::SizeField>(grid, options.size);
  interfaces::SizeField& size = *model.size;
  log.end(fmt::format("h from {:.1f} to {:.1f} m", size.min_size(), size.max_size()));

  log.begin("segmentation");
  interfaces::SegmentationOptions seg_options = options.segmentation;
  seg_options.threads = options.threads;
  if (seg_options.min_region_volume < 0) {
    // A given material volume is the user's regions: none is merged away unless asked.
    seg_options.min_region_volume = grid.material.empty() ? std::pow(size.min_size(), 3.0) : 0;
  }
  model.seg = interfaces::segment(grid, seg_options);
  model.min_region_volume = seg_options.min_region_volume;
  const interfaces::Segmentation& seg = model.seg;
  double thin_volume = 0, domain_volume = 0;
  for (const auto& t : seg.thin_transfers) thin_volume += t.volume;
  for (const auto& region : seg.regions) domain_volume += region.volume;
  // A merged region is a body the mesh no longer follows: say so where the user looks.
  const std::string merged =
      seg.small_merges.empty()
          ? std::string()
          : fmt::format(", {} region(s) under {:.3g} m^3 merged into neighbours (--min-region)",
                        seg.small_merges.size(), seg_options.min_region_volume);
  log.end(fmt::format("{} regions (jump {:.2f}), {:.3g} m^3 ({:.2f} %) of thin parts moved{}",
                      seg.regions.size(), seg_options.jump, thin_volume,
                      domain_volume > 0 ? 100 * thin_volume / domain_volume : 0.0, merged));

  log.begin("thickness");
  if (options.size.thickness_factor > 0) {
    // Thin parts of a region (pinch-outs, a salt cap's rim) get elements across them. The
    // search radius reaches h_max / 2 so thick regions are never bounded (capped for cost).
    const double spacing = std::min({grid.dx, grid.dy, grid.dz});
    const double radius =
        std::min(size.max_size() / (2 * options.size.thickness_factor), 16 * spacing);
    size.limit(interfaces::thickness_size_bound(
        grid, seg.label, options.size.thickness_factor, radius,
        std::max(options.size.hmin, options.size.thickness_floor_spacings * spacing),
        options.threads));
  }
  log.end(fmt::format("h from {:.1f} to {:.1f} m with the thickness bound", size.min_size(),
                      size.max_size()));

  log.begin("blocks");
  // Cut before the retries' spots lower the sizes: a ball moves no cut, so a retry changes
  // the surfaces and subdomains near its balls only.
  std::vector<double> node_cost = expected_tets_per_node(grid, size);
  model.blocks = interfaces::split_into_blocks(grid, seg, node_cost, options.blocks);
  if (!spots.empty()) {
    size.shrink(spots);
    node_cost = expected_tets_per_node(grid, size);  // the expected tets, as meshed
  }
  model.spots = spots;
  const auto block_count = static_cast<std::int32_t>(model.blocks.blocks.size());
  model.expected_tets.assign(block_count, 0);
  double total_cost = 0;
  for (std::size_t i = 0; i < node_cost.size(); ++i) {
    if (model.blocks.label[i] < 0) continue;
    model.expected_tets[model.blocks.label[i]] += node_cost[i];
    total_cost += node_cost[i];
  }
  model.order.resize(block_count);
  std::iota(model.order.begin(), model.order.end(), 0);
  std::stable_sort(model.order.begin(), model.order.end(), [&](std::size_t a, std::size_t b) {
    return model.expected_tets[a] > model.expected_tets[b];
  });
  const double largest = block_count > 0 ? model.expected_tets[model.order.front()] : 0;
  log.end(fmt::format("{} subdomains from {} regions, {:.0f} expected tets, largest {:.1f} %",
                      block_count, seg.regions.size(), total_cost,
                      total_cost > 0 ? 100 * largest / total_cost : 0.0));

  log.begin("interfaces");
  interfaces::SurfaceNetsOptions nets_options = options.surface_nets;
  nets_options.threads = options.threads;
  const interfaces::SurfaceComplex fine =
      interfaces::extract_fine_complex(grid, model.blocks.label, nets_options);
  if (options.check) {
    const std::string problem = interfaces::check_region_shells(fine, block_count);
    if (!problem.empty()) throw MeshingError("interface complex: " + problem);
  }
  const interfaces::CurveNetwork curves = interfaces::trace_feature_curves(fine);
  model.fine_triangles = fine.triangle_count();
  log.end(fmt::format("{} fine triangles, {} feature curves", fine.triangle_count(),
                      curves.curves.size()));

  log.begin("surfaces");
  interfaces::RemeshOptions remesh_options = options.remesh;
  remesh_options.threads = options.threads;
  if (remesh_options.max_deviation < 0) {
    const double smallest = std::min({grid.dx, grid.dy, grid.dz});
    remesh_options.max_deviation = 0.75 * smallest;
    remesh_options.deviation_axis_scale = {grid.dx / smallest, grid.dy / smallest,
                                           grid.dz / smallest};
  }
  model.sized =
      interfaces::remesh_complex(fine, curves, size, remesh_options, &model.surface, patch_runner);
  const interfaces::SurfaceComplex& sized = model.sized;
  if (options.check) {
    const std::string problem = interfaces::check_region_shells(sized, block_count);
    if (!problem.empty()) throw MeshingError("sized surfaces: " + problem);
  }
  // TetGen cannot recover from an intersecting boundary: remesh_complex repairs every crossing
  // it can and names what is left.
  const auto& intersections = model.surface.intersections;
  if (!intersections.empty()) {
    const auto& x = intersections.front();
    const auto a = sized.sides[x.first], b = sized.sides[x.second];
    // Where a cut plane meets an interface at a shallow angle, the blocks on the two sides of
    // the cut leave strips narrower than h between them; say how to avoid it.
    const auto is_cut = [&](interfaces::SidePair s) {
      return s.below >= 0 && model.blocks.region[s.below] == model.blocks.region[s.above];
    };
    std::string hint;
    for (const auto s : {a, b}) {
      if (hint.empty() && is_cut(s)) {
        hint = fmt::format(
            "; {}|{} is a block cut inside region {}, which passes too close to an interface "
            "for this target size: use fewer blocks (--blocks) or --blocks auto",
            s.below, s.above, model.blocks.region[s.below]);
      }
    }
    throw MeshingError(fmt::format(
        "sized surfaces intersect: the {}|{} and {}|{} interfaces near ({:.1f}, {:.1f}, "
        "{:.1f}){}",
        a.below, a.above, b.below, b.above, x.at[0] + grid.ox, x.at[1] + grid.oy,
        x.at[2] + grid.oz, hint));
  }
  model.inputs = subdomain::assemble_subdomains(sized, block_count);
  const auto& worst = model.surface.worst_triangle_at;
  log.end(fmt::format(
      "{} triangles in {} patches, min angle {:.1f} deg ({}|{} at {:.0f},{:.0f},{:.0f}), "
      "{} below 20 deg, edge/h p50 {:.2f}, {} curve vertices after {} rounds, {} fine "
      "vertices kept in {} repair rounds",
      sized.triangle_count(), model.surface.patches, model.surface.min_angle_deg,
      model.surface.worst_triangle_sides.below, model.surface.worst_triangle_sides.above,
      worst[0] + grid.ox, worst[1] + grid.oy, worst[2] + grid.oz,
      model.surface.triangles_below_20_deg, model.surface.edge_ratio_p50,
      model.surface.curve_vertices_kept, model.surface.curve_rounds, model.surface.frozen_vertices,
      model.surface.repair_rounds));
  return model;
}

subdomain::SubdomainTask make_task(const Grid& grid, const PreparedModel& model, std::size_t s) {
  subdomain::SubdomainTask task;
  task.id = static_cast<std::uint32_t>(s);
  task.region = model.blocks.region.at(s);
  task.input = model.inputs.at(s);
  std::array<double, 3> lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
  for (std::size_t i = 0; i < task.input.points.size(); ++i) {
    lo[i % 3] = std::min(lo[i % 3], task.input.points[i]);
    hi[i % 3] = std::max(hi[i % 3], task.input.points[i]);
  }
  // Three nodes of margin: velocity_at looks up to two cells beyond a point's own cell.
  // Members are the region's nodes, not just the block's: a cut is no discontinuity.
  constexpr std::int64_t kMargin = 3;
  task.window = interfaces::extract_window(grid, model.seg.label, task.region,
                                           model.seg.regions.at(task.region).v_mean, lo, hi,
                                           kMargin, model.size.get());
  return task;
}

void summarise(const Grid& grid, const PreparedModel& model,
               const std::vector<SubdomainSummary>& subdomains,
               const std::vector<quality::QualityReport>& parts, std::uint64_t vertex_count,
               MeshResult& result) {
  result.subdomains = subdomains;
  result.frame = grid.frame;
  result.block_cuts = model.blocks.cuts;
  result.thin_transfers = model.seg.thin_transfers;
  result.small_merges = model.seg.small_merges;
  result.min_region_volume = model.min_region_volume;
  const double origin_of_axis[3] = {grid.ox, grid.oy, grid.oz};
  for (auto& cut : result.block_cuts)
    cut.position += origin_of_axis[cut.axis];  // model coordinates
  result.surface = model.surface;
  result.fine_triangles = model.fine_triangles;
  result.sized_triangles = model.sized.triangle_count();
  result.quality = quality::combine(parts);
  result.quality.vertices = vertex_count;
  for (int k = 0; k < 3; ++k) result.quality.worst_dihedral_at[k] += origin_of_axis[k];
  result.retry_spots = model.spots;
  for (auto& spot : result.retry_spots)
    for (int k = 0; k < 3; ++k) spot.centre[k] += origin_of_axis[k];
  const auto region_count = static_cast<std::int32_t>(model.seg.regions.size());
  result.regions.assign(region_count, RegionSummary{});
  for (std::int32_t r = 0; r < region_count; ++r) {
    RegionSummary& s = result.regions[r];
    s.id = r;
    s.grid_volume = model.seg.regions[r].volume;
    s.material = model.seg.regions[r].material;
    if (s.material >= 0 && static_cast<std::size_t>(s.material) < grid.material_names.size()) {
      s.material_name = grid.material_names[static_cast<std::size_t>(s.material)];
    }
    const interfaces::Region& region = model.seg.regions[r];
    s.v_min = region.v_min;
    s.v_max = region.v_max;
    if (!grid.vs.empty()) s.vs_range = {region.vs_min, region.vs_max};
    if (!grid.rho.empty()) s.rho_range = {region.rho_min, region.rho_max};
  }
  for (std::size_t b = 0; b < model.inputs.size(); ++b) {
    result.regions[model.blocks.region[b]].shell_volume += model.inputs[b].enclosed_volume;
  }
  for (const SubdomainSummary& sub : subdomains) {
    RegionSummary& s = result.regions.at(sub.region);
    s.tets += sub.tets;
    s.mesh_volume += sub.volume;
    s.mesh_seconds += sub.seconds;
    ++s.subdomains;
  }
}

std::vector<io::EasiGroup> easi_groups(const MeshResult& result) {
  std::vector<io::EasiGroup> groups;
  for (const RegionSummary& s : result.regions) {
    if (!s.rho_range) return {};
    io::EasiGroup& g = groups.emplace_back();
    g.group = s.id;
    g.name = s.material_name;
    const std::array<double, 2> vs = s.vs_range.value_or(std::array<double, 2>{0, 0});
    const std::array<double, 2>& rho = *s.rho_range;
    if (s.v_min == s.v_max && vs[0] == vs[1] && rho[0] == rho[1]) {
      g.vp_vs_rho = {s.v_min, vs[0], rho[0]};
    }
  }
  return groups;
}

std::vector<std::string> region_names(const MeshResult& result) {
  std::vector<std::string> names;
  for (const RegionSummary& s : result.regions) names.push_back(s.material_name);
  return names;
}

void check_mesh(const Grid& grid, const PreparedModel& model, MeshResult& result) {
  result.conformity = merge::check_conformity(result.mesh);
  if (!result.conformity.ok()) {
    throw MeshingError("merged mesh is not conforming: " + result.conformity.describe());
  }
  const Straddling straddling = count_straddling(result.mesh, grid, model.seg.label);
  result.straddling_tets = straddling.tets;
  result.misplaced_nodes = straddling.nodes;
  for (const auto& e : straddling.examples) {
    result.misplaced_examples.push_back({e[0] + grid.ox, e[1] + grid.oy, e[2] + grid.oz, e[3]});
  }
}

bool RetryPlan::next(const PreparedModel& model, const std::vector<quality::QualityReport>& parts) {
  note_.clear();
  double smallest = std::numeric_limits<double>::infinity();
  std::vector<interfaces::SizeSpot> more;
  for (const quality::QualityReport& part : parts) {
    if (part.tets == 0) continue;
    smallest = std::min(smallest, part.dihedral.min);
    if (!(part.dihedral.min < options_.below_deg)) continue;
    const auto& at = part.worst_dihedral_at;
    const double h = model.size->size_at(at[0], at[1], at[2]);
    more.push_back({at, options_.radius_sizes * h, options_.size_factor});
  }
  last_is_best_ = smallest > best_dihedral_;
  if (last_is_best_) best_dihedral_ = smallest;
  if (more.empty()) return false;
  if (rounds_ < options_.rounds) {
    ++rounds_;
    spots_.insert(spots_.end(), more.begin(), more.end());
    note_ = fmt::format(
        "; {} below the angle floor (smallest {:.2f} deg): sizes lowered around {}, surfaces "
        "and volume again",
        more.size() == 1 ? "one subdomain" : fmt::format("{} subdomains", more.size()), smallest,
        more.size() == 1 ? "its worst tet" : "their worst tets");
    return true;
  }
  if (rounds_ > 0) {
    note_ = fmt::format(
        "; still below the angle floor after {} retries ({:.2f} deg){}", rounds_, smallest,
        last_is_best_ ? std::string()
                      : fmt::format(": the best of them ({:.2f} deg) kept", best_dihedral_));
  }
  return false;
}

MeshResult mesh_model(const Grid& grid, const MeshOptions& options, StageLog& log) {
  PreparedModel model;
  std::vector<subdomain::SubdomainResult> results;
  subdomain::IsolatedMeshers meshers(options.volume);
  RetryPlan retry(options.retry);
  for (;;) {
    PreparedModel round = prepare_subdomains(grid, options, log, {}, retry.spots());
    log.begin("volume");
    std::vector<subdomain::SubdomainResult> round_results(round.inputs.size());
    run_parallel(round.order, options.threads,
                 [&](std::size_t s) { round_results[s] = meshers.run(make_task(grid, round, s)); });
    std::size_t tet_count = 0;
    std::vector<quality::QualityReport> parts;
    for (const auto& r : round_results) tet_count += r.tet_count(), parts.push_back(r.quality);
    const bool again = retry.next(round, parts);
    log.end(
        fmt::format("{} tets in {} subdomains{}", tet_count, round_results.size(), retry.note()));
    if (retry.last_is_best()) model = std::move(round), results = std::move(round_results);
    if (!again) break;
  }

  log.begin("merge");
  MeshResult result;
  result.mesh = merge::merge_subdomains(model.sized.points, results);
  result.mesh.origin = {grid.ox, grid.oy, grid.oz};
  std::vector<SubdomainSummary> subdomains;
  std::vector<quality::QualityReport> parts;
  for (const auto& r : results) {
    subdomains.push_back({r.id, r.region, 0, model.expected_tets[r.id], r.tet_count(),
                          r.interior_count(), r.quality.volume, r.seconds});
    parts.push_back(r.quality);
  }
  results.clear();
  summarise(grid, model, subdomains, parts, result.mesh.vertex_count(), result);
  if (options.check) check_mesh(grid, model, result);
  log.end(fmt::format("{} vertices{}", result.mesh.vertex_count(),
                      options.check ? ", conformity checked" : ""));

  log.begin("time step");
  result.time_step =
      quality::measure_time_step(result.mesh, model.sized.vertex_count(), options.size.fmax,
                                 options.size.epw, options.size.size_by_vs);
  for (int k = 0; k < 3; ++k) result.time_step.mode_position[k] += result.mesh.origin[k];
  log.end(fmt::format("dt {:.4g} s, {:.3f} of the ideal lattice's", result.time_step.dt_stable,
                      result.time_step.dt_ratio));
  result.time_step.seconds = log.records().back().seconds;
  result.stages = log.records();
  return result;
}

std::string to_json(const merge::ConformityReport& c) {
  return nlohmann::json{{"ok", c.ok()},
                        {"non_positive_tets", c.non_positive_tets},
                        {"overshared_faces", c.overshared_faces},
                        {"hull_faces", c.hull_faces},
                        {"open_hull_edges", c.open_hull_edges},
                        {"duplicate_vertices", c.duplicate_vertices},
                        {"unused_vertices", c.unused_vertices},
                        {"untagged_hull_faces", c.untagged_hull_faces},
                        {"tagged_interior_faces", c.tagged_interior_faces},
                        {"volume_m3", c.volume}}
      .dump();
}

std::string report_json(const MeshResult& r, const MeshOptions& o, const std::string& model) {
  using nlohmann::json;
  // A length that is negative for one grid spacing (SegmentationOptions) as the CLI spells it.
  const auto length_or_auto = [](double length) {
    return length < 0 ? json("auto") : json(length);
  };
  json j;
  j["model"] = model;
  j["options"] = {
      {"fmax", o.size.fmax},
      {"epw", o.size.epw},
      {"hmin", o.size.hmin},
      {"hmax", std::isfinite(o.size.hmax) ? json(o.size.hmax) : json(nullptr)},
      {"grading", o.size.grading},
      {"size_by", o.size.size_by_vs ? "vs where the model has it (vp in fluids)" : "vp"},
      {"jump", o.segmentation.jump},
      {"sharp_jump", o.segmentation.sharp_jump},
      {"sharpness", o.segmentation.sharpness},
      {"min_thickness", length_or_auto(o.segmentation.min_thickness)},
      {"min_face_thickness", length_or_auto(o.segmentation.min_face_thickness)},
      {"min_region", o.segmentation.min_region_volume < 0 ? json("auto")
                                                          : json(o.segmentation.min_region_volume)},
      {"threads", o.threads},
      {"blocks",
       o.blocks.counts == std::array<int, 3>{0, 0, 0} ? json("auto") : json(o.blocks.counts)}};
  j["mesh_coordinates"] = r.z_up ? "z up (depth negative); report positions are model "
                                   "coordinates, z down"
                                 : "model coordinates, z down";
  if (r.frame) {
    j["frame"] = {{"meaning", "world (X, Y) = origin + x * x_axis + y * y_axis for mesh (x, y)"},
                  {"origin", r.frame->origin},
                  {"x_axis", r.frame->x_axis},
                  {"y_axis", r.frame->y_axis}};
  }
  j["quality"] = json::parse(quality::to_json(r.quality));
  j["time_step"] = json::parse(quality::to_json(r.time_step));
  json moved = json::array();
  double moved_volume = 0, domain_volume = 0;
  for (const auto& s : r.regions) domain_volume += s.grid_volume;
  for (const auto& t : r.thin_transfers) {
    moved.push_back({{"from_region", t.from >= 0 ? json(t.from) : json(nullptr)},
                     {"to_region", t.to},
                     {"from_velocity", t.from_velocity},
                     {"nodes", t.nodes},
                     {"volume_m3", t.volume}});
    moved_volume += t.volume;
  }
  j["thin_parts"] = {{"moved", moved},
                     {"moved_volume_m3", moved_volume},
                     {"moved_fraction", domain_volume > 0 ? moved_volume / domain_volume : 0.0}};
  json merges = json::array();
  double merged_volume = 0;
  for (const auto& m : r.small_merges) {
    merges.push_back({{"into_region", m.into},
                      {"nodes", m.nodes},
                      {"volume_m3", m.volume},
                      {"v_min_max", {m.v_min, m.v_max}},
                      {"first_node_xyz", m.first_node},
                      {"last_node_xyz", m.last_node}});
    merged_volume += m.volume;
  }
  j["small_regions"] = {
      {"min_volume_m3", r.min_region_volume},
      {"merged", merges},
      {"merged_volume_m3", merged_volume},
      {"merged_fraction", domain_volume > 0 ? merged_volume / domain_volume : 0.0}};
  json retries = json::array();
  for (const auto& spot : r.retry_spots)
    retries.push_back(
        {{"centre", spot.centre}, {"radius_m", spot.radius}, {"size_factor", spot.factor}});
  j["retries"] = {{"below_deg", o.retry.below_deg}, {"rounds", o.retry.rounds}, {"spots", retries}};
  j["surfaces"] = {{"fine_triangles", r.fine_triangles},
                   {"sized_triangles", r.sized_triangles},
                   {"patches", r.surface.patches},
                   {"curves", r.surface.curves},
                   {"curve_vertices_kept", r.surface.curve_vertices_kept},
                   {"curve_rounds", r.surface.curve_rounds},
                   {"curve_vertices_slid", r.surface.curve_vertices_slid},
                   {"curve_vertices_collapsed", r.surface.curve_vertices_collapsed},
                   {"box_face_triangles_improved", r.surface.box_face_triangles_improved},
                   {"interface_triangles_smoothed", r.surface.interface_triangles_smoothed},
                   {"min_wedge_deg", o.remesh.min_wedge_deg},
                   {"closed_wedges_repaired", r.surface.closed_wedges_repaired},
                   {"closed_wedges_left", r.surface.closed_wedges_left},
                   {"min_fine_opening_deg", r.surface.min_fine_opening_deg},
                   {"min_sized_opening_deg", r.surface.min_sized_opening_deg},
                   {"repair_rounds", r.surface.repair_rounds},
                   {"frozen_vertices", r.surface.frozen_vertices},
                   {"patch_seconds", r.surface.patch_seconds},
                   {"patch_critical_seconds", r.surface.patch_critical_seconds},
                   {"triangles_below_20_deg", r.surface.triangles_below_20_deg},
                   {"min_angle_deg", r.surface.min_angle_deg},
                   {"mean_min_angle_deg", r.surface.mean_min_angle_deg},
                   {"edge_over_target_p05", r.surface.edge_ratio_p05},
                   {"edge_over_target_p50", r.surface.edge_ratio_p50},
                   {"edge_over_target_p95", r.surface.edge_ratio_p95}};
  if (o.check) {
    j["conformity"] = json::parse(to_json(r.conformity));
  }
  if (r.straddling_tets >= 0) {
    j["interfaces_followed"] = {{"straddling_tets", r.straddling_tets},
                                {"misplaced_grid_nodes", r.misplaced_nodes},
                                {"misplaced_examples_xyz_region", r.misplaced_examples}};
  }
  json regions = json::array();
  for (const auto& s : r.regions) {
    regions.push_back(
        {{"region", s.id},
         {"material", s.material >= 0 ? json(s.material) : json(nullptr)},
         {"material_name", s.material_name.empty() ? json(nullptr) : json(s.material_name)},
         {"tets", s.tets},
         {"v_min", s.v_min},
         {"v_max", s.v_max},
         {"vs_min_max", s.vs_range ? json(*s.vs_range) : json(nullptr)},
         {"rho_min_max", s.rho_range ? json(*s.rho_range) : json(nullptr)},
         {"grid_volume_m3", s.grid_volume},
         {"shell_volume_m3", s.shell_volume},
         {"mesh_volume_m3", s.mesh_volume},
         {"mesh_seconds", s.mesh_seconds},
         {"subdomains", s.subdomains}});
  }
  j["regions"] = regions;
  json subdomains = json::array();
  for (const auto& s : r.subdomains) {
    subdomains.push_back({{"id", s.id},
                          {"region", s.region},
                          {"rank", s.rank},
                          {"expected_tets", s.expected_tets},
                          {"tets", s.tets},
                          {"interior_vertices", s.interior_vertices},
                          {"volume_m3", s.volume},
                          {"seconds", s.seconds}});
  }
  j["subdomains"] = subdomains;
  json cuts = json::array();
  for (const auto& c : r.block_cuts) {
    cuts.push_back({{"region", c.region},
                    {"axis", std::string(1, "xyz"[c.axis])},
                    {"position_m", c.position},
                    {"near_interface", c.near_interface}});
  }
  j["block_cuts"] = cuts;
  json ranks = json::array();
  for (const auto& s : r.ranks) {
    ranks.push_back({{"rank", s.rank},
                     {"subdomains", s.subdomains},
                     {"tets", s.tets},
                     {"seconds", s.seconds},
                     {"peak_rss_mib", s.peak_rss_mb}});
  }
  j["ranks"] = ranks;
  json stages = json::array();
  double total = 0;
  for (const auto& s : r.stages) {
    stages.push_back({{"stage", s.name}, {"seconds", s.seconds}, {"peak_rss_mib", s.peak_rss_mb}});
    total += s.seconds;
  }
  j["stages"] = stages;
  j["total_seconds"] = total;
  j["tets_per_second"] = total > 0 ? r.quality.tets / total : 0.0;
  return j.dump(2);
}

}  // namespace seistet
