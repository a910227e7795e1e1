// SPDX-License-Identifier: AGPL-3.0-or-later
// Sliding the sized curve vertices along their fine curves (detail::slide_curve_vertices).

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include "core/vec3.h"
#include "interfaces/surface_remesh_internal.h"

namespace seistet::interfaces::detail {
namespace {

/// Positions tried between a vertex's curve neighbours, evenly spread by length.
constexpr int kCandidates = 24;
/// A slide must raise the smallest angle around the vertex by this much (cosine), so that
/// rounding noise moves nothing.
constexpr double kLeastGain = 1e-3;
/// No slide may turn a sized triangle's normal further than this (degrees) from where it was:
/// along a curve the triangles beside it only lean within their surface.
constexpr double kMaxTurnDeg = 30;

/// Cosine of the smallest angle of triangle (a, b, c), the one opposite the shortest edge; 1
/// when degenerate.
double smallest_angle_cos(const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 ab = sub(b.data(), a.data()), bc = sub(c.data(), b.data()),
             ca = sub(a.data(), c.data());
  const double lab = dot(ab, ab), lbc = dot(bc, bc), lca = dot(ca, ca);
  // The angle opposite the shortest edge, between the two longer ones.
  Vec3 u, v;
  if (lab <= lbc && lab <= lca) {
    u = ca, v = bc;  // at c
  } else if (lbc <= lca) {
    u = ab, v = ca;  // at a
  } else {
    u = bc, v = ab;  // at b
  }
  const double denominator = std::sqrt(dot(u, u) * dot(v, v));
  if (!(denominator > 0)) return 1;
  return -dot(u, v) / denominator;
}

/// A fine curve as a polyline parametrised by length: the point at `s` in [0, total()], with
/// each coordinate that is equal at both ends of its fine edge kept exactly (a curve on a box
/// face or a block cut stays on it).
class Polyline {
 public:
  Polyline(const std::vector<double>& points, const std::vector<std::uint32_t>& chain)
      : points_(points), chain_(chain), along_(chain.size(), 0.0) {
    for (std::size_t i = 1; i < chain.size(); ++i) {
      along_[i] = along_[i - 1] + norm(sub(&points[3 * chain[i]], &points[3 * chain[i - 1]]));
    }
  }
  double total() const { return along_.back(); }
  double at_vertex(std::size_t i) const { return along_[i]; }
  Vec3 point(double s) const {
    const auto upper = std::upper_bound(along_.begin(), along_.end(), s);
    const std::size_t i = std::clamp<std::size_t>(static_cast<std::size_t>(upper - along_.begin()),
                                                  1, along_.size() - 1);
    const double length = along_[i] - along_[i - 1];
    const double f = length > 0 ? std::clamp((s - along_[i - 1]) / length, 0.0, 1.0) : 0.0;
    const double* p = &points_[3 * chain_[i - 1]];
    const double* q = &points_[3 * chain_[i]];
    Vec3 r;
    for (int k = 0; k < 3; ++k) r[k] = p[k] == q[k] ? p[k] : p[k] + f * (q[k] - p[k]);
    return r;
  }

