// SPDX-License-Identifier: AGPL-3.0-or-later
#include "subdomain/task.h"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <string>
#include <utility>

#include "core/bytes.h"
#include "core/errors.h"
#include "interfaces/interface_complex.h"

namespace seistet::subdomain {
namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;

const double* vertex(const SubdomainInput& input, const std::vector<double>& interior,
                     std::uint32_t v) {
  const std::size_t nb = input.vertex_ids.size();
  return v < nb ? &input.points[3 * v] : &interior[3 * (v - nb)];
}

std::array<double, 3> centroid(const SubdomainInput& input, const SubdomainResult& result,
                               std::size_t t) {
  std::array<double, 3> c{0, 0, 0};
  for (int k = 0; k < 4; ++k) {
    const double* p = vertex(input, result.interior_points, result.tets[4 * t + k]);
    for (int j = 0; j < 3; ++j) c[j] += 0.25 * p[j];
  }
  return c;
}

using Face = std::array<std::uint32_t, 3>;

void put_input(ByteWriter& w, const SubdomainInput& in) {
  w.put(in.region);
  w.put_vector(in.vertex_ids);
  w.put_vector(in.points);
  w.put_vector(in.triangles);
  w.put_vector(in.neighbour);
  w.put_vector(in.holes);
  w.put(in.enclosed_volume);
}

SubdomainInput get_input(ByteReader& r) {
  SubdomainInput in;
  in.region = r.get<std::int32_t>();
  in.vertex_ids = r.get_vector<std::uint64_t>();
  in.points = r.get_vector<double>();
  in.triangles = r.get_vector<std::uint32_t>();
  in.neighbour = r.get_vector<std::int32_t>();
  in.holes = r.get_vector<double>();
  in.enclosed_volume = r.get<double>();
  return in;
}

void put_quality(ByteWriter& w, const quality::QualityReport& q) {
  w.put(q.tets);
  w.put(q.vertices);
  std::vector<std::int32_t> regions;
  std::vector<std::uint64_t> counts;
  for (const auto& [region, tets] : q.tets_per_region) {
    regions.push_back(region);
    counts.push_back(tets);
  }
  w.put_vector(regions);
  w.put_vector(counts);
  w.put(q.volume);
  w.put(q.inverted_tets);
  w.put(q.sliver_tets);
  w.put(q.dihedral);
  w.put(q.aspect_ratio);
  w.put(q.radius_ratio);
  w.put(std::array<double, 5>{q.size_ratio_p01, q.size_ratio_p50, q.size_ratio_p99,
                              q.size_ratio_min, q.size_ratio_max});
  w.put(q.cfl_efficiency);
  w.put(q.worst_dihedral_at);
  w.put(q.min_inradius_over_velocity);
  w.put(q.min_target_over_velocity);
  w.put_vector(q.size_ratio_histogram);
}

quality::QualityReport get_quality(ByteReader& r) {
  quality::QualityReport q;
  q.tets = r.get<std::uint64_t>();
  q.vertices = r.get<std::uint64_t>();
  const auto regions = r.get_vector<std::int32_t>();
  const auto counts = r.get_vector<std::uint64_t>();
  if (regions.size() != counts.size()) throw std::runtime_error("quality buffer is inconsistent");
  for (std::size_t i = 0; i < regions.size(); ++i)
    q.tets_per_region.emplace_back(regions[i], counts[i]);
  q.volume = r.get<double>();
  q.inverted_tets = r.get<std::uint64_t>();
  q.sliver_tets = r.get<std::uint64_t>();
  q.dihedral = r.get<quality::MinMeanMax>();
  q.aspect_ratio = r.get<quality::MinMeanMax>();
  q.radius_ratio = r.get<quality::MinMeanMax>();
  const auto ratios = r.get<std::array<double, 5>>();
  q.size_ratio_p01 = ratios[0];
  q.size_ratio_p50 = ratios[1];
  q.size_ratio_p99 = ratios[2];
  q.size_ratio_min = ratios[3];
  q.size_ratio_max = ratios[4];
  q.cfl_efficiency = r.get<double>();
  q.worst_dihedral_at = r.get<std::array<double, 3>>();
  q.min_inradius_over_velocity = r.get<double>();
  q.min_target_over_velocity = r.get<double>();
  q.size_ratio_histogram = r.get_vector<std::uint64_t>();
  return q;
}

void expect_end(const ByteReader& r, const char* what) {
  if (!r.at_end()) throw std::runtime_error(std::string(what) + " buffer has trailing bytes");
}

}  // namespace

