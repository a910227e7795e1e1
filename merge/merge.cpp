// SPDX-License-Identifier: AGPL-3.0-or-later
#include "merge/merge.h"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <sstream>

#include "core/errors.h"

namespace seistet::merge {
namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;

Kernel::Point_3 point(const std::vector<double>& coords, std::uint64_t v) {
  return {coords[3 * v], coords[3 * v + 1], coords[3 * v + 2]};
}

}  // namespace

std::vector<std::uint64_t> interior_offsets(std::uint64_t boundary_count,
                                            const std::vector<std::uint64_t>& interior_counts) {
  std::vector<std::uint64_t> offsets(interior_counts.size());
  std::uint64_t next = boundary_count;
  for (std::size_t s = 0; s < interior_counts.size(); ++s) {
    offsets[s] = next;
    next += interior_counts[s];
  }
  return offsets;
}

TetMesh merge_subdomains(const std::vector<double>& boundary_points,
                         const std::vector<subdomain::SubdomainResult>& results) {
  const std::uint64_t boundary_count = boundary_points.size() / 3;
  std::vector<std::uint64_t> counts;
  std::size_t tet_total = 0;
  for (const auto& r : results) {
    counts.push_back(r.interior_count());
    tet_total += r.tet_count();
  }
  const auto offsets = interior_offsets(boundary_count, counts);
  TetMesh out;
  out.coords = boundary_points;
  for (const auto& r : results) {
    out.coords.insert(out.coords.end(), r.interior_points.begin(), r.interior_points.end());
  }
  out.tets.reserve(4 * tet_total);
  out.region.reserve(tet_total);
  for (std::size_t s = 0; s < results.size(); ++s) {
    const auto& r = results[s];
    for (const std::uint64_t id : r.boundary_ids) {
      if (id >= boundary_count) {
        throw MeshingError("merge: subdomain " + std::to_string(r.id) + " uses boundary vertex " +
                           std::to_string(id) + " of " + std::to_string(boundary_count));
      }
    }
    for (const std::uint32_t v : r.tets) {
      if (v >= r.boundary_ids.size() + r.interior_count()) {
        throw MeshingError("merge: subdomain " + std::to_string(r.id) + " uses vertex " +
                           std::to_string(v) + " it does not have");
      }
      out.tets.push_back(global_vertex(r, offsets[s], v));
    }
    out.region.insert(out.region.end(), r.tet_count(), r.region);
    out.velocity.insert(out.velocity.end(), r.velocity.begin(), r.velocity.end());
    out.vs.insert(out.vs.end(), r.vs.begin(), r.vs.end());
    out.rho.insert(out.rho.end(), r.rho.begin(), r.rho.end());
    out.target_size.insert(out.target_size.end(), r.target_size.begin(), r.target_size.end());
    out.boundary.insert(out.boundary.end(), r.boundary.begin(), r.boundary.end());
  }
  // Per-tet arrays are all or nothing.
  if (out.velocity.size() != tet_total) out.velocity.clear();
  if (out.vs.size() != tet_total) out.vs.clear();
  if (out.rho.size() != tet_total) out.rho.clear();
  if (out.target_size.size() != tet_total) out.target_size.clear();
  if (out.boundary.size() != tet_total) out.boundary.clear();
  return out;
}

std::string ConformityReport::describe() const {
  std::ostringstream s;
  s << tets << " tets, " << non_positive_tets << " not positively oriented, " << overshared_faces
    << " faces shared by more than two tets, " << hull_faces << " hull faces, " << open_hull_edges
    << " open hull edges, " << duplicate_vertices << " duplicate vertices, " << unused_vertices
    << " unused vertices, " << untagged_hull_faces << " untagged hull faces, "
    << tagged_interior_faces << " tagged interior face sides, volume " << volume;
  return s.str();
}

ConformityReport check_conformity(const TetMesh& mesh) {
  ConformityReport r;
  const std::size_t nt = mesh.tet_count(), nv = mesh.vertex_count();
  r.tets = nt;
  std::vector<std::uint8_t> used(nv, 0);
  // Each tet side as its sorted corners and its PUML boundary tag (0 without tags).
  std::vector<std::pair<std::array<std::uint64_t, 3>, std::uint8_t>> faces;
  faces.reserve(4 * nt);
  const bool tagged = mesh.boundary.size() == nt;
  for (std::size_t t = 0; t < nt; ++t) {
    const std::uint64_t* v = &mesh.tets[4 * t];
    for (int k = 0; k < 4; ++k) used[v[k]] = 1;
    if (CGAL::orientation(point(mesh.coords, v[0]), point(mesh.coords, v[1]),
                          point(mesh.coords, v[2]), point(mesh.coords, v[3])) != CGAL::POSITIVE) {
      ++r.non_positive_tets;
    }
    r.volume += mesh.signed_volume(t);
    // The side opposite corner k is PUML face kPumlFaceOpposite[k] (kPumlFaceVertices).
    constexpr int kFaces[4][3] = {{1, 2, 3}, {0, 3, 2}, {0, 1, 3}, {0, 2, 1}};
    constexpr int kPumlFaceOpposite[4] = {2, 3, 1, 0};
    for (int k = 0; k < 4; ++k) {
      std::array<std::uint64_t, 3> face{v[kFaces[k][0]], v[kFaces[k][1]], v[kFaces[k][2]]};
      std::sort(face.begin(), face.end());
      const auto tag =
          tagged
              ? static_cast<std::uint8_t>((mesh.boundary[t] >> (8 * kPumlFaceOpposite[k])) & 0xff)
              : std::uint8_t{0};
      faces.emplace_back(face, tag);
    }
  }
  r.unused_vertices = static_cast<std::uint64_t>(std::count(used.begin(), used.end(), 0));
  std::sort(faces.begin(), faces.end());
  std::vector<std::array<std::uint64_t, 2>> hull_edges;
  for (std::size_t i = 0; i < faces.size();) {
    std::size_t j = i;
    while (j < faces.size() && faces[j].first == faces[i].first) ++j;
    if (j - i > 2) ++r.overshared_faces;
    if (tagged && j - i == 1 && faces[i].second == kInteriorFace) ++r.untagged_hull_faces;
    if (tagged && j - i == 2) {
      r.tagged_interior_faces +=
          (faces[i].second != kInteriorFace) + (faces[i + 1].second != kInteriorFace);
    }
    if (j - i == 1) {
      ++r.hull_faces;
      const auto& f = faces[i].first;
      hull_edges.push_back({f[0], f[1]});
      hull_edges.push_back({f[0], f[2]});
      hull_edges.push_back({f[1], f[2]});
    }
    i = j;
  }
  std::sort(hull_edges.begin(), hull_edges.end());
  for (std::size_t i = 0; i < hull_edges.size();) {
    std::size_t j = i;
    while (j < hull_edges.size() && hull_edges[j] == hull_edges[i]) ++j;
    if (j - i != 2) ++r.open_hull_edges;
    i = j;
  }
  std::vector<std::array<double, 3>> xyz(nv);
  for (std::size_t v = 0; v < nv; ++v) {
    xyz[v] = {mesh.coords[3 * v], mesh.coords[3 * v + 1], mesh.coords[3 * v + 2]};
  }
  std::sort(xyz.begin(), xyz.end());
  for (std::size_t v = 1; v < nv; ++v) r.duplicate_vertices += xyz[v] == xyz[v - 1];
  return r;
}

}  // namespace seistet::merge
