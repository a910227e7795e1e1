// SPDX-License-Identifier: AGPL-3.0-or-later
// Flips and smoothing of the sized triangles in the faces of the node box
// (detail::improve_box_faces).

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include "core/vec3.h"
#include "interfaces/surface_remesh_internal.h"

namespace seistet::interfaces::detail {
namespace {

/// A flip or a move must raise the smallest angle (cosine) by this much, so that rounding
/// noise changes nothing.
constexpr double kLeastGain = 1e-6;
/// No triangle may become thinner than this (twice its area over its longest edge squared).
constexpr double kLeastShape = 1e-6;
/// Below this smallest angle around a vertex, a move part of the way to its ring's centroid is
/// tried too (see smooth_pass); allowed everywhere, such moves changed every mesh and lowered
/// the smallest dihedral of four of the seven built-in models.
const double kPartialMoveBelowCos = std::cos(10.0 * M_PI / 180.0);
/// The full move, then the part moves, farthest first.
constexpr std::array<double, 3> kMoveFractions{1.0, 0.5, 0.25};

class BoxFaceImprover {
 public:
  BoxFaceImprover(SurfaceComplex& sized, const std::array<double, 6>& box)
      : sized_(sized), plane_(sized.triangle_count(), kNoBoxFace), around_(sized.vertex_count()) {
    for (std::uint32_t t = 0; t < sized.triangle_count(); ++t) {
      plane_[t] = box_face_of(sized, t, box);
      for (int k = 0; k < 3; ++k) around_[sized.triangles[3 * t + k]].push_back(t);
    }
  }

  std::vector<std::uint32_t> run(int sweeps) {
    for (int sweep = 0; sweep < sweeps; ++sweep) {
      const bool flipped = flip_pass(), moved = smooth_pass();
      if (!flipped && !moved) break;
    }
    std::vector<std::uint32_t> changed;
    for (std::uint32_t t = 0; t < changed_.size(); ++t) {
      if (changed_[t]) changed.push_back(t);
    }
    return changed;
  }

 private:
  /// The two in-plane coordinates of vertex v in box face `plane`.
  std::array<double, 2> in_plane(std::uint32_t v, int plane) const {
    const int axis = plane / 2;
    return {sized_.points[3 * v + (axis + 1) % 3], sized_.points[3 * v + (axis + 2) % 3]};
  }

  /// Twice the signed area of (a, b, c) in the plane, over the longest edge squared (0 when
  /// degenerate), and the cosine of the smallest angle.
  struct Shape {
    double thickness = 0, worst_cos = 1;
  };
  static Shape shape(const std::array<double, 2>& a, const std::array<double, 2>& b,
                     const std::array<double, 2>& c) {
    const double area2 = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
    const std::array<std::array<double, 2>, 3> p{a, b, c};
    Shape s;
    double longest = 0;
    s.worst_cos = -1;
    for (int k = 0; k < 3; ++k) {
      const auto& o = p[k];
      const auto& q = p[(k + 1) % 3];
      const auto& r = p[(k + 2) % 3];
      const double ux = q[0] - o[0], uy = q[1] - o[1], vx = r[0] - o[0], vy = r[1] - o[1];
      const double lu = ux * ux + uy * uy, lv = vx * vx + vy * vy;
      longest = std::max(longest, lu);
      if (!(lu > 0 && lv > 0)) return Shape{};
      s.worst_cos = std::max(s.worst_cos, (ux * vx + uy * vy) / std::sqrt(lu * lv));
    }
    s.thickness = area2 / longest;
    return s;
  }

  /// Shape of triangle t in its plane with vertex `moved` at `to` (in-plane coordinates).
  Shape shape_of(std::uint32_t t, std::uint32_t moved, const std::array<double, 2>& to) const {
    std::array<std::array<double, 2>, 3> p;
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t c = sized_.triangles[3 * t + k];
      p[k] = c == moved ? to : in_plane(c, plane_[t]);
    }
    return shape(p[0], p[1], p[2]);
  }

  /// Triangles of edge (a, b).
  std::vector<std::uint32_t> on_edge(std::uint32_t a, std::uint32_t b) const {
    std::vector<std::uint32_t> out;
    for (const std::uint32_t t : around_[a]) {
      const std::uint32_t* c = &sized_.triangles[3 * t];
      if (c[0] == b || c[1] == b || c[2] == b) out.push_back(t);
    }
    return out;
  }