std::uint8_t face_tag(std::int32_t neighbour) {
  if (neighbour >= 0) return kInteriorFace;
  if (neighbour == interfaces::kBoxZMin || neighbour == interfaces::kAir) return kFreeSurface;
  return kAbsorbing;
}

SubdomainResult oriented_result(const SubdomainInput& input, SubdomainMesh mesh) {
  if (mesh.boundary_vertex_count != input.vertex_ids.size()) {
    throw MeshingError("subdomain of label " + std::to_string(input.region) +
                       ": mesh and boundary disagree on the boundary vertex count");
  }
  SubdomainResult result;
  result.boundary_ids = input.vertex_ids;
  result.interior_points = std::move(mesh.interior_points);
  result.tets = std::move(mesh.tets);
  result.seconds = mesh.seconds;
  for (std::size_t t = 0; t < result.tets.size(); t += 4) {
    std::array<Kernel::Point_3, 4> p;
    for (int k = 0; k < 4; ++k) {
      const double* c = vertex(input, result.interior_points, result.tets[t + k]);
      p[k] = {c[0], c[1], c[2]};
    }
    const auto o = CGAL::orientation(p[0], p[1], p[2], p[3]);
    if (o == CGAL::COPLANAR) {
      throw MeshingError("a flat tet in the subdomain of label " + std::to_string(input.region));
    }
    if (o == CGAL::NEGATIVE) std::swap(result.tets[t + 2], result.tets[t + 3]);
  }
  return result;
}

