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

TetMesh merge_subdomains(const std::vector<double>& boundary_points,
                         const std::vector<subdomain::SubdomainInput>& inputs,
                         const std::vector<subdomain::SubdomainMesh>& meshes) {
  if (inputs.size() != meshes.size()) throw MeshingError("merge: inputs and meshes differ");
  TetMesh out;
  const std::uint64_t boundary_count = boundary_points.size() / 3;
  std::vector<std::uint64_t> interior_offset(meshes.size());
  std::uint64_t next = boundary_count, tet_total = 0;
  for (std::size_t s = 0; s < meshes.size(); ++s) {  // exclusive scan
    interior_offset[s] = next;
    next += meshes[s].interior_points.size() / 3;
    tet_total += meshes[s].tets.size() / 4;
  }
  out.coords.reserve(3 * next);
  out.coords = boundary_points;
  for (const auto& m : meshes) {
    out.coords.insert(out.coords.end(), m.interior_points.begin(), m.interior_points.end());
  }
  out.tets.reserve(4 * tet_total);
  out.region.reserve(tet_total);
  for (std::size_t s = 0; s < meshes.size(); ++s) {
    const auto& m = meshes[s];
    const auto& ids = inputs[s].vertex_ids;
    if (m.boundary_vertex_count != ids.size()) {
      throw MeshingError("merge: subdomain " + std::to_string(m.region) + " boundary mismatch");
    }
    for (std::size_t t = 0; t < m.tets.size(); t += 4) {
      std::array<std::uint64_t, 4> g;
      for (int k = 0; k < 4; ++k) {
        const std::uint32_t local = m.tets[t + k];
        g[k] = local < ids.size() ? ids[local] : interior_offset[s] + (local - ids.size());
      }
      const auto o = CGAL::orientation(point(out.coords, g[0]), point(out.coords, g[1]),
                                       point(out.coords, g[2]), point(out.coords, g[3]));
      if (o == CGAL::COPLANAR) {
        throw MeshingError("merge: a flat tet in the subdomain of region " + std::to_string(m.region));
      }
      if (o == CGAL::NEGATIVE) std::swap(g[2], g[3]);
      out.tets.insert(out.tets.end(), g.begin(), g.end());
      out.region.push_back(m.region);
    }
  }
  return out;
}

std::string ConformityReport::describe() const {
  std::ostringstream s;
  s << tets << " tets, " << non_positive_tets << " not positively oriented, " << overshared_faces
    << " faces shared by more than two tets, " << hull_faces << " hull faces, " << open_hull_edges
    << " open hull edges, " << duplicate_vertices << " duplicate vertices, " << unused_vertices
    << " unused vertices, volume " << volume;
  return s.str();
}

ConformityReport check_conformity(const TetMesh& mesh) {
  ConformityReport r;
  const std::size_t nt = mesh.tet_count(), nv = mesh.vertex_count();
  r.tets = nt;
  std::vector<std::uint8_t> used(nv, 0);
  std::vector<std::array<std::uint64_t, 3>> faces;
  faces.reserve(4 * nt);
  for (std::size_t t = 0; t < nt; ++t) {
    const std::uint64_t* v = &mesh.tets[4 * t];
    for (int k = 0; k < 4; ++k) used[v[k]] = 1;
    if (CGAL::orientation(point(mesh.coords, v[0]), point(mesh.coords, v[1]),
                          point(mesh.coords, v[2]), point(mesh.coords, v[3])) != CGAL::POSITIVE) {
      ++r.non_positive_tets;
    }
    r.volume += mesh.signed_volume(t);
    constexpr int kFaces[4][3] = {{1, 2, 3}, {0, 3, 2}, {0, 1, 3}, {0, 2, 1}};
    for (const auto& f : kFaces) {
      std::array<std::uint64_t, 3> face{v[f[0]], v[f[1]], v[f[2]]};
      std::sort(face.begin(), face.end());
      faces.push_back(face);
    }
  }
  r.unused_vertices = static_cast<std::uint64_t>(std::count(used.begin(), used.end(), 0));
  std::sort(faces.begin(), faces.end());
  std::vector<std::array<std::uint64_t, 2>> hull_edges;
  for (std::size_t i = 0; i < faces.size();) {
    std::size_t j = i;
    while (j < faces.size() && faces[j] == faces[i]) ++j;
    if (j - i > 2) ++r.overshared_faces;
    if (j - i == 1) {
      ++r.hull_faces;
      const auto& f = faces[i];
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
