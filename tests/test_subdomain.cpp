// SPDX-License-Identifier: AGPL-3.0-or-later
// Subdomain assembly from the sized complex and TetGen meshing of closed boundaries.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <map>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "core/errors.h"
#include "cube_lattice.h"
#include "interfaces/feature_curves.h"
#include "interfaces/surface_remesh.h"
#include "models/builtin_models.h"
#include "quality/quality.h"
#include "quality/time_step.h"
#include "subdomain/subdomain.h"
#include "subdomain/task.h"

namespace seistet::subdomain {
namespace {

constexpr double kPi = 3.14159265358979323846;
using Triple = std::array<std::uint32_t, 3>;

/// Closed surface of the cube [0, edge]^3 with every face cut into n x n squares, each split
/// into two triangles, normals outward.
SubdomainInput cube_surface(double edge, int n) {
  SubdomainInput in;
  std::map<std::array<int, 3>, std::uint32_t> id;
  const auto vertex = [&](const std::array<int, 3>& lattice) {
    const auto [it, added] = id.emplace(lattice, static_cast<std::uint32_t>(id.size()));
    if (added) {
      for (int k = 0; k < 3; ++k) in.points.push_back(edge * lattice[k] / n);
    }
    return it->second;
  };
  testing::for_each_cube_face_square(
      n, [&](int, int, const std::array<std::array<int, 3>, 4>& corners) {
        std::array<std::uint32_t, 4> q;
        for (int c = 0; c < 4; ++c) q[c] = vertex(corners[c]);
        in.triangles.insert(in.triangles.end(), {q[0], q[1], q[2], q[0], q[2], q[3]});
      });
  for (std::uint64_t v = 0; v < in.points.size() / 3; ++v) in.vertex_ids.push_back(v);
  in.enclosed_volume = edge * edge * edge;
  return in;
}

/// Size field of a constant-velocity grid covering [0, 100]^3 at 10 m: h = 2000 / (4 fmax).
interfaces::SizeField constant_size(double fmax) {
  Grid grid;
  grid.nx = grid.ny = grid.nz = 11;
  grid.dx = grid.dy = grid.dz = 10;
  grid.velocity.assign(grid.node_count(), 2000.0f);
  interfaces::SizeOptions options;
  options.fmax = fmax;
  options.epw = 4;
  return interfaces::SizeField(grid, options);
}

/// Boundary points followed by the interior points, 3 per vertex.
std::vector<double> all_points(const SubdomainInput& in, const SubdomainMesh& mesh) {
  std::vector<double> p = in.points;
  p.insert(p.end(), mesh.interior_points.begin(), mesh.interior_points.end());
  return p;
}

double signed_volume(const std::vector<double>& p, const std::uint32_t* t) {
  double u[3], v[3], w[3];
  for (int k = 0; k < 3; ++k) {
    u[k] = p[3 * t[1] + k] - p[3 * t[0] + k];
    v[k] = p[3 * t[2] + k] - p[3 * t[0] + k];
    w[k] = p[3 * t[3] + k] - p[3 * t[0] + k];
  }
  return (u[0] * (v[1] * w[2] - v[2] * w[1]) - u[1] * (v[0] * w[2] - v[2] * w[0]) +
          u[2] * (v[0] * w[1] - v[1] * w[0])) /
         6.0;
}

double total_abs_volume(const SubdomainInput& in, const SubdomainMesh& mesh) {
  const auto p = all_points(in, mesh);
  double volume = 0;
  for (std::size_t t = 0; t < mesh.tets.size(); t += 4) {
    volume += std::abs(signed_volume(p, &mesh.tets[t]));
  }
  return volume;
}

std::set<Triple> sorted_triangles(const std::vector<std::uint32_t>& triangles) {
  std::set<Triple> out;
  for (std::size_t t = 0; t < triangles.size(); t += 3) {
    Triple f{triangles[t], triangles[t + 1], triangles[t + 2]};
    std::sort(f.begin(), f.end());
    out.insert(f);
  }
  return out;
}

/// Faces used by exactly one tet, as sorted vertex triples.
std::set<Triple> hull_faces(const std::vector<std::uint32_t>& tets) {
  std::map<Triple, int> uses;
  for (std::size_t t = 0; t < tets.size(); t += 4) {
    for (int skip = 0; skip < 4; ++skip) {
      Triple f;
      int k = 0;
      for (int c = 0; c < 4; ++c) {
        if (c != skip) f[k++] = tets[t + c];
      }
      std::sort(f.begin(), f.end());
      ++uses[f];
    }
  }
  std::set<Triple> hull;
  for (const auto& [f, n] : uses) {
    if (n == 1) hull.insert(f);
  }
  return hull;
}

/// Mean edge length over all tet edges (each counted once per tet).
double mean_edge(const SubdomainInput& in, const SubdomainMesh& mesh) {
  const auto p = all_points(in, mesh);
  double sum = 0;
  std::size_t count = 0;
  for (std::size_t t = 0; t < mesh.tets.size(); t += 4) {
    for (int i = 0; i < 4; ++i) {
      for (int j = i + 1; j < 4; ++j) {
        double d2 = 0;
        for (int k = 0; k < 3; ++k) {
          const double d = p[3 * mesh.tets[t + i] + k] - p[3 * mesh.tets[t + j] + k];
          d2 += d * d;
        }
        sum += std::sqrt(d2);
        ++count;
      }
    }
  }
  return sum / count;
}

/// Solid angle of the shell (region `region`'s outward triangles of the complex) seen from q,
/// over 4 pi: 1 inside, 0 outside (Van Oosterom and Strackee).
double winding_number(const interfaces::SurfaceComplex& c, std::int32_t region, const double* q) {
  double total = 0;
  for (std::size_t t = 0; t < c.triangle_count(); ++t) {
    const interfaces::SidePair s = c.sides[t];
    if (s.below != region && s.above != region) continue;
    std::array<std::array<double, 3>, 3> r;
    std::array<double, 3> len;
    for (int k = 0; k < 3; ++k) {
      for (int j = 0; j < 3; ++j) r[k][j] = c.points[3 * c.triangles[3 * t + k] + j] - q[j];
      len[k] = std::sqrt(r[k][0] * r[k][0] + r[k][1] * r[k][1] + r[k][2] * r[k][2]);
    }
    const auto dot = [](const std::array<double, 3>& a, const std::array<double, 3>& b) {
      return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    };
    const double triple = r[0][0] * (r[1][1] * r[2][2] - r[1][2] * r[2][1]) -
                          r[0][1] * (r[1][0] * r[2][2] - r[1][2] * r[2][0]) +
                          r[0][2] * (r[1][0] * r[2][1] - r[1][1] * r[2][0]);
    const double denominator = len[0] * len[1] * len[2] + dot(r[0], r[1]) * len[2] +
                               dot(r[1], r[2]) * len[0] + dot(r[2], r[0]) * len[1];
    const double angle = 2 * std::atan2(triple, denominator);
    total += s.below == region ? angle : -angle;
  }
  return total / (4 * kPi);
}

// ---- a hand-built cube -----------------------------------------------------------------------

TEST(MeshSubdomain, CubeOfTwelveTrianglesIsFilledExactly) {
  const SubdomainInput in = cube_surface(100, 1);
  ASSERT_EQ(in.triangles.size(), 36u);
  const SubdomainMesh mesh = mesh_subdomain(in, lookup(constant_size(20)), VolumeOptions{});
  EXPECT_EQ(mesh.boundary_vertex_count, 8u);
  ASSERT_GE(mesh.tets.size(), 4 * 5u);  // a cube needs at least 5 tets
  EXPECT_NEAR(total_abs_volume(in, mesh), 1e6, 1e-9 * 1e6);
  // Non-degenerate, and all oriented alike.
  const auto p = all_points(in, mesh);
  int positive = 0, negative = 0;
  for (std::size_t t = 0; t < mesh.tets.size(); t += 4) {
    const double v = signed_volume(p, &mesh.tets[t]);
    positive += v > 1e-6 * 1e6;
    negative += v < -1e-6 * 1e6;
  }
  EXPECT_EQ(positive + negative, static_cast<int>(mesh.tets.size() / 4));
  EXPECT_TRUE(positive == 0 || negative == 0) << positive << " positive, " << negative;
  // -Y: the boundary is the input surface, untouched.
  EXPECT_EQ(hull_faces(mesh.tets), sorted_triangles(in.triangles));
  for (std::uint32_t v : mesh.tets) EXPECT_LT(v, 8u + mesh.interior_points.size() / 3);
}

TEST(MeshSubdomain, ItsTetsArePositiveAndAnInvertedOneIsFound) {
  const SubdomainInput in = cube_surface(100, 1);
  SubdomainMesh mesh = mesh_subdomain(in, lookup(constant_size(20)), VolumeOptions{});
  EXPECT_EQ(first_misoriented_tet(in, mesh), -1);
  ASSERT_GT(mesh.tets.size(), 4 * 3u);
  std::swap(mesh.tets[4 * 3 + 2], mesh.tets[4 * 3 + 3]);  // tet 3 turned inside out
  EXPECT_EQ(first_misoriented_tet(in, mesh), 3);
  mesh.tets[4 * 3 + 3] = mesh.tets[4 * 3 + 2];  // and made flat
  EXPECT_EQ(first_misoriented_tet(in, mesh), 3);
}

TEST(MeshSubdomain, RefinesToTheSizeFieldKeepingTheBoundary) {
  std::size_t previous_tets = 0;
  for (const double fmax : {10.0, 20.0, 40.0, 60.0}) {
    const double h = 2000 / (4 * fmax);
    const SubdomainInput in = cube_surface(100, static_cast<int>(std::lround(100 / h)));
    const SubdomainMesh mesh = mesh_subdomain(in, lookup(constant_size(fmax)), VolumeOptions{});
    const std::size_t tets = mesh.tets.size() / 4;
    EXPECT_GT(tets, previous_tets) << "fmax " << fmax;
    previous_tets = tets;
    EXPECT_EQ(mesh.boundary_vertex_count, in.points.size() / 3);
    EXPECT_NEAR(total_abs_volume(in, mesh), 1e6, 1e-9 * 1e6) << "fmax " << fmax;
    EXPECT_EQ(hull_faces(mesh.tets), sorted_triangles(in.triangles)) << "fmax " << fmax;
    if (fmax >= 20) {  // enough tets for the mean edge to follow h
      const double ratio = mean_edge(in, mesh) / h;
      EXPECT_GE(ratio, 0.7) << "fmax " << fmax;
      EXPECT_LE(ratio, 1.4) << "fmax " << fmax;
    }
  }
}

TEST(MeshSubdomain, IsDeterministic) {
  const SubdomainInput in = cube_surface(100, 4);
  const auto size = constant_size(20);
  const SubdomainMesh first = mesh_subdomain(in, lookup(size), VolumeOptions{});
  const SubdomainMesh second = mesh_subdomain(in, lookup(size), VolumeOptions{});
  EXPECT_EQ(first.interior_points, second.interior_points);
  EXPECT_EQ(first.tets, second.tets);
}

// ---- smoothing for the time step -------------------------------------------------------------

// The stable step of the lumped P1 operator on the mesh, constant velocity.
double stable_dt(const std::vector<double>& points, const std::vector<std::uint32_t>& tets) {
  std::vector<std::uint64_t> ids(points.size() / 3);
  for (std::size_t i = 0; i < ids.size(); ++i) ids[i] = i;
  quality::AcousticOperator op(ids, 0);
  for (std::size_t t = 0; t < tets.size(); t += 4) {
    op.add_tet({tets[t], tets[t + 1], tets[t + 2], tets[t + 3]},
               {&points[3 * tets[t]], &points[3 * tets[t + 1]], &points[3 * tets[t + 2]],
                &points[3 * tets[t + 3]]},
               2000);
  }
  return quality::stable_step(op).dt;
}

TEST(Smoothing, RemovesADroppedInBadVertexKeepingBoundaryAndOrientation) {
  const SubdomainInput in = cube_surface(100, 4);
  const SubdomainResult mesh =
      oriented_result(in, mesh_subdomain(in, lookup(constant_size(20)), VolumeOptions{}));
  const auto points = [&in](const SubdomainResult& r) {
    std::vector<double> p = in.points;
    p.insert(p.end(), r.interior_points.begin(), r.interior_points.end());
    return p;
  };
  const auto all_positive = [&](const SubdomainResult& r) {
    const auto p = points(r);
    for (std::size_t t = 0; t < r.tets.size(); t += 4)
      if (!(signed_volume(p, &r.tets[t]) > 0)) return false;
    return true;
  };
  const std::uint32_t nb = static_cast<std::uint32_t>(in.points.size() / 3);
  ASSERT_GT(mesh.interior_points.size(), 0u);
  ASSERT_TRUE(all_positive(mesh));
  const double good = stable_dt(points(mesh), mesh.tets);
  // Push interior vertex 0 towards the centroid of the opposite face of one of its tets, as far
  // as every tet stays positive: that tet becomes flat.
  SubdomainResult bad = mesh;
  std::size_t tet = 0;
  while (std::find(&bad.tets[4 * tet], &bad.tets[4 * tet + 4], nb) == &bad.tets[4 * tet + 4]) ++tet;
  const auto p0 = points(bad);
  std::array<double, 3> target{0, 0, 0};
  for (int c = 0; c < 4; ++c) {
    const std::uint32_t v = bad.tets[4 * tet + c];
    if (v == nb) continue;
    for (int k = 0; k < 3; ++k) target[k] += p0[3 * v + k] / 3;
  }
  const std::array<double, 3> start{bad.interior_points[0], bad.interior_points[1],
                                    bad.interior_points[2]};
  for (double f = 0.99; f > 0; f -= 0.01) {
    for (int k = 0; k < 3; ++k) bad.interior_points[k] = start[k] + f * (target[k] - start[k]);
    if (all_positive(bad)) break;
  }
  const double before = stable_dt(points(bad), bad.tets);
  ASSERT_LT(before, 0.5 * good);

  const std::vector<double> velocity(bad.tet_count(), 2000.0);
  SubdomainResult smoothed = bad;
  const std::size_t moves = smooth_for_time_step(in.points, smoothed.interior_points, smoothed.tets,
                                                 velocity, SmoothingOptions{});
  EXPECT_GT(moves, 0u);
  EXPECT_TRUE(all_positive(smoothed));
  double volume = 0;
  const auto p = points(smoothed);
  for (std::size_t t = 0; t < smoothed.tets.size(); t += 4)
    volume += signed_volume(p, &smoothed.tets[t]);
  EXPECT_NEAR(volume, 1e6, 1e-9 * 1e6);
  const double after = stable_dt(p, smoothed.tets);
  EXPECT_GT(after, 0.9 * good) << "before " << before << ", unperturbed " << good;
  // Deterministic: the same moves again.
  SubdomainResult again = bad;
  smooth_for_time_step(in.points, again.interior_points, again.tets, velocity, SmoothingOptions{});
  EXPECT_EQ(again.interior_points, smoothed.interior_points);
}

/// A pyramid whose base is the nearly flat tet (a, b, c, d), d raised `rise` above the plane of
/// a, b, c, and whose apex e stands high above it: tets abcd, abde, adce, all positively
/// oriented as TetGen orients its tets alike; its six hull triangles.
struct Pyramid {
  std::vector<double> points{0, 0, 0, 10, 0, 0, 0, 10, 0, 10, 10, 0, 5, 5, 60};
  std::vector<std::uint32_t> tets{0, 1, 2, 3, 0, 1, 3, 4, 0, 3, 2, 4};
  std::vector<std::uint32_t> hull{0, 2, 1, 1, 2, 3, 0, 1, 4, 1, 3, 4, 3, 2, 4, 2, 0, 4};
  explicit Pyramid(double rise, double apex = 60) {
    points[11] = rise;
    points[14] = apex;
  }
};

TEST(SliverRelief, OffersPointsAboveAFlatBoundaryTetInsideTheRegion) {
  const Pyramid pyramid(0.2);  // abcd: smallest dihedral angle about 1.6 degrees
  const std::vector<ReliefPoint> points =
      relief_points(pyramid.points, 5, pyramid.hull, pyramid.tets, ReliefOptions{});
  ASSERT_FALSE(points.empty());
  ASSERT_LE(points.size(), ReliefOptions{}.alternatives);
  // Above the middle of the base, in front of its hull face abc (the side below it is
  // outside), along abc's normal or that of abcd's largest face (tilted by under 2 degrees),
  // at the tried heights (0.3 or 0.5 of abcd's mean edge, 11.4 m, and 0.15 below 5 degrees);
  // the first is the one farthest from the hull.
  for (const ReliefPoint& point : points) {
    EXPECT_EQ(point.tet, 0u);
    EXPECT_NEAR(point.at[0], 5, 0.25);
    EXPECT_NEAR(point.at[1], 5, 0.25);
    EXPECT_GT(point.at[2], 0.1 * 11.4);
    EXPECT_LT(point.at[2], 0.55 * 11.4);
  }
  EXPECT_GT(points[0].at[2], 0.45 * 11.4);
}

TEST(SliverRelief, AThinRegionGetsItsPointLowerDown) {
  // The apex only 6 m up: at 0.3 and 0.5 of abcd's mean edge (3.4 and 5.7 m) a point is within
  // 0.2 of it (2.3 m) of the sloping sides, so only the thin height, 0.15 (1.7 m, with a
  // clearance of 0.1), has room; its tets are far better than the sliver (1.6 degrees, so
  // below the thin height's 5).
  const Pyramid thin(0.2, 6);
  ReliefOptions without_thin;
  without_thin.thin_below_deg = 1;
  EXPECT_TRUE(relief_points(thin.points, 5, thin.hull, thin.tets, without_thin).empty());
  const std::vector<ReliefPoint> points =
      relief_points(thin.points, 5, thin.hull, thin.tets, ReliefOptions{});
  ASSERT_EQ(points.size(), 1u);
  EXPECT_NEAR(points[0].at[2], 0.1 + 0.15 * 11.4, 0.3);

  SubdomainMesh mesh;
  mesh.boundary_vertex_count = 5;
  mesh.tets = thin.tets;
  const SizeLookup velocity = [](const double*) { return 2000.0; };
  ASSERT_EQ(relieve_slivers(thin.points, thin.hull, mesh, velocity, ReliefOptions{}), 1u);
  std::vector<double> p = thin.points;
  p.insert(p.end(), mesh.interior_points.begin(), mesh.interior_points.end());
  double smallest = 180;
  for (std::size_t t = 0; t < mesh.tets.size(); t += 4) {
    EXPECT_GT(signed_volume(p, &mesh.tets[t]), 0);
    smallest =
        std::min(smallest, quality::tet_shape({&p[3 * mesh.tets[t]], &p[3 * mesh.tets[t + 1]],
                                               &p[3 * mesh.tets[t + 2]], &p[3 * mesh.tets[t + 3]]})
                               .min_dihedral);
  }
  EXPECT_GT(smallest, 10.0);
  EXPECT_EQ(hull_faces(mesh.tets), sorted_triangles(thin.hull));
}

TEST(SliverRelief, NoPointForAGoodTetOrATetWithAnInteriorCorner) {
  const Pyramid steep(6);  // abcd is no sliver
  EXPECT_TRUE(relief_points(steep.points, 5, steep.hull, steep.tets, ReliefOptions{}).empty());
  // The same flat base with d counted as an interior vertex: TetGen moves interior vertices
  // itself, only tets of four boundary vertices are relieved.
  const Pyramid flat(0.2);
  ReliefOptions options;
  EXPECT_TRUE(relief_points(flat.points, 3, flat.hull, flat.tets, options).empty());
  options.below_deg = 1;  // below abcd's smallest angle
  EXPECT_TRUE(relief_points(flat.points, 5, flat.hull, flat.tets, options).empty());
}

TEST(SliverRelief, TheInsertedPointReplacesTheFlatTetKeepingTheVolume) {
  const Pyramid pyramid(0.2);
  SubdomainMesh mesh;
  mesh.boundary_vertex_count = 5;
  mesh.tets = pyramid.tets;
  const auto summary = [&pyramid](const SubdomainMesh& m) {
    std::vector<double> p = pyramid.points;
    p.insert(p.end(), m.interior_points.begin(), m.interior_points.end());
    double volume = 0, smallest = 180;
    for (std::size_t t = 0; t < m.tets.size(); t += 4) {
      volume += std::abs(signed_volume(p, &m.tets[t]));
      smallest =
          std::min(smallest, quality::tet_shape({&p[3 * m.tets[t]], &p[3 * m.tets[t + 1]],
                                                 &p[3 * m.tets[t + 2]], &p[3 * m.tets[t + 3]]})
                                 .min_dihedral);
    }
    return std::pair{volume, smallest};
  };
  const auto [volume, smallest] = summary(mesh);
  ASSERT_LT(smallest, 2.0);
  const SizeLookup velocity = [](const double*) { return 2000.0; };
  EXPECT_EQ(relieve_slivers(pyramid.points, pyramid.hull, mesh, velocity, ReliefOptions{}), 1u);
  ASSERT_EQ(mesh.interior_points.size(), 3u);
  // The point joined to the six hull triangles fills the pyramid once, with no flat tet.
  EXPECT_EQ(mesh.tets.size(), 4 * 6u);
  const auto [relieved_volume, relieved_smallest] = summary(mesh);
  EXPECT_NEAR(relieved_volume, volume, 1e-9 * volume);
  EXPECT_GT(relieved_smallest, 5.0);
  EXPECT_EQ(hull_faces(mesh.tets), sorted_triangles(pyramid.hull));
  std::vector<double> p = pyramid.points;
  p.insert(p.end(), mesh.interior_points.begin(), mesh.interior_points.end());
  for (std::size_t t = 0; t < mesh.tets.size(); t += 4)
    EXPECT_GT(signed_volume(p, &mesh.tets[t]), 0) << "tet " << t / 4 << " keeps the orientation";

  // The point goes in with no free stiffness share too: it gives d, whose flat tet made it
  // the stiffest vertex, a smaller K_ii / m_i, and itself none above that.
  SubdomainMesh strict;
  strict.boundary_vertex_count = 5;
  strict.tets = pyramid.tets;
  ReliefOptions no_share;
  no_share.free_stiffness_share = 0;
  EXPECT_EQ(relieve_slivers(pyramid.points, pyramid.hull, strict, velocity, no_share), 1u);
  EXPECT_EQ(strict.interior_points, mesh.interior_points);
}

// Smallest dihedral angle (degrees), volume and positivity of a subdomain mesh.
struct MeshFigures {
  double smallest = 180, volume = 0;
  bool positive = true;
};
MeshFigures figures(const std::vector<double>& boundary_points, const SubdomainMesh& m) {
  std::vector<double> p = boundary_points;
  p.insert(p.end(), m.interior_points.begin(), m.interior_points.end());
  MeshFigures f;
  for (std::size_t t = 0; t < m.tets.size(); t += 4) {
    const double v = signed_volume(p, &m.tets[t]);
    f.positive = f.positive && v > 0;
    f.volume += std::abs(v);
    f.smallest =
        std::min(f.smallest, quality::tet_shape({&p[3 * m.tets[t]], &p[3 * m.tets[t + 1]],
                                                 &p[3 * m.tets[t + 2]], &p[3 * m.tets[t + 3]]})
                                 .min_dihedral);
  }
  return f;
}

const SizeLookup kWater = [](const double*) { return 1500.0; };

TEST(Flips, RemovingTheInteriorEdgeOfTheFlatBaseLeavesTwoGoodTets) {
  // The pyramid's flat tet abcd has two hull faces; its interior edge ad has a ring of three
  // tets, whose removal (a 3-2 flip) splits the base along bc instead: two tall tets.
  const Pyramid pyramid(0.2);
  SubdomainMesh mesh;
  mesh.boundary_vertex_count = 5;
  mesh.tets = pyramid.tets;
  const MeshFigures before = figures(pyramid.points, mesh);
  ASSERT_LT(before.smallest, 2.0);
  EXPECT_EQ(improve_by_flips(pyramid.points, pyramid.hull, mesh.interior_points, mesh.tets, kWater,
                             FlipOptions{}),
            1u);
  EXPECT_EQ(mesh.tets.size(), 4 * 2u);
  const MeshFigures after = figures(pyramid.points, mesh);
  EXPECT_TRUE(after.positive);
  EXPECT_NEAR(after.volume, before.volume, 1e-9 * before.volume);
  EXPECT_GT(after.smallest, 5.0);
  EXPECT_EQ(hull_faces(mesh.tets), sorted_triangles(pyramid.hull));
}

TEST(Flips, NeverFlipABoundaryFace) {
  // The same pyramid with its base split along ad as hull faces too: edge ad is then on the
  // boundary and nothing may change.
  const Pyramid pyramid(0.2);
  std::vector<std::uint32_t> hull = pyramid.hull;
  hull.insert(hull.end(), {0, 1, 3, 0, 3, 2});
  SubdomainMesh mesh;
  mesh.boundary_vertex_count = 5;
  mesh.tets = pyramid.tets;
  EXPECT_EQ(improve_by_flips(pyramid.points, hull, mesh.interior_points, mesh.tets, kWater,
                             FlipOptions{}),
            0u);
  EXPECT_EQ(mesh.tets, pyramid.tets);
}

TEST(Flips, GiveAVertexCloseToItsOppositeFaceTetsWhoseFacesAreFarther) {
  // Vertex v = 0 stands 2 m above the equilateral triangle abc (edge 10 m), w 10 m below it:
  // v's only tet is squat, its K_vv / m_v (4 v^2 / 2^2 here) the largest of the bipyramid.
  // The 2-3 flip gives v three tets whose faces opposite it are farther; the angle phase is
  // off, so the step phase does it.
  const double r = 10 / std::sqrt(3.0);
  const std::vector<double> points{0, 0, 2, r, 0, 0, -r / 2, 5, 0, -r / 2, -5, 0, 0, 0, -10};
  SubdomainMesh mesh;
  mesh.boundary_vertex_count = 5;
  mesh.tets = {0, 1, 3, 2, 4, 1, 2, 3};
  const std::vector<std::uint32_t> hull{0, 1, 2, 0, 2, 3, 0, 3, 1, 4, 2, 1, 4, 3, 2, 4, 1, 3};
  const MeshFigures before = figures(points, mesh);
  ASSERT_TRUE(before.positive);
  const double dt_before = stable_dt(points, mesh.tets);
  FlipOptions options;
  options.below_deg = 0;
  EXPECT_EQ(improve_by_flips(points, hull, mesh.interior_points, mesh.tets, kWater, options), 1u);
  EXPECT_EQ(mesh.tets.size(), 4 * 3u);
  const MeshFigures after = figures(points, mesh);
  EXPECT_TRUE(after.positive);
  EXPECT_NEAR(after.volume, before.volume, 1e-9 * before.volume);
  EXPECT_GE(after.smallest, std::min(before.smallest, options.step_keeps_deg));
  EXPECT_EQ(hull_faces(mesh.tets), sorted_triangles(hull));
  EXPECT_GT(stable_dt(points, mesh.tets), 1.2 * dt_before);
  // Off: nothing changes.
  SubdomainMesh kept;
  kept.boundary_vertex_count = 5;
  kept.tets = {0, 1, 3, 2, 4, 1, 2, 3};
  options.step_share_visited = 0;
  EXPECT_EQ(improve_by_flips(points, hull, kept.interior_points, kept.tets, kWater, options), 0u);
}

TEST(Flips, RaiseTheSmallestAngleOfATetGenMeshKeepingItsBoundaryAndVolume) {
  // TetGen without its optimisation and with a loose radius-edge bound leaves slivers.
  const SubdomainInput in = cube_surface(100, 3);
  VolumeOptions loose;
  loose.optimisation_level = 0;
  loose.max_radius_edge = 2;
  loose.min_dihedral_deg = 0;
  SubdomainMesh mesh = mesh_subdomain(in, lookup(constant_size(25)), loose);
  const MeshFigures before = figures(in.points, mesh);
  ASSERT_LT(before.smallest, 10.0);
  SubdomainMesh flipped = mesh;
  FlipOptions options;
  options.below_deg = 30;
  EXPECT_GT(improve_by_flips(in.points, in.triangles, flipped.interior_points, flipped.tets, kWater,
                             options),
            0u);
  const MeshFigures after = figures(in.points, flipped);
  EXPECT_TRUE(after.positive);
  EXPECT_NEAR(after.volume, 1e6, 1e-9 * 1e6);
  EXPECT_GT(after.smallest, before.smallest + 1.0);
  EXPECT_EQ(hull_faces(flipped.tets), sorted_triangles(in.triangles));
  std::set<std::uint32_t> used(flipped.tets.begin(), flipped.tets.end());
  EXPECT_EQ(used.size(), in.points.size() / 3 + flipped.interior_points.size() / 3);
  // Deterministic.
  SubdomainMesh again = mesh;
  improve_by_flips(in.points, in.triangles, again.interior_points, again.tets, kWater, options);
  EXPECT_EQ(again.tets, flipped.tets);
}

// Self-intersecting input (a duplicated face, two overlapping cubes) is not given to
// mesh_subdomain here: TetGen 1.5.0 crashes in its own cleanup (tetgenmesh::freememory) after
// detecting it, before mesh_subdomain can turn the error into a MeshingError. The pipeline runs
// TetGen in child processes (IsolatedMeshers, tested below) and rejects such shells first
// (find_self_intersections).
TEST(MeshSubdomain, OpenOrDegenerateBoundaryThrowsMeshingErrorNamingTheRegion) {
  SubdomainInput open = cube_surface(100, 1);
  open.region = 7;
  open.triangles.resize(open.triangles.size() - 3);  // one triangle missing
  SubdomainInput degenerate = cube_surface(100, 1);
  degenerate.region = 7;
  degenerate.triangles[2] = degenerate.triangles[1];  // a triangle with a repeated vertex
  for (const SubdomainInput* in : {&open, &degenerate}) {
    try {
      mesh_subdomain(*in, lookup(constant_size(20)), VolumeOptions{});
      ADD_FAILURE() << "no MeshingError";
    } catch (const MeshingError& e) {
      EXPECT_NE(std::string(e.what()).find("region 7"), std::string::npos) << e.what();
    }
  }
}

// ---- the sphere model ------------------------------------------------------------------------

struct SphereComplex {
  SphereComplex()
      : grid(models::make_builtin_model("sphere")),
        seg(interfaces::segment(grid, interfaces::SegmentationOptions{})),
        size(grid, interfaces::SizeOptions{}) {
    const auto fine = interfaces::extract_fine_complex(grid, seg.label, {});
    sized = interfaces::remesh_complex(fine, interfaces::trace_feature_curves(fine), size, {});
  }
  Grid grid;
  interfaces::Segmentation seg;
  interfaces::SizeField size;
  interfaces::SurfaceComplex sized;
};

const SphereComplex& sphere() {
  static const SphereComplex complex;
  return complex;
}

TEST(AssembleSubdomains, SphereGivesABoxWithOneCavityAndABall) {
  const SphereComplex& s = sphere();
  ASSERT_EQ(s.seg.regions.size(), 2u);
  const std::int32_t box = s.seg.label[s.grid.index(0, 0, 0)];
  const std::int32_t ball = s.seg.label[s.grid.index(20, 20, 20)];
  ASSERT_NE(box, ball);
  const auto inputs = assemble_subdomains(s.sized, 2);
  ASSERT_EQ(inputs.size(), 2u);
  EXPECT_EQ(inputs[box].region, box);
  EXPECT_EQ(inputs[ball].region, ball);
  EXPECT_TRUE(inputs[ball].holes.empty());
  ASSERT_EQ(inputs[box].holes.size(), 3u);
  const double* hole = inputs[box].holes.data();
  const double r = std::sqrt((hole[0] - 500) * (hole[0] - 500) + (hole[1] - 500) * (hole[1] - 500) +
                             (hole[2] - 500) * (hole[2] - 500));
  EXPECT_LT(r, 300);
  EXPECT_NEAR(winding_number(s.sized, ball, hole), 1.0, 1e-9);  // inside the sized ball
  EXPECT_NEAR(inputs[box].enclosed_volume + inputs[ball].enclosed_volume, 1e9, 1e-9 * 1e9);
  for (const auto& in : inputs) {
    ASSERT_TRUE(std::is_sorted(in.vertex_ids.begin(), in.vertex_ids.end()));
    ASSERT_EQ(in.points.size(), 3 * in.vertex_ids.size());
    for (std::size_t i = 0; i < in.vertex_ids.size(); ++i) {
      for (int k = 0; k < 3; ++k) {
        ASSERT_EQ(in.points[3 * i + k], s.sized.points[3 * in.vertex_ids[i] + k]);
      }
    }
  }
}

TEST(AssembleSubdomains, SphereSubdomainsMeshToTheirEnclosedVolumes) {
  const SphereComplex& s = sphere();
  const auto inputs = assemble_subdomains(s.sized, 2);
  for (const auto& in : inputs) {
    const SubdomainMesh mesh = mesh_subdomain(in, lookup(s.size), VolumeOptions{});
    EXPECT_EQ(mesh.region, in.region);
    EXPECT_EQ(mesh.boundary_vertex_count, in.vertex_ids.size());
    EXPECT_NEAR(total_abs_volume(in, mesh), in.enclosed_volume, 1e-9 * in.enclosed_volume)
        << "region " << in.region;
    EXPECT_EQ(hull_faces(mesh.tets), sorted_triangles(in.triangles)) << "region " << in.region;
  }
}

/// Appends the box [lo, hi] to `c` as 12 triangles with outward normals, `inside` below them
/// and `outside` above.
void add_box(interfaces::SurfaceComplex& c, const std::array<double, 3>& lo,
             const std::array<double, 3>& hi, std::int32_t inside, std::int32_t outside) {
  const auto first = static_cast<std::uint32_t>(c.vertex_count());
  for (int k = 0; k < 8; ++k) {
    c.points.insert(c.points.end(),
                    {(k & 1) ? hi[0] : lo[0], (k & 2) ? hi[1] : lo[1], (k & 4) ? hi[2] : lo[2]});
  }
  // Corner k has x = bit 0, y = bit 1, z = bit 2; each face counter-clockwise from outside.
  constexpr std::uint32_t kFaces[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                                          {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& q : kFaces) {
    c.triangles.insert(c.triangles.end(), {first + q[0], first + q[1], first + q[2]});
    c.triangles.insert(c.triangles.end(), {first + q[0], first + q[2], first + q[3]});
    c.sides.insert(c.sides.end(), 2, interfaces::SidePair{inside, outside});
  }
}

// A cavity thinner than the step the hole point used to take beyond the cavity's largest face
// (0.05 of its inradius, 0.09 here): that point came out on the region's side again, and TetGen
// carved the region itself away ("TetGen dropped boundary vertices", random geology seed 1119).
TEST(AssembleSubdomains, AThinCavityGetsItsHolePointInsideIt) {
  interfaces::SurfaceComplex c;
  add_box(c, {0, 0, 0}, {10, 10, 10}, 0, interfaces::kBoxXMax);
  constexpr double kThickness = 0.01;
  add_box(c, {2, 2, 5}, {8, 8, 5 + kThickness}, 1, 0);
  const auto inputs = assemble_subdomains(c, 2);
  ASSERT_EQ(inputs[0].holes.size(), 3u);
  const double* hole = inputs[0].holes.data();
  EXPECT_GT(hole[2], 5);
  EXPECT_LT(hole[2], 5 + kThickness);
  EXPECT_TRUE(inputs[1].holes.empty());
  const auto size = constant_size(160);  // h = 3.1 m
  const SubdomainMesh mesh = mesh_subdomain(inputs[0], lookup(size), VolumeOptions{});
  EXPECT_EQ(mesh.boundary_vertex_count, 16u);
  EXPECT_NEAR(total_abs_volume(inputs[0], mesh), 1000 - 36 * kThickness, 1e-9);
}

// A small body whose shell is turned inside out looks like a cavity of its region (negative
// volume), but just beyond its face the region's winding number is -1: an error naming it, not
// a hole that would carve the body away.
TEST(AssembleSubdomains, AShellTurnedInsideOutIsAnError) {
  interfaces::SurfaceComplex c;
  add_box(c, {0, 0, 0}, {10, 10, 10}, 0, interfaces::kBoxXMax);
  add_box(c, {4, 4, 4}, {6, 6, 6}, 0, 1);  // region 1's body, oriented for region 0
  try {
    assemble_subdomains(c, 2);
    ADD_FAILURE() << "no MeshingError";
  } catch (const MeshingError& e) {
    EXPECT_NE(std::string(e.what()).find("region 1: a shell of it is turned inside out"),
              std::string::npos)
        << e.what();
  }
}

// ---- tasks --------------------------------------------------------------------------------------

/// The cube [0, 100]^3 (n x n squares per face) as a task: its bottom (z = 0, the top of the model
/// since z is depth) faces the box's z-min face, the other faces the x-max face; the model is a
/// constant 2000 m/s grid at 10 m, sized for 20 Hz (h = 25 m).
SubdomainTask cube_task(int n) {
  SubdomainTask task;
  task.id = 3;
  task.region = 5;
  task.input = cube_surface(100, n);
  for (std::size_t f = 0; f < task.input.triangles.size() / 3; ++f) {
    bool top = true;
    for (int k = 0; k < 3; ++k)
      top = top && task.input.points[3 * task.input.triangles[3 * f + k] + 2] == 0;
    task.input.neighbour.push_back(top ? interfaces::kBoxZMin : interfaces::kBoxXMax);
  }
  Grid grid;
  grid.nx = grid.ny = grid.nz = 11;
  grid.dx = grid.dy = grid.dz = 10;
  grid.velocity.assign(grid.node_count(), 2000.0f);
  const auto size = constant_size(20);
  task.window = interfaces::extract_window(grid, std::vector<std::int32_t>(grid.node_count(), 0), 0,
                                           2000, {0, 0, 0}, grid.extent(), 0, &size);
  return task;
}

TEST(SubdomainTask, TagsEveryHullFaceInPumlOrderAndSamplesTheWindow) {
  const SubdomainTask task = cube_task(4);
  const SubdomainResult r = run_task(task, VolumeOptions{});
  ASSERT_GT(r.tet_count(), 20u);
  EXPECT_EQ(r.id, 3u);
  EXPECT_EQ(r.region, 5);
  EXPECT_EQ(r.boundary_ids, task.input.vertex_ids);
  EXPECT_EQ(r.quality.tets, r.tet_count());
  EXPECT_NEAR(r.quality.volume, 1e6, 1e-6);
  const auto p =
      all_points(task.input, SubdomainMesh{5, r.boundary_ids.size(), r.interior_points, r.tets, 0});
  std::map<Triple, int> uses;
  for (std::size_t t = 0; t < r.tet_count(); ++t) {
    EXPECT_GT(signed_volume(p, &r.tets[4 * t]), 0) << "tet " << t;
    EXPECT_EQ(r.velocity[t], 2000.0f);
    EXPECT_EQ(r.target_size[t], 25.0f);
    for (int f = 0; f < 4; ++f) {
      Triple face;
      for (int k = 0; k < 3; ++k) face[k] = r.tets[4 * t + kPumlFaceVertices[f][k]];
      std::sort(face.begin(), face.end());
      ++uses[face];
    }
  }
  int free_surface = 0, absorbing = 0;
  for (std::size_t t = 0; t < r.tet_count(); ++t) {
    for (int f = 0; f < 4; ++f) {
      Triple face;
      double z = 0;
      for (int k = 0; k < 3; ++k) {
        face[k] = r.tets[4 * t + kPumlFaceVertices[f][k]];
        z = std::max(z, p[3 * face[k] + 2]);
      }
      std::sort(face.begin(), face.end());
      const int tag = (r.boundary[t] >> (8 * f)) & 0xff;
      if (uses[face] == 2) {
        EXPECT_EQ(tag, kInteriorFace) << "tet " << t << " face " << f;
      } else {
        EXPECT_EQ(tag, z == 0 ? kFreeSurface : kAbsorbing) << "tet " << t << " face " << f;
        free_surface += tag == kFreeSurface;
        absorbing += tag == kAbsorbing;
      }
    }
  }
  EXPECT_EQ(free_surface, 2 * 4 * 4);  // the z = 0 face's triangles
  EXPECT_EQ(absorbing, 5 * 2 * 4 * 4);
}

TEST(SubdomainTask, TasksAndResultsSurviveTheirByteEncoding) {
  const SubdomainTask task = cube_task(2);
  const SubdomainTask copy = decode_task(encode(task));
  EXPECT_EQ(copy.id, task.id);
  EXPECT_EQ(copy.region, task.region);
  EXPECT_EQ(copy.input.points, task.input.points);
  EXPECT_EQ(copy.input.triangles, task.input.triangles);
  EXPECT_EQ(copy.input.neighbour, task.input.neighbour);
  EXPECT_EQ(copy.window.size, task.window.size);
  EXPECT_EQ(copy.window.member, task.window.member);
  const SubdomainResult r = run_task(copy, VolumeOptions{});
  const SubdomainResult again = decode_result(encode(r));
  EXPECT_EQ(again.tets, r.tets);
  EXPECT_EQ(again.interior_points, r.interior_points);
  EXPECT_EQ(again.boundary, r.boundary);
  EXPECT_EQ(again.velocity, r.velocity);
  EXPECT_EQ(again.quality.size_ratio_histogram, r.quality.size_ratio_histogram);
  EXPECT_EQ(again.quality.tets_per_region, r.quality.tets_per_region);
  EXPECT_EQ(run_task(task, VolumeOptions{}).tets, r.tets);  // the copy meshes like the original
  std::vector<std::uint8_t> bytes = encode(task);
  bytes.resize(bytes.size() / 2);
  EXPECT_THROW(decode_task(bytes), std::runtime_error);
}

TEST(SubdomainTask, IsolatedRunsMatchAndATetGenCrashBecomesAMeshingError) {
  const SubdomainTask task = cube_task(3);
  const SubdomainResult here = run_task(task, VolumeOptions{});
  IsolatedMeshers meshers(VolumeOptions{});
  const SubdomainResult isolated = meshers.run(task);
  EXPECT_EQ(meshers.run(task).tets, here.tets);  // the same child again
  EXPECT_EQ(isolated.tets, here.tets);
  EXPECT_EQ(isolated.interior_points, here.interior_points);
  EXPECT_EQ(isolated.boundary, here.boundary);
  // A duplicated facet: TetGen 1.5.0 detects it and then crashes in its own cleanup, which in a
  // child process ends only the child.
  SubdomainTask broken = task;
  broken.input.triangles.insert(broken.input.triangles.end(), task.input.triangles.begin(),
                                task.input.triangles.begin() + 3);
  broken.input.neighbour.push_back(broken.input.neighbour.front());
  try {
    meshers.run(broken);
    ADD_FAILURE() << "no MeshingError";
  } catch (const MeshingError& e) {
    EXPECT_NE(std::string(e.what()).find("subdomain 3"), std::string::npos) << e.what();
  }
  EXPECT_EQ(meshers.run(task).tets, here.tets);  // a new child replaces the crashed one
}

TEST(SubdomainTask, AMissingMesherProgramIsAMeshingErrorNamingIt) {
  ::setenv("SEISTET_MESHER", "/nonexistent/seistet-mesher", 1);
  IsolatedMeshers meshers(VolumeOptions{});
  ::unsetenv("SEISTET_MESHER");
  try {
    meshers.run(cube_task(1));
    ADD_FAILURE() << "no MeshingError";
  } catch (const MeshingError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/seistet-mesher"), std::string::npos)
        << e.what();
  }
}

TEST(SubdomainTask, AChildOutlivesTheThreadThatStartedIt) {
  const SubdomainTask task = cube_task(2);
  IsolatedMeshers meshers(VolumeOptions{});
  std::vector<std::uint32_t> first;
  std::thread([&] { first = meshers.run(task).tets; }).join();
  EXPECT_EQ(meshers.run(task).tets, first);  // the idle child of the ended thread, reused
}

}  // namespace
}  // namespace seistet::subdomain
