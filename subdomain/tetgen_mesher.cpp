// SPDX-License-Identifier: AGPL-3.0-or-later
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <tetgen.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <string>
#include <vector>

#include "core/errors.h"
#include "subdomain/subdomain.h"

namespace seistet::subdomain {
namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;

/// TetGen's sizing callback takes no user pointer, so the sizing of the call in progress on this
/// thread is reached through this thread-local pointer (set and cleared by SizingScope).
struct Sizing {
  const SizeLookup* size;
  double volume_factor;
};
thread_local const Sizing* active_sizing = nullptr;

/// TetGen 1.5 keeps process-wide state (static pivot tables rebuilt by every mesher, the
/// predicates' error bounds): two concurrent calls gave different meshes for the same input
/// (seen with `mesh builtin:topo --threads 2 --check`). Calls are serialised; parallel volume
/// meshing runs TetGen in child processes (IsolatedMeshers).
std::mutex tetgen_mutex;

class SizingScope {
 public:
  explicit SizingScope(const Sizing* s) { active_sizing = s; }
  ~SizingScope() { active_sizing = nullptr; }
  SizingScope(const SizingScope&) = delete;
  SizingScope& operator=(const SizingScope&) = delete;
};

/// Volume of the regular tet with edge h.
double regular_volume(double h) { return h * h * h / (6.0 * std::sqrt(2.0)); }

bool tet_too_big(REAL* a, REAL* b, REAL* c, REAL* d, REAL* /*edge_lengths*/, REAL /*volume*/) {
  const double centroid[3] = {(a[0] + b[0] + c[0] + d[0]) / 4, (a[1] + b[1] + c[1] + d[1]) / 4,
                              (a[2] + b[2] + c[2] + d[2]) / 4};
  const double h = (*active_sizing->size)(centroid);
  double u[3], v[3], w[3];
  for (int k = 0; k < 3; ++k) {
    u[k] = b[k] - a[k];
    v[k] = c[k] - a[k];
    w[k] = d[k] - a[k];
  }
  const double volume = std::abs(u[0] * (v[1] * w[2] - v[2] * w[1]) -
                                 u[1] * (v[0] * w[2] - v[2] * w[0]) +
                                 u[2] * (v[0] * w[1] - v[1] * w[0])) / 6.0;
  return volume > active_sizing->volume_factor * regular_volume(h);
}

std::string describe_tetgen_error(int code) {
  switch (code) {
    case 1: return "out of memory";
    case 2: return "internal error";
    case 3: return "the boundary surface intersects itself";
    case 4: return "a very small input feature size";
    case 5: return "two very close input facets";
    case 10: return "invalid input";
    default: return "error code " + std::to_string(code);
  }
}

/// The closest pair of the points (3 per point) and their distance: what TetGen merges when it
/// drops a vertex (points closer than its tolerance are one to it). Sweeps the points sorted by
/// x, so it is fast on surfaces.
struct ClosestPair {
  std::size_t a = 0, b = 0;
  double distance = INFINITY;
};
ClosestPair closest_pair(const std::vector<double>& points) {
  const std::size_t n = points.size() / 3;
  std::vector<std::size_t> order(n);
  for (std::size_t i = 0; i < n; ++i) order[i] = i;
  std::sort(order.begin(), order.end(),
            [&](std::size_t i, std::size_t j) { return points[3 * i] < points[3 * j]; });
  ClosestPair best;
  for (std::size_t i = 0; i < n; ++i) {
    const double* p = &points[3 * order[i]];
    for (std::size_t j = i + 1; j < n && points[3 * order[j]] - p[0] < best.distance; ++j) {
      const double* q = &points[3 * order[j]];
      const double d = std::hypot(q[0] - p[0], q[1] - p[1], q[2] - p[2]);
      if (d < best.distance) best = {order[i], order[j], d};
    }
  }
  return best;
}

/// One TetGen run (see mesh_subdomain), its boundary checked but not its tets.
SubdomainMesh run_tetgen(const SubdomainInput& input, const SizeLookup& size,
                         const VolumeOptions& options, const std::string& name) {
  const std::size_t nb = input.points.size() / 3;

  tetgenio in, out;
  in.firstnumber = 0;
  in.numberofpoints = static_cast<int>(nb);
  in.pointlist = new REAL[input.points.size()];
  std::copy(input.points.begin(), input.points.end(), in.pointlist);
  const std::size_t nf = input.triangles.size() / 3;
  in.numberoffacets = static_cast<int>(nf);
  in.facetlist = new tetgenio::facet[nf];
  for (std::size_t f = 0; f < nf; ++f) {
    tetgenio::facet& facet = in.facetlist[f];
    tetgenio::init(&facet);
    facet.numberofpolygons = 1;
    facet.polygonlist = new tetgenio::polygon[1];
    tetgenio::init(&facet.polygonlist[0]);
    facet.polygonlist[0].numberofvertices = 3;
    facet.polygonlist[0].vertexlist = new int[3];
    for (int k = 0; k < 3; ++k) {
      facet.polygonlist[0].vertexlist[k] = static_cast<int>(input.triangles[3 * f + k]);
    }
  }
  in.numberofholes = static_cast<int>(input.holes.size() / 3);
  if (in.numberofholes > 0) {
    in.holelist = new REAL[input.holes.size()];
    std::copy(input.holes.begin(), input.holes.end(), in.holelist);
  }
  const Sizing sizing{&size, options.volume_factor};
  in.tetunsuitable = tet_too_big;

  // p: PLC; Y: no Steiner points on the boundary; q: quality; O: optimisation level with all
  // operations (flips, smoothing, vertex insertion/deletion); o/: largest dihedral angle the
  // optimisation tolerates; Q: quiet.
  char switches[128];
  std::snprintf(switches, sizeof switches, "pYq%g/%gO%d/7o/%gQ", options.max_radius_edge,
                options.min_dihedral_deg, options.optimisation_level, options.max_dihedral_deg);
  try {
    std::lock_guard<std::mutex> serial(tetgen_mutex);
    const SizingScope scope(&sizing);
    tetrahedralize(switches, &in, &out);
  } catch (int code) {
    throw MeshingError("TetGen failed on the " + name + " (" + std::to_string(nb) + " boundary vertices, " +
                       std::to_string(nf) + " faces): " + describe_tetgen_error(code));
  }

  // -Y keeps the input points first, in input order; anything else would break the welding.
  if (out.numberofpoints < in.numberofpoints) {
    const ClosestPair pair = closest_pair(input.points);
    char where[160];
    std::snprintf(where, sizeof where,
                  " (the closest are %zu and %zu, %.3g m apart at %.6g, %.6g, %.6g)", pair.a,
                  pair.b, pair.distance, input.points[3 * pair.a], input.points[3 * pair.a + 1],
                  input.points[3 * pair.a + 2]);
    throw MeshingError("TetGen dropped " + std::to_string(in.numberofpoints - out.numberofpoints) +
                       " boundary vertices of the " + name + where);
  }
  for (std::size_t i = 0; i < input.points.size(); ++i) {
    if (out.pointlist[i] != input.points[i]) {
      throw MeshingError("TetGen moved or reordered boundary vertex " + std::to_string(i / 3) +
                         " of the " + name);
    }
  }
  if (out.numberofcorners != 4) throw MeshingError("TetGen returned non-linear tets");

  SubdomainMesh mesh;
  mesh.region = input.region;
  mesh.boundary_vertex_count = nb;
  mesh.interior_points.assign(out.pointlist + 3 * nb, out.pointlist + 3 * out.numberofpoints);
  mesh.tets.resize(4 * static_cast<std::size_t>(out.numberoftetrahedra));
  for (std::size_t i = 0; i < mesh.tets.size(); ++i) {
    mesh.tets[i] = static_cast<std::uint32_t>(out.tetrahedronlist[i]);
  }
  return mesh;
}

}  // namespace

