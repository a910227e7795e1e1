// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// Small 3-vector helpers for geometry on plain coordinate arrays (x, y, z).

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

namespace seistet {

using Vec3 = std::array<double, 3>;

/// a - b for points given as 3 doubles each.
inline Vec3 sub(const double* a, const double* b) {
  return {a[0] - b[0], a[1] - b[1], a[2] - b[2]};
}
inline Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
inline double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
inline double norm(const Vec3& a) { return std::sqrt(dot(a, a)); }

/// The cosine of the smallest angle of triangle (a, b, c), the one opposite its shortest side
/// (law of cosines on the squared sides); 1 when degenerate.
inline double smallest_angle_cos(const double* a, const double* b, const double* c) {
  const Vec3 ab = sub(b, a), bc = sub(c, b), ca = sub(a, c);
  const double lab = dot(ab, ab), lbc = dot(bc, bc), lca = dot(ca, ca);
  double opposite = lab, s1 = lbc, s2 = lca;
  if (lbc < opposite) opposite = lbc, s1 = lab, s2 = lca;
  if (lca < opposite) opposite = lca, s1 = lab, s2 = lbc;
  const double denom = 2 * std::sqrt(s1 * s2);
  if (!(denom > 0)) return 1;
  return std::clamp((s1 + s2 - opposite) / denom, -1.0, 1.0);
}

/// The cosine of the fold at edge pq between triangles (p, q, r) and (p, q, s): of the angle
/// between the two half-planes, on the side where it is at most 180 degrees, the room a region
/// has there. 1 when either triangle is degenerate (a closed fold).
inline double fold_cos(const double* p, const double* q, const double* r, const double* s) {
  const Vec3 edge = sub(q, p), u = sub(r, p), w = sub(s, p);
  const double e2 = dot(edge, edge);
  if (!(e2 > 0)) return 1;
  const double fu = dot(u, edge) / e2, fw = dot(w, edge) / e2;
  const Vec3 up{u[0] - fu * edge[0], u[1] - fu * edge[1], u[2] - fu * edge[2]};
  const Vec3 wp{w[0] - fw * edge[0], w[1] - fw * edge[1], w[2] - fw * edge[2]};
  const double lu = dot(up, up), lw = dot(wp, wp);
  if (!(lu > 0 && lw > 0)) return 1;
  return std::clamp(dot(up, wp) / std::sqrt(lu * lw), -1.0, 1.0);
}

/// Squared distance from p to the segment ab.
inline double squared_distance_to_segment(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 ab = sub(b.data(), a.data()), ap = sub(p.data(), a.data());
  const double length2 = dot(ab, ab);
  const double f = length2 > 0 ? std::clamp(dot(ap, ab) / length2, 0.0, 1.0) : 0.0;
  const Vec3 d{ap[0] - f * ab[0], ap[1] - f * ab[1], ap[2] - f * ab[2]};
  return dot(d, d);
}

/// The point of triangle abc nearest p: its projection onto the plane where that falls inside
/// the triangle, else the nearest point of its sides (degenerate triangles by their sides).
inline Vec3 nearest_point_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 n = cross(sub(b.data(), a.data()), sub(c.data(), a.data()));
  const double n2 = dot(n, n);
  if (n2 > 0) {
    const double h = dot(sub(p.data(), a.data()), n) / n2;
    const Vec3 q{p[0] - h * n[0], p[1] - h * n[1], p[2] - h * n[2]};
    const Vec3 corners[3] = {a, b, c};
    bool inside = true;
    for (int k = 0; k < 3 && inside; ++k) {
      const Vec3& from = corners[k];
      const Vec3& to = corners[(k + 1) % 3];
      inside = dot(cross(sub(to.data(), from.data()), sub(q.data(), from.data())), n) >= 0;
    }
    if (inside) return q;
  }
  Vec3 best = a;
  double best2 = std::numeric_limits<double>::infinity();
  const Vec3 sides[3][2] = {{a, b}, {b, c}, {c, a}};
  for (const auto& [from, to] : sides) {
    const Vec3 d = sub(to.data(), from.data()), f = sub(p.data(), from.data());
    const double length2 = dot(d, d);
    const double s = length2 > 0 ? std::clamp(dot(f, d) / length2, 0.0, 1.0) : 0.0;
    const Vec3 q{from[0] + s * d[0], from[1] + s * d[1], from[2] + s * d[2]};
    const Vec3 e = sub(p.data(), q.data());
    if (dot(e, e) < best2) best2 = dot(e, e), best = q;
  }
  return best;
}

/// Squared distance from p to the triangle abc.
inline double squared_distance_to_triangle(const Vec3& p, const Vec3& a, const Vec3& b,
                                           const Vec3& c) {
  const Vec3 e = sub(p.data(), nearest_point_on_triangle(p, a, b, c).data());
  return dot(e, e);
}

}  // namespace seistet
