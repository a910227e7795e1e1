// SPDX-License-Identifier: AGPL-3.0-or-later
#include "pipeline/pipeline.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <numeric>

#include "core/errors.h"
#include "core/parallel.h"
#include "interfaces/feature_curves.h"
#include "interfaces/feature_size.h"
#include "interfaces/velocity_sampler.h"

namespace seistet {
namespace {

/// Expected tets per region: the integral of 6 sqrt(2) / h^3 over its node cells.
std::vector<double> expected_tets(const Grid& grid, const interfaces::Segmentation& seg,
                                  const interfaces::SizeField& size) {
  std::vector<double> cost(seg.regions.size(), 0.0);
  const double cell = grid.dx * grid.dy * grid.dz;
  const auto& h = size.node_sizes();
  for (std::size_t i = 0; i < seg.label.size(); ++i) {
    if (seg.label[i] >= 0) cost[seg.label[i]] += 6 * std::sqrt(2.0) * cell / std::pow(h[i], 3.0);
  }
  return cost;
}

/// Counts tets holding a grid node of another region strictly inside (barycentric coordinates
/// all above a small margin), and such nodes, counting only nodes that are more than one grid
/// spacing from the discontinuity: none of their 6-neighbours belongs to the tet's region. (A
/// node next to a node of the tet's region is ambiguous: the discontinuity lies somewhere
/// between the two, and the surface is placed there to sub-node accuracy.)
struct Straddling {
  std::int64_t tets = 0, nodes = 0;
  std::vector<std::array<double, 4>> examples;  ///< (x, y, z, region of the node), local
};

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
      for (int k = 0; k < 3; ++k) lo[k] = std::min(lo[k], p[c][k]), hi[k] = std::max(hi[k], p[c][k]);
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
          constexpr int kSteps[6][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0},
                                        {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
          for (const auto& st : kSteps) {
            const std::int64_t jx = ix + st[0], jy = iy + st[1], jz = iz + st[2];
            if (jx < 0 || jy < 0 || jz < 0 || jx >= n[0] || jy >= n[1] || jz >= n[2]) continue;
            next_to_region = next_to_region || label[grid.index(jx, jy, jz)] == mesh.region[t];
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

}  // namespace

MeshResult mesh_model(const Grid& grid, const MeshOptions& options, StageLog& log) {
  MeshResult result;
  if (options.threads < 1) throw InputError("--threads must be >= 1");

  log.begin("size field");
  interfaces::SizeField size(grid, options.size);
  log.end(fmt::format("h from {:.1f} to {:.1f} m", size.min_size(), size.max_size()));

  log.begin("segmentation");
  interfaces::SegmentationOptions seg_options = options.segmentation;
  if (seg_options.min_region_volume < 0) {
    seg_options.min_region_volume = std::pow(2 * size.min_size(), 3.0);
  }
  interfaces::Segmentation seg = interfaces::segment(grid, seg_options);
  const auto region_count = static_cast<std::int32_t>(seg.regions.size());
  log.end(fmt::format("{} regions (jump {:.2f})", region_count, seg_options.jump));

  log.begin("thickness");
  if (options.size.thickness_factor > 0) {
    // Thin parts of a region (pinch-outs, a salt cap's rim) get elements across them. The
    // search radius reaches h_max / 2 so thick regions are never bounded (capped for cost).
    const double spacing = std::min({grid.dx, grid.dy, grid.dz});
    const double radius =
        std::min(size.max_size() / (2 * options.size.thickness_factor), 16 * spacing);
    size.limit(interfaces::thickness_size_bound(grid, seg.label, options.size.thickness_factor,
                                                radius, std::max(options.size.hmin, 2 * spacing)));
  }
  log.end(fmt::format("h from {:.1f} to {:.1f} m with the thickness bound", size.min_size(),
                      size.max_size()));

  log.begin("interfaces");
  const interfaces::SurfaceComplex fine =
      interfaces::extract_fine_complex(grid, seg.label, options.surface_nets);
  if (options.check) {
    const std::string problem = interfaces::check_region_shells(fine, region_count);
    if (!problem.empty()) throw MeshingError("interface complex: " + problem);
  }
  const interfaces::CurveNetwork curves = interfaces::trace_feature_curves(fine);
  result.fine_triangles = fine.triangle_count();
  log.end(fmt::format("{} fine triangles, {} feature curves", fine.triangle_count(),
                      curves.curves.size()));

  log.begin("surfaces");
  interfaces::RemeshOptions remesh_options = options.remesh;
  remesh_options.threads = options.threads;
  if (remesh_options.max_deviation < 0) {
    remesh_options.max_deviation = 0.75 * std::min({grid.dx, grid.dy, grid.dz});
  }
  const interfaces::SurfaceComplex sized =
      interfaces::remesh_complex(fine, curves, size, remesh_options, &result.surface);
  result.sized_triangles = sized.triangle_count();
  if (options.check) {
    const std::string problem = interfaces::check_region_shells(sized, region_count);
    if (!problem.empty()) throw MeshingError("sized surfaces: " + problem);
  }
  // TetGen cannot recover from an intersecting boundary: find it first and say where.
  const auto intersections = interfaces::find_self_intersections(sized, 1);
  if (!intersections.empty()) {
    const auto& x = intersections.front();
    const auto a = sized.sides[x.first], b = sized.sides[x.second];
    throw MeshingError(fmt::format(
        "sized surfaces intersect: the {}|{} and {}|{} interfaces near ({:.1f}, {:.1f}, {:.1f})",
        a.below, a.above, b.below, b.above, x.at[0] + grid.ox, x.at[1] + grid.oy,
        x.at[2] + grid.oz));
  }
  const auto& worst = result.surface.worst_triangle_at;
  log.end(fmt::format(
      "{} triangles in {} patches, min angle {:.1f} deg ({}|{} at {:.0f},{:.0f},{:.0f}), "
      "{} below 20 deg, edge/h p50 {:.2f}, {} curve vertices after {} rounds",
      sized.triangle_count(), result.surface.patches, result.surface.min_angle_deg,
      result.surface.worst_triangle_sides.below, result.surface.worst_triangle_sides.above,
      worst[0] + grid.ox, worst[1] + grid.oy, worst[2] + grid.oz,
      result.surface.triangles_below_20_deg, result.surface.edge_ratio_p50,
      result.surface.curve_vertices_kept, result.surface.curve_rounds));

  log.begin("volume");
  const std::vector<subdomain::SubdomainInput> inputs =
      subdomain::assemble_subdomains(sized, region_count);
  const std::vector<double> cost = expected_tets(grid, seg, size);
  std::vector<std::size_t> order(inputs.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return cost[a] > cost[b]; });
  std::vector<subdomain::SubdomainMesh> meshes(inputs.size());
  run_parallel(order, options.threads, [&](std::size_t s) {
    meshes[s] = subdomain::mesh_subdomain(inputs[s], size, options.volume);
  });
  std::size_t tet_count = 0;
  for (const auto& m : meshes) tet_count += m.tets.size() / 4;
  log.end(fmt::format("{} tets in {} subdomains", tet_count, meshes.size()));

  log.begin("merge");
  result.mesh = merge::merge_subdomains(sized.points, inputs, meshes);
  result.mesh.origin = {grid.ox, grid.oy, grid.oz};
  const interfaces::RegionVelocity velocity(grid, seg);
  const std::size_t nt = result.mesh.tet_count();
  result.mesh.velocity.resize(nt);
  result.mesh.target_size.resize(nt);
  constexpr std::size_t kChunk = 1 << 16;
  std::vector<std::size_t> chunks((nt + kChunk - 1) / kChunk);
  std::iota(chunks.begin(), chunks.end(), 0);
  run_parallel(chunks, options.threads, [&](std::size_t chunk) {
    for (std::size_t t = chunk * kChunk; t < std::min(nt, (chunk + 1) * kChunk); ++t) {
      double c[3] = {0, 0, 0};
      for (int k = 0; k < 4; ++k) {
        for (int j = 0; j < 3; ++j) {
          c[j] += 0.25 * result.mesh.coords[3 * result.mesh.tets[4 * t + k] + j];
        }
      }
      result.mesh.velocity[t] = static_cast<float>(velocity.at(result.mesh.region[t], c));
      double h;
      size.size_at(c, 1, &h);
      result.mesh.target_size[t] = static_cast<float>(h);
    }
  });
  if (options.check) {
    result.conformity = merge::check_conformity(result.mesh);
    if (!result.conformity.ok()) {
      throw MeshingError("merged mesh is not conforming: " + result.conformity.describe());
    }
  }
  log.end(fmt::format("{} vertices{}", result.mesh.vertex_count(),
                      options.check ? ", conformity checked" : ""));

  log.begin("quality");
  result.quality = quality::assess(result.mesh);
  result.regions.resize(region_count);
  for (std::int32_t r = 0; r < region_count; ++r) {
    RegionSummary& s = result.regions[r];
    s.id = r;
    s.grid_volume = seg.regions[r].volume;
    s.shell_volume = inputs[r].enclosed_volume;
    s.v_min = seg.regions[r].v_min;
    s.v_max = seg.regions[r].v_max;
    s.mesh_seconds = meshes[r].seconds;
  }
  for (std::size_t t = 0; t < nt; ++t) {
    RegionSummary& s = result.regions[result.mesh.region[t]];
    ++s.tets;
    s.mesh_volume += result.mesh.signed_volume(t);
  }
  if (options.check) {
    const Straddling straddling = count_straddling(result.mesh, grid, seg.label);
    result.straddling_tets = straddling.tets;
    result.misplaced_nodes = straddling.nodes;
    for (const auto& e : straddling.examples) {
      result.misplaced_examples.push_back({e[0] + grid.ox, e[1] + grid.oy, e[2] + grid.oz, e[3]});
    }
  }
  log.end(fmt::format("min dihedral {:.1f} deg, size ratio p50 {:.2f} p99 {:.2f}",
                      result.quality.dihedral.min, result.quality.size_ratio_p50,
                      result.quality.size_ratio_p99));
  result.stages = log.records();
  return result;
}

std::string report_json(const MeshResult& r, const MeshOptions& o, const std::string& model) {
  using nlohmann::json;
  json j;
  j["model"] = model;
  j["options"] = {{"fmax", o.size.fmax},
                  {"epw", o.size.epw},
                  {"hmin", o.size.hmin},
                  {"hmax", std::isfinite(o.size.hmax) ? json(o.size.hmax) : json(nullptr)},
                  {"grading", o.size.grading},
                  {"jump", o.segmentation.jump},
                  {"threads", o.threads}};
  j["quality"] = json::parse(quality::to_json(r.quality));
  j["surfaces"] = {{"fine_triangles", r.fine_triangles},
                   {"sized_triangles", r.sized_triangles},
                   {"patches", r.surface.patches},
                   {"curves", r.surface.curves},
                   {"curve_vertices_kept", r.surface.curve_vertices_kept},
                   {"curve_rounds", r.surface.curve_rounds},
                   {"triangles_below_20_deg", r.surface.triangles_below_20_deg},
                   {"min_angle_deg", r.surface.min_angle_deg},
                   {"mean_min_angle_deg", r.surface.mean_min_angle_deg},
                   {"edge_over_target_p05", r.surface.edge_ratio_p05},
                   {"edge_over_target_p50", r.surface.edge_ratio_p50},
                   {"edge_over_target_p95", r.surface.edge_ratio_p95}};
  if (o.check) {
    j["conformity"] = {{"ok", r.conformity.ok()},
                     {"non_positive_tets", r.conformity.non_positive_tets},
                     {"overshared_faces", r.conformity.overshared_faces},
                     {"hull_faces", r.conformity.hull_faces},
                     {"open_hull_edges", r.conformity.open_hull_edges},
                     {"duplicate_vertices", r.conformity.duplicate_vertices},
                     {"volume_m3", r.conformity.volume}};
  }
  if (r.straddling_tets >= 0) {
    j["interfaces_followed"] = {{"straddling_tets", r.straddling_tets},
                                {"misplaced_grid_nodes", r.misplaced_nodes},
                                {"misplaced_examples_xyz_region", r.misplaced_examples}};
  }
  json regions = json::array();
  for (const auto& s : r.regions) {
    regions.push_back({{"region", s.id},
                       {"tets", s.tets},
                       {"v_min", s.v_min},
                       {"v_max", s.v_max},
                       {"grid_volume_m3", s.grid_volume},
                       {"shell_volume_m3", s.shell_volume},
                       {"mesh_volume_m3", s.mesh_volume},
                       {"mesh_seconds", s.mesh_seconds}});
  }
  j["regions"] = regions;
  json stages = json::array();
  double total = 0;
  for (const auto& s : r.stages) {
    stages.push_back({{"stage", s.name}, {"seconds", s.seconds}, {"peak_rss_mib", s.peak_rss_mb}});
    total += s.seconds;
  }
  j["stages"] = stages;
  j["total_seconds"] = total;
  j["tets_per_second"] = total > 0 ? r.mesh.tet_count() / total : 0.0;
  return j.dump(2);
}

}  // namespace seistet
