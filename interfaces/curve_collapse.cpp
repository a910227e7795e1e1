// SPDX-License-Identifier: AGPL-3.0-or-later
// Collapsing kept curve vertices in the box faces into a curve neighbour
// (detail::collapse_curve_vertices).

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <iterator>
#include <limits>
#include <vector>

#include "core/vec3.h"
#include "interfaces/size_field.h"
#include "interfaces/surface_remesh_internal.h"

namespace seistet::interfaces::detail {
namespace {

/// A collapse must raise the smallest angle around the vertex by this much (cosine)...
constexpr double kLeastGain = 1e-3;
/// ...unless its edge is shorter than this times h: then the smallest angle may fall, but not
/// below the lower of its own and kKeptAngleDeg.
constexpr double kShortEdge = 0.5;
constexpr double kKeptAngleDeg = 25;
/// No collapse may turn a remaining triangle's normal further than this (degrees): the
/// triangles only lean within their surface.
constexpr double kMaxTurnDeg = 30;

class CurveCollapser {
 public:
  CurveCollapser(SurfaceComplex& sized, const SurfaceComplex& fine, const CurveNetwork& network,
                 std::vector<std::uint8_t>& keep, const std::vector<std::uint8_t>& forbidden,
                 const std::vector<float>& clearance, const SizeField& size,
                 const RemeshOptions& options)
      : sized_(sized),
        fine_(fine),
        network_(network),
        keep_(keep),
        forbidden_(forbidden),
        clearance_(clearance),
        size_(size),
        options_(options),
        sized_id_(sized_ids_of_kept_curve_vertices(network, keep)),
        box_(node_box(fine)),
        alive_(sized.triangle_count(), 1),
        replaced_by_(sized.triangle_count(), kNoFineVertex) {
    around_.resize(static_cast<std::size_t>(std::count_if(
        sized_id_.begin(), sized_id_.end(), [](std::uint32_t id) { return id != kNoFineVertex; })));
    for (std::uint32_t t = 0; t < sized.triangle_count(); ++t) {
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t c = sized.triangles[3 * t + k];
        if (c < around_.size()) around_[c].push_back(t);
      }
    }
  }

  CurveCollapses run() {
    for (const auto& chain : network_.curves) collapse_along(chain);
    return compact();
  }

 private:
  /// One pass along a curve: each interior kept vertex collapses into the neighbour that makes
  /// the better collapse, if any. A curve keeps at least one interior vertex, so that two curves
  /// with the same ends never become one edge.
  void collapse_along(const std::vector<std::uint32_t>& chain) {
    std::vector<std::size_t> kept;  // chain positions
    for (std::size_t i = 0; i < chain.size(); ++i) {
      if (sized_id_[chain[i]] != kNoFineVertex) kept.push_back(i);
    }
    for (std::size_t j = 1; j + 1 < kept.size() && kept.size() > 3;) {
      const std::uint32_t v = sized_id_[chain[kept[j]]];
      if (forbidden_[chain[kept[j]]] || !follows_curve(chain, kept[j - 1], kept[j + 1])) {
        ++j;
        continue;
      }
      const std::uint32_t left = sized_id_[chain[kept[j - 1]]];
      const std::uint32_t right = sized_id_[chain[kept[j + 1]]];
      const double room = deviation_room(chain[kept[j]]);
      const Outcome into_left = outcome(v, left, room), into_right = outcome(v, right, room);
      if (!into_left.wanted() && !into_right.wanted()) {
        ++j;
        continue;
      }
      const bool left_better =
          into_left.wanted() && (!into_right.wanted() || into_left.gain() >= into_right.gain());
      collapse(v, left_better ? left : right, chain[kept[j]]);
      kept.erase(kept.begin() + static_cast<std::ptrdiff_t>(j));
    }
  }

  /// The chord between two kept vertices of a curve stays within the deviation bound of every
  /// fine curve vertex it spans: max_deviation, or less where another surface is near, as in
  /// the patches (RemeshOptions::separation).
  bool follows_curve(const std::vector<std::uint32_t>& chain, std::size_t from,
                     std::size_t to) const {
    if (!(options_.max_deviation > 0)) return true;
    const Vec3 a = at(sized_.points, sized_id_[chain[from]]);
    const Vec3 b = at(sized_.points, sized_id_[chain[to]]);
    for (std::size_t i = from + 1; i < to; ++i) {
      const double room = deviation_room(chain[i]);
      if (squared_distance_to_segment(at(fine_.points, chain[i]), a, b) > room * room) {
        return false;
      }
    }
    return true;
  }

  /// How far the sized surface may pass from fine vertex f: max_deviation, or less where
  /// another surface is near (RemeshOptions::separation); infinite without a bound.
  double deviation_room(std::uint32_t f) const {
    const double bound = options_.max_deviation;
    if (!(bound > 0)) return std::numeric_limits<double>::infinity();
    if (clearance_.empty()) return bound;
    return std::min(
        bound, std::max(options_.separation_floor * bound, options_.separation * clearance_[f]));
  }