 private:
  const std::vector<double>& points_;
  const std::vector<std::uint32_t>& chain_;
  std::vector<double> along_;
};

}  // namespace

std::size_t slide_curve_vertices(SurfaceComplex& sized, const SurfaceComplex& fine,
                                 const CurveNetwork& network, const std::vector<std::uint8_t>& keep,
                                 int sweeps, double max_deviation) {
  const std::vector<std::uint32_t> sized_id = sized_ids_of_kept_curve_vertices(network, keep);
  const auto kept = static_cast<std::uint32_t>(std::count_if(
      sized_id.begin(), sized_id.end(), [](std::uint32_t id) { return id != kNoFineVertex; }));
  // The sized triangles around each kept curve vertex (compressed rows).
  std::vector<std::uint32_t> first(kept + 1, 0), around;
  for (std::uint32_t corner : sized.triangles) {
    if (corner < kept) ++first[corner + 1];
  }
  for (std::uint32_t v = 0; v < kept; ++v) first[v + 1] += first[v];
  around.resize(first[kept]);
  {
    std::vector<std::uint32_t> fill(first.begin(), first.end() - 1);
    for (std::uint32_t t = 0; t < sized.triangle_count(); ++t) {
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t corner = sized.triangles[3 * t + k];
        if (corner < kept) around[fill[corner]++] = t;
      }
    }
  }
  // The corners of sized triangle t, with `moved` at `to`.
  auto corners = [&](std::uint32_t t, std::uint32_t moved, const Vec3& to) {
    std::array<Vec3, 3> p;
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t c = sized.triangles[3 * t + k];
      p[k] = c == moved ? to : at(sized.points, c);
    }
    return p;
  };
  auto normal_of = [&](std::uint32_t t, std::uint32_t moved, const Vec3& to) {
    const auto p = corners(t, moved, to);
    return cross(sub(p[1].data(), p[0].data()), sub(p[2].data(), p[0].data()));
  };
  auto worst_cos = [&](std::uint32_t v, const Vec3& to) {
    double worst = -1;
    for (std::uint32_t i = first[v]; i < first[v + 1]; ++i) {
      const auto p = corners(around[i], v, to);
      worst = std::max(worst, smallest_angle_cos(p[0], p[1], p[2]));
    }
    return worst;
  };
  // Each triangle's normal before any slide, see kMaxTurnDeg.
  std::vector<Vec3> normal_before(around.size());
  for (std::uint32_t v = 0; v < kept; ++v) {
    for (std::uint32_t i = first[v]; i < first[v + 1]; ++i) {
      normal_before[i] = normal_of(around[i], v, at(sized.points, v));
    }
  }
  const double cos_max_turn = std::cos(kMaxTurnDeg * M_PI / 180.0);
  auto keeps_orientation = [&](std::uint32_t v, const Vec3& to) {
    for (std::uint32_t i = first[v]; i < first[v + 1]; ++i) {
      const Vec3 n = normal_of(around[i], v, to);
      const double ln = norm(n), lb = norm(normal_before[i]);
      if (!(ln > 1e-12 * lb) || dot(n, normal_before[i]) < cos_max_turn * ln * lb) return false;
    }
    return true;
  };

  std::vector<std::uint8_t> moved(kept, 0);
  std::vector<Polyline> polylines;
  polylines.reserve(network.curves.size());
  for (const auto& chain : network.curves) polylines.emplace_back(fine.points, chain);
  // Per curve, its kept vertices' chain positions and where each one now is along it.
  std::vector<std::vector<std::size_t>> kept_index(network.curves.size());
  std::vector<std::vector<double>> position(network.curves.size());
  for (std::size_t c = 0; c < network.curves.size(); ++c) {
    const auto& chain = network.curves[c];
    for (std::size_t i = 0; i < chain.size(); ++i) {
      if (sized_id[chain[i]] == kNoFineVertex) continue;
      kept_index[c].push_back(i);
      position[c].push_back(polylines[c].at_vertex(i));
    }
  }
  for (int sweep = 0; sweep < sweeps; ++sweep) {
    bool any = false;
    for (std::size_t c = 0; c < network.curves.size(); ++c) {
      const auto& chain = network.curves[c];
      auto& pos = position[c];
      // The ends are corners (or where a closed curve starts): they stay.
      for (std::size_t j = 1; j + 1 < kept_index[c].size(); ++j) {
        const std::uint32_t v = sized_id[chain[kept_index[c][j]]];
        const double now = worst_cos(v, at(sized.points, v));
        const double lo = pos[j - 1], hi = pos[j + 1];
        double best_cos = now - kLeastGain, best_s = pos[j];
        Vec3 best_point{};
        bool found = false;
        const Vec3 left = at(sized.points, sized_id[chain[kept_index[c][j - 1]]]);
        const Vec3 right = at(sized.points, sized_id[chain[kept_index[c][j + 1]]]);
        // The chords to both neighbours stay within max_deviation of every fine curve vertex
        // they span: at a bend the vertex stays where it is.
        auto follows_curve = [&](double s, const Vec3& p) {
          if (!(max_deviation > 0)) return true;
          for (std::size_t i = kept_index[c][j - 1] + 1; i < kept_index[c][j + 1]; ++i) {
            const Vec3 q = at(fine.points, chain[i]);
            const double along = polylines[c].at_vertex(i);
            const double d2 = along < s ? squared_distance_to_segment(q, left, p)
                                        : squared_distance_to_segment(q, p, right);
            if (d2 > max_deviation * max_deviation) return false;
          }
          return true;
        };
        for (int k = 1; k < kCandidates; ++k) {
          const double s = lo + (hi - lo) * k / kCandidates;
          const Vec3 p = polylines[c].point(s);
          const double candidate = worst_cos(v, p);
          if (candidate < best_cos && keeps_orientation(v, p) && follows_curve(s, p)) {
            best_cos = candidate, best_s = s, best_point = p, found = true;
          }
        }
        if (!found) continue;
        for (int k = 0; k < 3; ++k) sized.points[3 * v + k] = best_point[k];
        pos[j] = best_s;
        moved[v] = 1;
        any = true;
      }
    }
    if (!any) break;
  }
  return static_cast<std::size_t>(std::count(moved.begin(), moved.end(), 1));
}

}  // namespace seistet::interfaces::detail