  /// Whether edge (a, b) lies inside one patch of one box face: exactly two triangles, both in
  /// the same face and on the same side pair (so not on a feature curve).
  bool inner_face_edge(std::uint32_t a, std::uint32_t b, std::array<std::uint32_t, 2>& pair) const {
    const std::vector<std::uint32_t> t = on_edge(a, b);
    if (t.size() != 2 || plane_[t[0]] == kNoBoxFace || plane_[t[0]] != plane_[t[1]] ||
        !(sized_.sides[t[0]] == sized_.sides[t[1]])) {
      return false;
    }
    pair = {t[0], t[1]};
    return true;
  }

  /// Edge flips that raise the smallest angle of the two triangles, in edge order.
  bool flip_pass() {
    bool any = false;
    for (std::uint32_t t = 0; t < sized_.triangle_count(); ++t) {
      if (plane_[t] == kNoBoxFace) continue;
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t a = sized_.triangles[3 * t + k],
                            b = sized_.triangles[3 * t + (k + 1) % 3];
        if (a > b) continue;  // each edge once, from the triangle where it runs a -> b
        std::array<std::uint32_t, 2> pair;
        if (!inner_face_edge(a, b, pair)) continue;
        if (try_flip(a, b, t, pair[0] == t ? pair[1] : pair[0])) {
          any = true;
          break;  // t is another triangle now; its edges come with the next sweep
        }
      }
    }
    return any;
  }

