// SPDX-License-Identifier: AGPL-3.0-or-later
// Smoothing of the sized interface vertices inside their patches, on the sized surface
// (detail::smooth_interface_vertices).

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "core/vec3.h"
#include "interfaces/surface_remesh_internal.h"

namespace seistet::interfaces::detail {
namespace {

/// A move must raise the smallest angle around the vertex by this much (cosine).
constexpr double kLeastGain = 1e-3;
/// No move may turn a triangle's normal further than this (degrees) from where it was.
constexpr double kMaxTurnDeg = 20;
/// Vertices whose triangles all have angles above this (degrees) stay.
constexpr double kGoodAngleDeg = 25;

class InterfaceSmoother {
 public:
  InterfaceSmoother(SurfaceComplex& sized, const std::array<double, 6>& box, double room,
                    const std::vector<std::uint8_t>& frozen)
      : sized_(sized), room2_(room * room), around_(sized.vertex_count()) {
    for (std::uint32_t t = 0; t < sized.triangle_count(); ++t) {
      for (int k = 0; k < 3; ++k) around_[sized.triangles[3 * t + k]].push_back(t);
    }
    // Edges by their triangles: an edge with two triangles on one side pair is inside a patch.
    std::vector<std::array<std::uint32_t, 3>> edges;  // (low, high, triangle)
    for (std::uint32_t t = 0; t < sized.triangle_count(); ++t) {
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t a = sized.triangles[3 * t + k],
                            b = sized.triangles[3 * t + (k + 1) % 3];
        edges.push_back({std::min(a, b), std::max(a, b), t});
      }
    }
    std::sort(edges.begin(), edges.end());
    movable_.assign(sized.vertex_count(), 1);
    for (std::uint32_t v = 0; v < sized.vertex_count() && v < frozen.size(); ++v)
      movable_[v] = !frozen[v];
    for (std::size_t i = 0; i < edges.size();) {
      std::size_t j = i;
      while (j < edges.size() && edges[j][0] == edges[i][0] && edges[j][1] == edges[i][1]) ++j;
      const bool inner = j - i == 2 && sized.sides[edges[i][2]] == sized.sides[edges[i + 1][2]];
      if (!inner) movable_[edges[i][0]] = movable_[edges[i][1]] = 0;
      i = j;
    }
    // A vertex with a coordinate on the box stays: the box faces have their own pass.
    for (std::uint32_t v = 0; v < sized.vertex_count(); ++v) {
      for (int axis = 0; axis < 3; ++axis) {
        const double x = sized.points[3 * v + axis];
        if (x == box[axis] || x == box[axis + 3]) movable_[v] = 0;
      }
    }
  }

  std::vector<std::uint32_t> run(int sweeps) {
    const double good_cos = std::cos(kGoodAngleDeg * M_PI / 180.0);
    for (int sweep = 0; sweep < sweeps; ++sweep) {
      bool any = false;
      for (std::uint32_t v = 0; v < sized_.vertex_count(); ++v) {
        if (!movable_[v] || around_[v].size() < 3) continue;
        if (worst_cos(v, at(sized_.points, v)) <= good_cos) continue;
        any = try_move(v) || any;
      }
      if (!any) break;
    }
    std::vector<std::uint32_t> changed;
    for (std::uint32_t t = 0; t < changed_.size(); ++t) {
      if (changed_[t]) changed.push_back(t);
    }
    return changed;
  }

 private:
  std::array<Vec3, 3> corners(std::uint32_t t, std::uint32_t moved, const Vec3& to) const {
    std::array<Vec3, 3> p;
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t c = sized_.triangles[3 * t + k];
      p[k] = c == moved ? to : at(sized_.points, c);
    }
    return p;
  }

  double worst_cos(std::uint32_t v, const Vec3& to) const {
    double worst = -1;
    for (const std::uint32_t t : around_[v]) {
      const auto p = corners(t, v, to);
      worst = std::max(worst, smallest_angle_cos(p[0].data(), p[1].data(), p[2].data()));
    }
    return worst;
  }