std::int64_t first_misoriented_tet(const SubdomainInput& input, const SubdomainMesh& mesh) {
  const std::size_t nb = input.points.size() / 3;
  const auto point = [&](std::uint32_t v) {
    const double* p = v < nb ? &input.points[3 * v] : &mesh.interior_points[3 * (v - nb)];
    return Kernel::Point_3(p[0], p[1], p[2]);
  };
  for (std::size_t t = 0; t + 3 < mesh.tets.size(); t += 4) {
    const std::uint32_t* v = &mesh.tets[t];
    if (CGAL::orientation(point(v[0]), point(v[1]), point(v[2]), point(v[3])) != CGAL::POSITIVE)
      return static_cast<std::int64_t>(t / 4);
  }
  return -1;
}

SubdomainMesh mesh_subdomain(const SubdomainInput& input, const SizeLookup& size,
                             const VolumeOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  const std::string name = "subdomain of region " + std::to_string(input.region);
  // TetGen 1.5.0 returns positive tets, but its refinement can fold a mesh: on 300 random
  // models at 2 grid spacings per element, seed 1050 had 2 inverted tets in 2.39 M, beside a
  // point it had inserted 6e15 m away (the circumcentre of a nearly flat tet). Looser quality
  // bounds insert other points; the bounds of each attempt are fixed, so the mesh is still
  // deterministic.
  constexpr int kAttempts = 3;
  VolumeOptions bounds = options;
  for (int attempt = 1;; ++attempt) {
    SubdomainMesh mesh = run_tetgen(input, size, bounds, name);
    const std::int64_t bad = first_misoriented_tet(input, mesh);
    if (bad < 0) {
      mesh.seconds =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      return mesh;
    }
    if (attempt == kAttempts) {
      const std::uint32_t corner = mesh.tets[4 * static_cast<std::size_t>(bad)];
      const double* p = corner < input.points.size() / 3
                            ? &input.points[3 * corner]
                            : &mesh.interior_points[3 * (corner - input.points.size() / 3)];
      char where[96];
      std::snprintf(where, sizeof where, " (a tet at %.6g, %.6g, %.6g)", p[0], p[1], p[2]);
      throw MeshingError("TetGen folded the mesh of the " + name + where + " in " +
                         std::to_string(kAttempts) + " attempts with looser quality bounds");
    }
    bounds.max_radius_edge += 0.1;
    bounds.min_dihedral_deg = std::max(0.0, bounds.min_dihedral_deg - 2);
  }
}

}  // namespace seistet::subdomain
