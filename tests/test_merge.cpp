// SPDX-License-Identifier: AGPL-3.0-or-later
// Welding subdomain meshes by id, and the conformity checker.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <map>
#include <vector>

#include "core/errors.h"
#include "cube_lattice.h"
#include "merge/merge.h"
#include "subdomain/subdomain.h"

namespace seistet::merge {
namespace {

using subdomain::SubdomainInput;
using subdomain::SubdomainMesh;
using Triple = std::array<std::uint64_t, 3>;

/// Two unit cubes [0,1]^3 (region 0) and [1,2]x[0,1]^2 (region 1), each face cut into n x n
/// squares. Global boundary vertices are numbered once; the shared face's triangles are used by
/// both cubes, reversed in the second.
struct TwoCubes {
  static constexpr int n = 4;
  std::vector<double> points;                         // global boundary vertices
  std::vector<std::vector<std::uint64_t>> triangles;  // per cube, global ids, outward
  std::vector<Triple> shared;                         // the shared face, as cube 0 orients it
  std::vector<SubdomainInput> inputs;

  TwoCubes() : triangles(2) {
    std::map<std::array<int, 3>, std::uint64_t> id;
    const auto vertex = [&](const std::array<int, 3>& lattice) {
      const auto [it, added] = id.emplace(lattice, static_cast<std::uint64_t>(id.size()));
      if (added) {
        for (int k = 0; k < 3; ++k) points.push_back(static_cast<double>(lattice[k]) / n);
      }
      return it->second;
    };
    for (int cube = 0; cube < 2; ++cube) {
      testing::for_each_cube_face_square(
          n, [&](int axis, int side, std::array<std::array<int, 3>, 4> corners) {
            std::array<std::uint64_t, 4> q;
            for (int c = 0; c < 4; ++c) {
              corners[c][0] += cube * n;
              q[c] = vertex(corners[c]);
            }
            // Both splits use the diagonal q0-q2, so the shared face is split alike.
            triangles[cube].insert(triangles[cube].end(), {q[0], q[1], q[2], q[0], q[2], q[3]});
            if (cube == 0 && axis == 0 && side == 1) {
              shared.push_back({q[0], q[1], q[2]});
              shared.push_back({q[0], q[2], q[3]});
            }
          });
    }
    for (int cube = 0; cube < 2; ++cube) inputs.push_back(input(cube));
  }

