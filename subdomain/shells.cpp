// SPDX-License-Identifier: AGPL-3.0-or-later
#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>

#include "core/errors.h"
#include "subdomain/subdomain.h"

namespace seistet::subdomain {
namespace {

struct Vec3 {
  double x, y, z;
};
Vec3 minus(const Vec3& a, const Vec3& b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
double dot(const Vec3& a, const Vec3& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
double norm(const Vec3& a) { return std::sqrt(dot(a, a)); }

Vec3 point(const std::vector<double>& p, std::uint32_t i) {
  return {p[3 * i], p[3 * i + 1], p[3 * i + 2]};
}

/// Edge-connected components of a triangle set; returns a component id per triangle.
std::vector<std::uint32_t> triangle_components(const std::vector<std::uint32_t>& tris) {
  const std::size_t n = tris.size() / 3;
  std::vector<std::uint32_t> parent(n);
  std::iota(parent.begin(), parent.end(), 0u);
  auto find = [&](std::uint32_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  std::vector<std::array<std::uint32_t, 3>> edges;  // (min, max, triangle)
  edges.reserve(3 * n);
  for (std::uint32_t t = 0; t < n; ++t) {
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t a = tris[3 * t + k], b = tris[3 * t + (k + 1) % 3];
      edges.push_back({std::min(a, b), std::max(a, b), t});
    }
  }
  std::sort(edges.begin(), edges.end());
  // Triangles join across an edge that exactly two of them use: where a small body touches
  // the region's other boundary along an edge (four triangles there), its shell stays a
  // component of its own, so its cavity is found and gets its hole point.
  for (std::size_t i = 0; i < edges.size();) {
    std::size_t j = i;
    while (j < edges.size() && edges[j][0] == edges[i][0] && edges[j][1] == edges[i][1]) ++j;
    if (j - i == 2) parent[find(edges[i + 1][2])] = find(edges[i][2]);
    i = j;
  }
  std::vector<std::uint32_t> component(n);
  for (std::uint32_t t = 0; t < n; ++t) component[t] = find(t);
  return component;
}

/// A hole point for the cavity shell `root` of `sub` (written to `hole`): just beyond one of the
/// shell's faces, into the cavity, a small fraction of the face's inradius away. A thin part of
/// another region at that face could put the point back inside the region, where TetGen would
/// carve the region itself away, so the point is kept only where the region's winding number
/// says it is outside; the shell's largest faces are tried first, each at shrinking steps.
bool find_cavity_point(const SubdomainInput& sub, const std::vector<std::uint32_t>& component,
                       std::uint32_t root, double* hole) {
  std::vector<std::pair<double, std::uint32_t>> faces;  // (-area, triangle)
  for (std::uint32_t t = 0; t < component.size(); ++t) {
    if (component[t] != root) continue;
    const Vec3 a = point(sub.points, sub.triangles[3 * t]);
    const Vec3 b = point(sub.points, sub.triangles[3 * t + 1]);
    const Vec3 c = point(sub.points, sub.triangles[3 * t + 2]);
    faces.push_back({-norm(cross(minus(b, a), minus(c, a))), t});
  }
  constexpr std::size_t kFacesTried = 8;
  const std::size_t tried = std::min(faces.size(), kFacesTried);
  std::partial_sort(faces.begin(), faces.begin() + static_cast<std::ptrdiff_t>(tried), faces.end());
  for (std::size_t f = 0; f < tried; ++f) {
    const std::uint32_t t = faces[f].second;
    const Vec3 a = point(sub.points, sub.triangles[3 * t]);
    const Vec3 b = point(sub.points, sub.triangles[3 * t + 1]);
    const Vec3 c = point(sub.points, sub.triangles[3 * t + 2]);
    const Vec3 n = cross(minus(b, a), minus(c, a));
    const double perimeter = norm(minus(b, a)) + norm(minus(c, b)) + norm(minus(a, c));
    const double inradius = norm(n) / perimeter;
    for (const double fraction : {0.05, 0.01, 0.002}) {
      const double step = fraction * inradius / norm(n);
      const Vec3 candidate{(a.x + b.x + c.x) / 3 + n.x * step, (a.y + b.y + c.y) / 3 + n.y * step,
                           (a.z + b.z + c.z) / 3 + n.z * step};
      const double winding = interfaces::winding_number(sub.points, sub.triangles,
                                                        {candidate.x, candidate.y, candidate.z});
      if (winding < -0.5) {  // inside a shell of the region turned inside out, not a cavity
        throw MeshingError("region " + std::to_string(sub.region) +
                           ": a shell of it is turned inside out near (" +
                           std::to_string(candidate.x) + ", " + std::to_string(candidate.y) + ", " +
                           std::to_string(candidate.z) + ")");
      }
      if (winding < 0.5) {
        hole[0] = candidate.x;
        hole[1] = candidate.y;
        hole[2] = candidate.z;
        return true;
      }
    }
  }
  return false;
}

}  // namespace

std::vector<SubdomainInput> assemble_subdomains(const interfaces::SurfaceComplex& sized,
                                                std::int32_t region_count) {
  std::vector<std::vector<std::uint32_t>> global_tris(region_count);
  std::vector<SubdomainInput> out(region_count);
  for (std::size_t t = 0; t < sized.triangle_count(); ++t) {
    const auto s = sized.sides[t];
    const std::uint32_t* v = &sized.triangles[3 * t];
    if (s.below >= 0) {
      global_tris[s.below].insert(global_tris[s.below].end(), {v[0], v[1], v[2]});
      out[s.below].neighbour.push_back(s.above);
    }
    if (s.above >= 0) {
      global_tris[s.above].insert(global_tris[s.above].end(), {v[0], v[2], v[1]});
      out[s.above].neighbour.push_back(s.below);
    }
  }
  for (std::int32_t r = 0; r < region_count; ++r) {
    SubdomainInput& sub = out[r];
    sub.region = r;
    const auto& tris = global_tris[r];
    if (tris.empty()) throw MeshingError("region " + std::to_string(r) + " has no boundary");
    std::vector<std::uint32_t> ids(tris.begin(), tris.end());
    std::sort(ids.begin(), ids.end());
    ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
    sub.vertex_ids.assign(ids.begin(), ids.end());
    for (std::uint32_t id : ids) {
      sub.points.insert(sub.points.end(), sized.points.begin() + 3 * id,
                        sized.points.begin() + 3 * id + 3);
    }
    sub.triangles.reserve(tris.size());
    for (std::uint32_t g : tris) {
      sub.triangles.push_back(
          static_cast<std::uint32_t>(std::lower_bound(ids.begin(), ids.end(), g) - ids.begin()));
    }
    // Signed volume per shell (divergence theorem); negative shells enclose cavities.
    const auto component = triangle_components(sub.triangles);
    std::vector<double> volume(component.size(), 0.0);
    for (std::uint32_t t = 0; t < component.size(); ++t) {
      const Vec3 a = point(sub.points, sub.triangles[3 * t]);
      const Vec3 b = point(sub.points, sub.triangles[3 * t + 1]);
      const Vec3 c = point(sub.points, sub.triangles[3 * t + 2]);
      volume[component[t]] += dot(a, cross(b, c)) / 6.0;
    }
    for (std::uint32_t root = 0; root < component.size(); ++root) {
      if (component[root] != root) continue;
      sub.enclosed_volume += volume[root];
      if (volume[root] >= 0) continue;
      double hole[3];
      if (find_cavity_point(sub, component, root, hole)) {
        sub.holes.insert(sub.holes.end(), hole, hole + 3);
      } else {
        const Vec3 a = point(sub.points, sub.triangles[3 * root]);  // root is one of its faces
        throw MeshingError("region " + std::to_string(r) +
                           ": no point found inside its cavity near (" + std::to_string(a.x) +
                           ", " + std::to_string(a.y) + ", " + std::to_string(a.z) + ")");
      }
    }
  }
  return out;
}

}  // namespace seistet::subdomain