  /// The box face (2 axis + side) that both points lie in exactly, or kNoBoxFace.
  int shared_box_face(const Vec3& p, const Vec3& q) const {
    for (int axis = 0; axis < 3; ++axis) {
      for (int side = 0; side < 2; ++side) {
        const double plane = box_[3 * side + axis];
        if (p[axis] == plane && q[axis] == plane) return 2 * axis + side;
      }
    }
    return kNoBoxFace;
  }

  std::array<Vec3, 3> corners(std::uint32_t t, std::uint32_t from, std::uint32_t to) const {
    std::array<Vec3, 3> p;
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t c = sized_.triangles[3 * t + k];
      p[k] = at(sized_.points, c == from ? to : c);
    }
    return p;
  }

  bool has(std::uint32_t t, std::uint32_t v) const {
    const std::uint32_t* c = &sized_.triangles[3 * t];
    return c[0] == v || c[1] == v || c[2] == v;
  }

  /// The vertices joined to v by an edge, sorted.
  std::vector<std::uint32_t> neighbours(std::uint32_t v) const {
    std::vector<std::uint32_t> out;
    for (const std::uint32_t t : around_[v]) {
      if (!alive_[t]) continue;
      for (int k = 0; k < 3; ++k) {
        if (sized_.triangles[3 * t + k] != v) out.push_back(sized_.triangles[3 * t + k]);
      }
    }
    std::sort(out.begin(), out.end());
    out.erase(std::unique(out.begin(), out.end()), out.end());
    return out;
  }

  /// What collapsing v into u would do to the smallest angle of the triangles around v.
  struct Outcome {
    bool allowed = false;
    bool short_edge = false;  ///< the edge is below kShortEdge h
    bool planar = false;      ///< every triangle around v lies in a box face
    double before_cos = 1, after_cos = 1;
    double gain() const { return before_cos - after_cos; }
    /// Made where it raises the smallest angle, or, on an edge far too short for the size
    /// field (which then sets the time step), where the smallest angle stays at least the
    /// lower of its own and kKeptAngleDeg, or anyhow in the box faces, whose flips and
    /// smoothing come later (the angles that collapse leaves there are theirs to mend).
    bool wanted() const {
      if (!allowed) return false;
      if (gain() > kLeastGain) return true;
      return short_edge &&
             (planar || after_cos <= std::max(before_cos, std::cos(kKeptAngleDeg * M_PI / 180.0)));
    }
  };