SubdomainResult run_task(const SubdomainTask& task, const VolumeOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  const interfaces::ModelWindow& window = task.window;
  const SizeLookup size = [&window](const double* p) { return window.size_at(p); };
  SubdomainMesh mesh = mesh_subdomain(task.input, size, options);
  const SizeLookup velocity = [&window](const double* p) { return window.velocity_at(p); };
  if (options.relief.below_deg > 0)
    relieve_slivers(task.input.points, task.input.triangles, mesh, velocity, options.relief);
  improve_by_flips(task.input.points, task.input.triangles, mesh.interior_points, mesh.tets,
                   velocity, options.flips);
  SubdomainResult result = oriented_result(task.input, std::move(mesh));
  if (options.smoothing.sweeps > 0) {
    // Velocities at the centroids TetGen, the relief and the flips left; sampled again below.
    std::vector<double> tet_velocity(result.tet_count());
    for (std::size_t t = 0; t < tet_velocity.size(); ++t)
      tet_velocity[t] = velocity(centroid(task.input, result, t).data());
    smooth_for_time_step(task.input.points, result.interior_points, result.tets, tet_velocity,
                         options.smoothing);
  }
  result.id = task.id;
  result.region = task.region;

  // Boundary tags: a tet face is tagged when it is one of the subdomain's hull triangles.
  std::vector<std::pair<Face, std::uint8_t>> tagged;
  for (std::size_t f = 0; f < task.input.neighbour.size(); ++f) {
    const std::uint8_t tag = face_tag(task.input.neighbour[f]);
    const std::uint32_t* v = &task.input.triangles[3 * f];
    if (tag != kInteriorFace) tagged.push_back({sorted_face(v[0], v[1], v[2]), tag});
  }
  std::sort(tagged.begin(), tagged.end());
  const std::uint32_t nb = static_cast<std::uint32_t>(task.input.vertex_ids.size());

  const std::size_t nt = result.tet_count();
  result.velocity.resize(nt);
  if (!window.vs.empty()) result.vs.resize(nt);
  if (!window.rho.empty()) result.rho.resize(nt);
  result.target_size.resize(nt);
  result.boundary.assign(nt, 0);
  TetMesh local;  // for the quality report only
  local.coords = task.input.points;
  local.coords.insert(local.coords.end(), result.interior_points.begin(),
                      result.interior_points.end());
  local.tets.assign(result.tets.begin(), result.tets.end());
  for (std::size_t t = 0; t < nt; ++t) {
    const std::uint32_t* v = &result.tets[4 * t];
    const std::array<double, 3> c = centroid(task.input, result, t);
    result.velocity[t] = static_cast<float>(window.velocity_at(c.data()));
    if (!result.vs.empty()) result.vs[t] = static_cast<float>(window.vs_at(c.data()));
    if (!result.rho.empty()) result.rho[t] = static_cast<float>(window.rho_at(c.data()));
    result.target_size[t] = static_cast<float>(window.size_at(c.data()));
    if (tagged.empty()) continue;
    for (int f = 0; f < 4; ++f) {
      const std::uint32_t a = v[kPumlFaceVertices[f][0]], b = v[kPumlFaceVertices[f][1]],
                          c2 = v[kPumlFaceVertices[f][2]];
      if (a >= nb || b >= nb || c2 >= nb) continue;
      const Face key = sorted_face(a, b, c2);
      const auto it =
          std::lower_bound(tagged.begin(), tagged.end(), std::make_pair(key, std::uint8_t{0}));
      if (it != tagged.end() && it->first == key) {
        result.boundary[t] |= static_cast<std::int32_t>(it->second) << (8 * f);
      }
    }
  }
  local.region.assign(nt, task.region);
  local.velocity = result.velocity;
  local.target_size = result.target_size;
  result.quality = quality::assess(local);
  result.quality.vertices = 0;  // vertices are shared between subdomains: counted by the merge
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

std::vector<std::uint8_t> encode(const SubdomainTask& task) {
  ByteWriter w;
  const auto& in = task.input;
  w.reserve(1024 + in.vertex_ids.size() * 8 + in.points.size() * 8 + in.triangles.size() * 4 +
            in.neighbour.size() * 4 + in.holes.size() * 8 + task.window.node_count() * 9);
  w.put(task.id);
  w.put(task.region);
  put_input(w, task.input);
  interfaces::encode(task.window, w);
  return w.take();
}

std::pair<std::uint32_t, std::int32_t> encoded_task_header(const std::vector<std::uint8_t>& bytes) {
  ByteReader r(bytes);
  const auto id = r.get<std::uint32_t>();
  return {id, r.get<std::int32_t>()};
}

SubdomainTask decode_task(const std::vector<std::uint8_t>& bytes) {
  ByteReader r(bytes);
  SubdomainTask task;
  task.id = r.get<std::uint32_t>();
  task.region = r.get<std::int32_t>();
  task.input = get_input(r);
  task.window = interfaces::decode_model_window(r);
  expect_end(r, "task");
  // Meshing samples velocities and membership too.
  if (task.window.velocity.empty() || task.window.member.empty()) {
    throw std::runtime_error("task window arrays do not match its node count");
  }
  return task;
}

std::vector<std::uint8_t> encode(const SubdomainResult& result) {
  ByteWriter w;
  w.reserve(1024 + result.boundary_ids.size() * 8 + result.interior_points.size() * 8 +
            result.tets.size() * 4 + result.tet_count() * 12 +
            result.quality.size_ratio_histogram.size() * 8);
  w.put(result.id);
  w.put(result.region);
  w.put_vector(result.boundary_ids);
  w.put_vector(result.interior_points);
  w.put_vector(result.tets);
  w.put_vector(result.velocity);
  w.put_vector(result.vs);
  w.put_vector(result.rho);
  w.put_vector(result.target_size);
  w.put_vector(result.boundary);
  put_quality(w, result.quality);
  w.put(result.seconds);
  return w.take();
}

SubdomainResult decode_result(const std::vector<std::uint8_t>& bytes) {
  ByteReader r(bytes);
  SubdomainResult result;
  result.id = r.get<std::uint32_t>();
  result.region = r.get<std::int32_t>();
  result.boundary_ids = r.get_vector<std::uint64_t>();
  result.interior_points = r.get_vector<double>();
  result.tets = r.get_vector<std::uint32_t>();
  result.velocity = r.get_vector<float>();
  result.vs = r.get_vector<float>();
  result.rho = r.get_vector<float>();
  result.target_size = r.get_vector<float>();
  result.boundary = r.get_vector<std::int32_t>();
  result.quality = get_quality(r);
  result.seconds = r.get<double>();
  expect_end(r, "result");
  return result;
}

std::vector<std::uint8_t> encode(const quality::QualityReport& report) {
  ByteWriter w;
  put_quality(w, report);
  return w.take();
}

quality::QualityReport decode_quality(const std::vector<std::uint8_t>& bytes) {
  ByteReader r(bytes);
  auto q = get_quality(r);
  expect_end(r, "quality");
  return q;
}

}  // namespace seistet::subdomain