  /// The cosine of the narrowest fold (fold_cos) between a triangle around v and the triangle
  /// of the same patch across one of its edges, with v at `to`.
  double tightest_fold_cos(std::uint32_t v, const Vec3& to) const {
    const auto position = [&](std::uint32_t x) { return x == v ? to : at(sized_.points, x); };
    double tightest = -1;
    for (const std::uint32_t t : around_[v]) {
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t a = sized_.triangles[3 * t + k];
        const std::uint32_t b = sized_.triangles[3 * t + (k + 1) % 3];
        const std::uint32_t c = sized_.triangles[3 * t + (k + 2) % 3];
        for (const std::uint32_t u : around_[a]) {
          if (u == t || !(sized_.sides[u] == sized_.sides[t])) continue;
          std::uint32_t d = kNoFineVertex;  // u's apex across (a, b), if u holds b
          bool holds_b = false;
          for (int j = 0; j < 3; ++j) {
            const std::uint32_t x = sized_.triangles[3 * u + j];
            if (x == b) {
              holds_b = true;
            } else if (x != a) {
              d = x;
            }
          }
          if (!holds_b || d == kNoFineVertex) continue;
          const Vec3 pa = position(a), pb = position(b), pc = position(c), pd = position(d);
          tightest = std::max(tightest, fold_cos(pa.data(), pb.data(), pc.data(), pd.data()));
        }
      }
    }
    return tightest;
  }

  /// v to its neighbours' centroid, brought back onto its triangles as they are (the nearest
  /// point of them), then halfway and a quarter of the way there from where it is; the first
  /// that raises the smallest angle around it, turns no triangle by over kMaxTurnDeg, and
  /// keeps every moved triangle's centroid and side midpoints within the room of the triangles
  /// before, and narrows no fold below kMinFoldDeg.
  bool try_move(std::uint32_t v) {
    const Vec3 here = at(sized_.points, v);
    std::vector<std::array<Vec3, 3>> star;
    Vec3 centroid{0, 0, 0};
    double weight = 0;
    for (const std::uint32_t t : around_[v]) {
      star.push_back(corners(t, v, here));
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t w = sized_.triangles[3 * t + k];
        if (w == v) continue;
        for (int j = 0; j < 3; ++j) centroid[j] += sized_.points[3 * w + j];
        weight += 1;
      }
    }
    for (double& c : centroid) c /= weight;  // each neighbour is in two triangles: their mean
    Vec3 target = here;
    double nearest2 = std::numeric_limits<double>::infinity();
    for (const auto& s : star) {
      const Vec3 q = nearest_point_on_triangle(centroid, s[0], s[1], s[2]);
      const Vec3 d = sub(q.data(), centroid.data());
      if (dot(d, d) < nearest2) nearest2 = dot(d, d), target = q;
    }
    const double before = worst_cos(v, here);
    const double fold_before = tightest_fold_cos(v, here);
    const double cos_max_turn = std::cos(kMaxTurnDeg * M_PI / 180.0);
    const double cos_min_fold = std::cos(kMinFoldDeg * M_PI / 180.0);
    for (const double f : {1.0, 0.5, 0.25}) {
      const Vec3 to{here[0] + f * (target[0] - here[0]), here[1] + f * (target[1] - here[1]),
                    here[2] + f * (target[2] - here[2])};
      if (!(worst_cos(v, to) < before - kLeastGain)) continue;
      bool fits = true;
      for (std::size_t i = 0; i < around_[v].size() && fits; ++i) {
        const auto moved = corners(around_[v][i], v, to);
        const Vec3 n0 = cross(sub(star[i][1].data(), star[i][0].data()),
                              sub(star[i][2].data(), star[i][0].data()));
        const Vec3 n1 =
            cross(sub(moved[1].data(), moved[0].data()), sub(moved[2].data(), moved[0].data()));
        const double l0 = norm(n0), l1 = norm(n1);
        fits = l1 > 1e-12 * l0 && dot(n0, n1) >= cos_max_turn * l0 * l1 &&
               near_triangles(moved, star, room2_);
      }
      if (!fits) continue;
      const double fold = tightest_fold_cos(v, to);
      if (fold > cos_min_fold && fold > fold_before) continue;  // see kMinFoldDeg
      for (int j = 0; j < 3; ++j) sized_.points[3 * v + j] = to[j];
      for (const std::uint32_t t : around_[v]) mark_changed(t);
      return true;
    }
    return false;
  }

  void mark_changed(std::uint32_t t) {
    if (changed_.size() <= t) changed_.resize(sized_.triangle_count(), 0);
    changed_[t] = 1;
  }

  SurfaceComplex& sized_;
  const double room2_;
  std::vector<std::vector<std::uint32_t>> around_;  ///< triangles per vertex
  std::vector<std::uint8_t> movable_;               ///< per vertex: inside one interface patch
  std::vector<std::uint8_t> changed_;               ///< per triangle
};

}  // namespace

std::vector<std::uint32_t> smooth_interface_vertices(SurfaceComplex& sized,
                                                     const std::array<double, 6>& box, double room,
                                                     int sweeps,
                                                     const std::vector<std::uint8_t>& frozen) {
  return InterfaceSmoother(sized, box, room, frozen).run(sweeps);
}

}  // namespace seistet::interfaces::detail