  /// t1 = (a, b, c) and t2 = (b, a, d) become (c, a, d) and (d, b, c) when that raises the
  /// smallest angle, keeps both triangles the same way round and makes no edge twice.
  bool try_flip(std::uint32_t a, std::uint32_t b, std::uint32_t t1, std::uint32_t t2) {
    const auto third = [&](std::uint32_t t) {
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t v = sized_.triangles[3 * t + k];
        if (v != a && v != b) return v;
      }
      return a;
    };
    // Orient t1 as (a, b, c): its edge runs a -> b.
    const std::uint32_t* c1 = &sized_.triangles[3 * t1];
    const bool forward =
        (c1[0] == a && c1[1] == b) || (c1[1] == a && c1[2] == b) || (c1[2] == a && c1[0] == b);
    if (!forward) std::swap(a, b);
    const std::uint32_t c = third(t1), d = third(t2);
    if (c == d || !on_edge(c, d).empty()) return false;
    const int plane = plane_[t1];
    const auto pa = in_plane(a, plane), pb = in_plane(b, plane), pc = in_plane(c, plane),
               pd = in_plane(d, plane);
    const Shape old1 = shape(pa, pb, pc), old2 = shape(pb, pa, pd);
    const Shape new1 = shape(pc, pa, pd), new2 = shape(pd, pb, pc);
    const double sign = old1.thickness > 0 ? 1 : -1;
    if (!(sign * old2.thickness > 0) || !(sign * new1.thickness > kLeastShape) ||
        !(sign * new2.thickness > kLeastShape)) {
      return false;
    }
    if (!(std::max(new1.worst_cos, new2.worst_cos) <
          std::max(old1.worst_cos, old2.worst_cos) - kLeastGain)) {
      return false;
    }
    const std::array<std::uint32_t, 3> n1{c, a, d}, n2{d, b, c};
    std::copy(n1.begin(), n1.end(), sized_.triangles.begin() + 3 * t1);
    std::copy(n2.begin(), n2.end(), sized_.triangles.begin() + 3 * t2);
    // a loses t2, b loses t1, c gains t2, d gains t1.
    around_[a].erase(std::find(around_[a].begin(), around_[a].end(), t2));
    around_[b].erase(std::find(around_[b].begin(), around_[b].end(), t1));
    around_[c].push_back(t2);
    around_[d].push_back(t1);
    changed_mark(t1), changed_mark(t2);
    return true;
  }

  /// Each vertex inside one patch of one box face moves to its neighbours' centroid (in the
  /// plane) when that raises the smallest angle around it and turns no triangle over; where
  /// that angle is below 10 degrees, else a half or a quarter of the way there. (A vertex a
  /// metre from a box edge, with its ring's centroid beyond a neighbour's edge, could not move
  /// at all: random seed 4108 at 2 cells, a 0.78 degree triangle on the edge and a 1.85 degree
  /// tet on it.)
  bool smooth_pass() {
    bool any = false;
    for (std::uint32_t v = 0; v < sized_.vertex_count(); ++v) {
      if (around_[v].size() < 3 || !inner_face_vertex(v)) continue;
      const int plane = plane_[around_[v].front()];
      std::array<double, 2> centroid{0, 0};
      std::vector<std::uint32_t> ring;
      for (const std::uint32_t t : around_[v]) {
        for (int k = 0; k < 3; ++k) {
          const std::uint32_t w = sized_.triangles[3 * t + k];
          if (w != v) ring.push_back(w);
        }
      }
      std::sort(ring.begin(), ring.end());
      ring.erase(std::unique(ring.begin(), ring.end()), ring.end());
      for (const std::uint32_t w : ring) {
        const auto p = in_plane(w, plane);
        centroid[0] += p[0] / static_cast<double>(ring.size());
        centroid[1] += p[1] / static_cast<double>(ring.size());
      }
      const auto here = in_plane(v, plane);
      double worst_cos = -1;
      for (const std::uint32_t t : around_[v])
        worst_cos = std::max(worst_cos, shape_of(t, v, here).worst_cos);
      const std::size_t tries = worst_cos > kPartialMoveBelowCos ? kMoveFractions.size() : 1;
      for (std::size_t k = 0; k < tries; ++k) {
        const double fraction = kMoveFractions[k];
        const std::array<double, 2> to{here[0] + fraction * (centroid[0] - here[0]),
                                       here[1] + fraction * (centroid[1] - here[1])};
        if (!raises_smallest_angle(v, here, to)) continue;
        const int axis = plane / 2;
        sized_.points[3 * v + (axis + 1) % 3] = to[0];
        sized_.points[3 * v + (axis + 2) % 3] = to[1];
        for (const std::uint32_t t : around_[v]) changed_mark(t);
        any = true;
        break;
      }
    }
    return any;
  }

  /// Whether moving v from `here` to `to` (in-plane) raises the smallest angle of its triangles
  /// and turns none over or flattens it.
  bool raises_smallest_angle(std::uint32_t v, const std::array<double, 2>& here,
                             const std::array<double, 2>& to) const {
    double before = -1, after = -1;
    for (const std::uint32_t t : around_[v]) {
      const Shape now = shape_of(t, v, here), then = shape_of(t, v, to);
      const double sign = now.thickness > 0 ? 1 : -1;
      if (!(sign * then.thickness > kLeastShape)) return false;
      before = std::max(before, now.worst_cos);
      after = std::max(after, then.worst_cos);
    }
    return after < before - kLeastGain;
  }

  /// Every triangle around v in one box face on one side pair, and every edge from v inside it.
  bool inner_face_vertex(std::uint32_t v) const {
    const std::uint32_t first = around_[v].front();
    if (plane_[first] == kNoBoxFace) return false;
    for (const std::uint32_t t : around_[v]) {
      if (plane_[t] != plane_[first] || !(sized_.sides[t] == sized_.sides[first])) return false;
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t w = sized_.triangles[3 * t + k];
        std::array<std::uint32_t, 2> pair;
        if (w != v && !inner_face_edge(v, w, pair)) return false;
      }
    }
    return true;
  }

  void changed_mark(std::uint32_t t) {
    if (changed_.size() <= t) changed_.resize(sized_.triangle_count(), 0);
    changed_[t] = 1;
  }

  SurfaceComplex& sized_;
  std::vector<int> plane_;                          ///< per triangle
  std::vector<std::vector<std::uint32_t>> around_;  ///< triangles per vertex
  std::vector<std::uint8_t> changed_;               ///< per triangle
};

}  // namespace

std::vector<std::uint32_t> improve_box_faces(SurfaceComplex& sized,
                                             const std::array<double, 6>& box, int sweeps) {
  return BoxFaceImprover(sized, box).run(sweeps);
}

}  // namespace seistet::interfaces::detail