  /// The subdomain of one cube, numbered like assemble_subdomains: ascending global ids.
  SubdomainInput input(int cube) const {
    SubdomainInput in;
    in.region = cube;
    std::vector<std::uint64_t> ids = triangles[cube];
    std::sort(ids.begin(), ids.end());
    ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
    in.vertex_ids = ids;
    for (std::uint64_t v : ids) {
      in.points.insert(in.points.end(), &points[3 * v], &points[3 * v + 3]);
    }
    for (std::uint64_t v : triangles[cube]) {
      in.triangles.push_back(
          static_cast<std::uint32_t>(std::lower_bound(ids.begin(), ids.end(), v) - ids.begin()));
    }
    in.enclosed_volume = 1;
    return in;
  }
};

/// h = 1000 / (1000 * 4) = 0.25 everywhere on [0,2]x[0,1]^2.
interfaces::SizeField quarter_size() {
  Grid grid;
  grid.nx = 21;
  grid.ny = grid.nz = 11;
  grid.dx = grid.dy = grid.dz = 0.1;
  grid.velocity.assign(grid.node_count(), 1000.0f);
  interfaces::SizeOptions options;
  options.fmax = 1000;
  options.epw = 4;
  return interfaces::SizeField(grid, options);
}

/// Both cubes meshed once and shared by the tests.
struct MeshedCubes {
  TwoCubes cubes;
  std::vector<SubdomainMesh> meshes;
  std::vector<subdomain::SubdomainResult> results;
  MeshedCubes() {
    const auto size = quarter_size();
    for (const auto& in : cubes.inputs) {
      meshes.push_back(subdomain::mesh_subdomain(in, subdomain::lookup(size), subdomain::VolumeOptions{}));
      results.push_back(oriented(in, meshes.back()));
    }
  }
  static subdomain::SubdomainResult oriented(const SubdomainInput& in, const SubdomainMesh& mesh) {
    subdomain::SubdomainResult r = subdomain::oriented_result(in, mesh);
    r.id = static_cast<std::uint32_t>(in.region);
    r.region = in.region;
    return r;
  }
};

const MeshedCubes& meshed_cubes() {
  static const MeshedCubes meshed;
  return meshed;
}

/// Number of tets of each region having the sorted face f.
std::map<std::int32_t, int> tets_with_face(const TetMesh& mesh, Triple f) {
  std::sort(f.begin(), f.end());
  std::map<std::int32_t, int> count;
  for (std::size_t t = 0; t < mesh.tet_count(); ++t) {
    const std::uint64_t* v = &mesh.tets[4 * t];
    int found = 0;
    for (std::uint64_t w : f) found += std::count(v, v + 4, w);
    if (found == 3) ++count[mesh.region[t]];
  }
  return count;
}

TEST(MergeSubdomains, TwoCubesWeldIntoOneConformingBox) {
  const MeshedCubes& m = meshed_cubes();
  const TetMesh mesh = merge_subdomains(m.cubes.points, m.results);
  const std::size_t interior =
      m.meshes[0].interior_points.size() / 3 + m.meshes[1].interior_points.size() / 3;
  ASSERT_GT(m.meshes[1].interior_points.size(), 0u);
  // 5 x 5 lattice points per face on the box [0,2]x[0,1]^2 and the shared face, counted once.
  const std::size_t boundary = 2 * 9 * 5 + 2 * 9 * 3 + 2 * 3 * 3 + 3 * 3;
  ASSERT_EQ(m.cubes.points.size() / 3, boundary);
  EXPECT_EQ(mesh.vertex_count(), boundary + interior);
  EXPECT_EQ(mesh.tet_count(), (m.meshes[0].tets.size() + m.meshes[1].tets.size()) / 4);
  ASSERT_EQ(mesh.region.size(), mesh.tet_count());

  const ConformityReport report = check_conformity(mesh);
  EXPECT_TRUE(report.ok()) << report.describe();
  EXPECT_NEAR(report.volume, 2.0, 1e-9 * 2);
  // Every input triangle is on the hull except the shared face's, used by both cubes.
  const std::size_t triangles = (m.cubes.triangles[0].size() + m.cubes.triangles[1].size()) / 3;
  EXPECT_EQ(report.hull_faces, triangles - 2 * m.cubes.shared.size());
  EXPECT_EQ(report.hull_faces, 10u * TwoCubes::n * TwoCubes::n * 2);
  for (const Triple& f : m.cubes.shared) {
    const auto count = tets_with_face(mesh, f);
    EXPECT_EQ(count, (std::map<std::int32_t, int>{{0, 1}, {1, 1}}));
  }
  // Each region's tets stay in its cube.
  for (std::size_t t = 0; t < mesh.tet_count(); ++t) {
    double x = 0;
    for (int k = 0; k < 4; ++k) x += mesh.coords[3 * mesh.tets[4 * t + k]] / 4;
    EXPECT_EQ(x < 1, mesh.region[t] == 0) << "tet " << t;
  }
}

TEST(MergeSubdomains, WeldsByIdNotByCoordinates) {
  const MeshedCubes& m = meshed_cubes();
  const TetMesh reference = merge_subdomains(m.cubes.points, m.results);

  // The subdomains' own copies of boundary coordinates play no part: global ones are used.
  std::vector<SubdomainInput> inputs = m.cubes.inputs;
  for (double& c : inputs[1].points) c += 1e-7;
  const TetMesh shifted_copies = merge_subdomains(
      m.cubes.points, {m.results[0], MeshedCubes::oriented(inputs[1], m.meshes[1])});
  EXPECT_EQ(shifted_copies.coords, reference.coords);
  EXPECT_EQ(shifted_copies.tets, reference.tets);

  // Moving an interior vertex of subdomain 1 moves exactly that vertex; topology is unchanged.
  std::vector<subdomain::SubdomainResult> results = m.results;
  results[1].interior_points[0] += 1e-6;
  const TetMesh moved = merge_subdomains(m.cubes.points, results);
  EXPECT_EQ(moved.tets, reference.tets);
  EXPECT_EQ(moved.region, reference.region);
  const std::size_t index =
      m.cubes.points.size() / 3 + m.meshes[0].interior_points.size() / 3;  // exclusive scan
  ASSERT_EQ(moved.coords.size(), reference.coords.size());
  for (std::size_t i = 0; i < moved.coords.size(); ++i) {
    if (i == 3 * index) {
      EXPECT_EQ(moved.coords[i], reference.coords[i] + 1e-6);
    } else {
      EXPECT_EQ(moved.coords[i], reference.coords[i]) << "coordinate " << i;
    }
  }
}

TEST(MergeSubdomains, RejectsMismatchedInputs) {
  const MeshedCubes& m = meshed_cubes();
  std::vector<SubdomainInput> inputs = m.cubes.inputs;
  inputs[0].vertex_ids.pop_back();  // boundary vertex count of subdomain 0 no longer agrees
  EXPECT_THROW(subdomain::oriented_result(inputs[0], m.meshes[0]), MeshingError);
  std::vector<subdomain::SubdomainResult> results = m.results;
  results[0].boundary_ids.back() = m.cubes.points.size();  // not a boundary vertex
  EXPECT_THROW(merge_subdomains(m.cubes.points, results), MeshingError);
  results = m.results;
  results[1].tets[0] = static_cast<std::uint32_t>(results[1].boundary_ids.size() + results[1].interior_count());
  EXPECT_THROW(merge_subdomains(m.cubes.points, results), MeshingError);
}

// ---- check_conformity on tiny meshes ---------------------------------------------------------

/// Two positively oriented unit corner tets sharing the face (0, 1, 2), one above z = 0 and one
/// below: valid, volume 1/3, 6 hull faces.
TetMesh two_tets() {
  TetMesh mesh;
  mesh.coords = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, -1};
  mesh.tets = {0, 1, 2, 3, 0, 2, 1, 4};
  mesh.region = {0, 0};
  return mesh;
}

TEST(CheckConformity, AcceptsAValidMesh) {
  const ConformityReport r = check_conformity(two_tets());
  EXPECT_TRUE(r.ok()) << r.describe();
  EXPECT_EQ(r.tets, 2u);
  EXPECT_EQ(r.hull_faces, 6u);
  EXPECT_NEAR(r.volume, 1.0 / 3, 1e-15);
}

TEST(CheckConformity, DetectsAnInvertedTet) {
  TetMesh mesh = two_tets();
  std::swap(mesh.tets[2], mesh.tets[3]);
  const ConformityReport r = check_conformity(mesh);
  EXPECT_FALSE(r.ok());
  EXPECT_EQ(r.non_positive_tets, 1u);
  EXPECT_EQ(r.overshared_faces + r.open_hull_edges + r.duplicate_vertices + r.unused_vertices, 0u);
  EXPECT_NEAR(r.volume, 0.0, 1e-15);
}

TEST(CheckConformity, DetectsAFlatTet) {
  TetMesh mesh = two_tets();
  mesh.coords[3 * 3 + 0] = 0.5;  // vertex 3 into the plane z = 0
  mesh.coords[3 * 3 + 2] = 0;
  const ConformityReport r = check_conformity(mesh);
  EXPECT_FALSE(r.ok());
  EXPECT_EQ(r.non_positive_tets, 1u);
}

TEST(CheckConformity, DetectsAFaceSharedByThreeTets) {
  TetMesh mesh = two_tets();
  mesh.coords.insert(mesh.coords.end(), {0.2, 0.2, 2});
  mesh.tets.insert(mesh.tets.end(), {0, 1, 2, 5});  // positive, on face (0, 1, 2) again
  mesh.region.push_back(0);
  const ConformityReport r = check_conformity(mesh);
  EXPECT_FALSE(r.ok());
  EXPECT_EQ(r.overshared_faces, 1u);
  EXPECT_EQ(r.non_positive_tets + r.duplicate_vertices + r.unused_vertices, 0u);
}

TEST(CheckConformity, DetectsADuplicateVertex) {
  TetMesh mesh = two_tets();
  // A second corner tet touching the first at (1, 0, 0) through its own vertex 5.
  mesh.coords.insert(mesh.coords.end(), {1, 0, 0, 2, 0, 0, 1, 1, 0, 1, 0, 1});
  mesh.tets.insert(mesh.tets.end(), {5, 6, 7, 8});
  mesh.region.push_back(1);
  const ConformityReport r = check_conformity(mesh);
  EXPECT_FALSE(r.ok());
  EXPECT_EQ(r.duplicate_vertices, 1u);
  EXPECT_EQ(r.non_positive_tets + r.overshared_faces + r.open_hull_edges + r.unused_vertices, 0u);
}

TEST(CheckConformity, DetectsAnUnusedVertex) {
  TetMesh mesh = two_tets();
  mesh.coords.insert(mesh.coords.end(), {5, 5, 5});
  const ConformityReport r = check_conformity(mesh);
  EXPECT_FALSE(r.ok());
  EXPECT_EQ(r.unused_vertices, 1u);
  EXPECT_EQ(r.non_positive_tets + r.overshared_faces + r.open_hull_edges + r.duplicate_vertices,
            0u);
}

TEST(CheckConformity, DetectsAHullThatIsNotAManifold) {
  // Two tets sharing only the edge (0, 1): four hull faces meet there.
  TetMesh mesh;
  mesh.coords = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, -1, 0, 0, 0, -1};
  mesh.tets = {0, 1, 2, 3, 0, 1, 4, 5};
  mesh.region = {0, 0};
  const ConformityReport r = check_conformity(mesh);
  EXPECT_FALSE(r.ok());
  EXPECT_EQ(r.open_hull_edges, 1u);
  EXPECT_EQ(r.hull_faces, 8u);
  EXPECT_EQ(r.non_positive_tets + r.overshared_faces + r.duplicate_vertices + r.unused_vertices,
            0u);
}

}  // namespace
}  // namespace seistet::merge