  /// The Outcome of collapsing v into u; allowed only when both lie in one box face (the
  /// curve runs in it), their edge is shorter than collapse_below times h (the patches' own
  /// rule), the two share only the triangles on their edge (else the surface would pinch or a
  /// triangle double), no remaining triangle flips, flattens or turns more than kMaxTurnDeg,
  /// no new edge exceeds split_above times h, and each triangle off the box faces (the
  /// interface that meets the face at the curve) stays within half of `room` of the
  /// triangles off the box faces around v before (within the deviation bound of its surface).
  Outcome outcome(std::uint32_t v, std::uint32_t u, double room) const {
    Outcome out;
    const Vec3 pv = at(sized_.points, v), pu = at(sized_.points, u);
    if (shared_box_face(pv, pu) == kNoBoxFace) return out;
    // Only an edge the patches would have collapsed (shorter than collapse_below h).
    const Vec3 middle{0.5 * (pv[0] + pu[0]), 0.5 * (pv[1] + pu[1]), 0.5 * (pv[2] + pu[2])};
    const double length = norm(sub(pu.data(), pv.data()));
    const double h_here = size_.size_at(middle[0], middle[1], middle[2]);
    if (!(length < options_.collapse_below * h_here)) return out;
    out.short_edge = length < kShortEdge * h_here;
    std::vector<std::uint32_t> opposite;  // third vertices of the triangles on edge uv
    double before = -1, after = -1;
    const double cos_max_turn = std::cos(kMaxTurnDeg * M_PI / 180.0);
    std::vector<std::array<Vec3, 3>> off_box;  // the triangles off the box faces, before
    for (const std::uint32_t t : around_[v]) {
      if (alive_[t] && box_face_of(sized_, t, box_) == kNoBoxFace)
        off_box.push_back(corners(t, v, v));
    }
    const double fan_room2 = 0.25 * room * room;
    for (const std::uint32_t t : around_[v]) {
      if (!alive_[t]) continue;
      const auto old = corners(t, v, v);
      before = std::max(before, smallest_angle_cos(old[0].data(), old[1].data(), old[2].data()));
      if (has(t, u)) {
        for (int k = 0; k < 3; ++k) {
          const std::uint32_t c = sized_.triangles[3 * t + k];
          if (c != u && c != v) opposite.push_back(c);
        }
        continue;
      }
      const auto moved = corners(t, v, u);
      const Vec3 n0 = cross(sub(old[1].data(), old[0].data()), sub(old[2].data(), old[0].data()));
      const Vec3 n1 =
          cross(sub(moved[1].data(), moved[0].data()), sub(moved[2].data(), moved[0].data()));
      const double l0 = norm(n0), l1 = norm(n1);
      if (!(l1 > 1e-12 * l0) || dot(n0, n1) < cos_max_turn * l0 * l1) return out;
      if (box_face_of(sized_, t, box_) == kNoBoxFace &&
          !near_triangles(moved, off_box, fan_room2)) {
        return out;
      }
      after =
          std::max(after, smallest_angle_cos(moved[0].data(), moved[1].data(), moved[2].data()));
      for (int k = 0; k < 3; ++k) {
        const Vec3 a = moved[k], b = moved[(k + 1) % 3];
        const Vec3 mid{0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1]), 0.5 * (a[2] + b[2])};
        const double h = size_.size_at(mid[0], mid[1], mid[2]);
        if (norm(sub(b.data(), a.data())) > options_.split_above * h) return out;
      }
    }
    if (opposite.empty()) return out;  // not an edge of the surface
    std::sort(opposite.begin(), opposite.end());
    opposite.erase(std::unique(opposite.begin(), opposite.end()), opposite.end());
    const std::vector<std::uint32_t> of_v = neighbours(v), of_u = neighbours(u);
    std::vector<std::uint32_t> common;
    std::set_intersection(of_v.begin(), of_v.end(), of_u.begin(), of_u.end(),
                          std::back_inserter(common));
    if (common != opposite) return out;
    out.allowed = true;
    out.planar = off_box.empty();
    out.before_cos = before;
    out.after_cos = after;
    return out;
  }

  void collapse(std::uint32_t v, std::uint32_t u, std::uint32_t fine_v) {
    for (const std::uint32_t t : around_[v]) {
      if (!alive_[t]) continue;
      if (has(t, u)) {
        alive_[t] = 0;
        continue;
      }
      for (int k = 0; k < 3; ++k) {
        if (sized_.triangles[3 * t + k] == v) sized_.triangles[3 * t + k] = u;
      }
      replaced_by_[t] = fine_v;
      around_[u].push_back(t);
    }
    around_[v].clear();
    keep_[fine_v] = 0;
    collapsed_.push_back(fine_v);
  }

  /// Drops the removed triangles and vertices, keeping the order of the rest (kept curve
  /// vertices stay first, by fine index).
  CurveCollapses compact() {
    CurveCollapses out;
    out.collapsed = collapsed_;
    if (collapsed_.empty()) return out;
    std::vector<std::uint32_t> new_id(sized_.vertex_count(), kNoFineVertex);
    std::vector<std::uint8_t> removed(sized_.vertex_count(), 0);
    for (const std::uint32_t f : collapsed_) removed[sized_id_[f]] = 1;
    std::vector<double> points;
    points.reserve(sized_.points.size());
    std::uint32_t next = 0;
    for (std::uint32_t v = 0; v < sized_.vertex_count(); ++v) {
      if (removed[v]) continue;
      new_id[v] = next++;
      points.insert(points.end(), sized_.points.begin() + 3 * v, sized_.points.begin() + 3 * v + 3);
    }
    std::vector<std::uint32_t> triangles;
    std::vector<SidePair> sides;
    for (std::uint32_t t = 0; t < sized_.triangle_count(); ++t) {
      if (!alive_[t]) continue;
      if (replaced_by_[t] != kNoFineVertex) {
        out.changed.push_back(static_cast<std::uint32_t>(sides.size()));
        out.changed_by.push_back(replaced_by_[t]);
      }
      for (int k = 0; k < 3; ++k) triangles.push_back(new_id[sized_.triangles[3 * t + k]]);
      sides.push_back(sized_.sides[t]);
    }
    sized_.points = std::move(points);
    sized_.triangles = std::move(triangles);
    sized_.sides = std::move(sides);
    return out;
  }

  SurfaceComplex& sized_;
  const SurfaceComplex& fine_;
  const CurveNetwork& network_;
  std::vector<std::uint8_t>& keep_;
  const std::vector<std::uint8_t>& forbidden_;
  const std::vector<float>& clearance_;
  const SizeField& size_;
  const RemeshOptions& options_;
  std::vector<std::uint32_t> sized_id_;             ///< per fine vertex, at the start
  const std::array<double, 6> box_;                 ///< node_box of the fine complex
  std::vector<std::vector<std::uint32_t>> around_;  ///< triangles per kept curve vertex
  std::vector<std::uint8_t> alive_;                 ///< per triangle
  std::vector<std::uint32_t> replaced_by_;  ///< per triangle: the collapsed fine vertex, or none
  std::vector<std::uint32_t> collapsed_;    ///< fine ids, in collapse order
};

}  // namespace

CurveCollapses collapse_curve_vertices(SurfaceComplex& sized, const SurfaceComplex& fine,
                                       const CurveNetwork& network, std::vector<std::uint8_t>& keep,
                                       const std::vector<std::uint8_t>& forbidden,
                                       const std::vector<float>& clearance, const SizeField& size,
                                       const RemeshOptions& options) {
  return CurveCollapser(sized, fine, network, keep, forbidden, clearance, size, options).run();
}

}  // namespace seistet::interfaces::detail
