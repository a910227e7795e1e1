// SPDX-License-Identifier: AGPL-3.0-or-later
// The remeshing of one patch: the PatchRemesher kernel (edge splits, collapses, flips, spring
// relaxation, curve coarsening), the store of its snapshots and remesh_patch, which runs it on a
// PatchTask. Split from surface_remesh.cpp, it is the one file that needs CGAL's Surface_mesh and
// AABB tree; the snapshots stay here because they hold that mesh type.
#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/boost/graph/Euler_operations.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <initializer_list>
#include <iterator>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <numeric>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/errors.h"
#include "core/vec3.h"
#include "interfaces/surface_remesh.h"
#include "interfaces/surface_remesh_geometry.h"
#include "interfaces/surface_remesh_internal.h"

namespace seistet::interfaces {
namespace detail {

double min_angle_cos(const Point& a, const Point& b, const Point& c) {
  const double pa[3] = {a.x(), a.y(), a.z()}, pb[3] = {b.x(), b.y(), b.z()},
               pc[3] = {c.x(), c.y(), c.z()};
  return smallest_angle_cos(pa, pb, pc);
}

}  // namespace detail

namespace {

using detail::curves_by_vertex;
using detail::Kernel;
using detail::kNoFineVertex;
using detail::min_angle_cos;
using detail::Point;
using detail::Vector;
using Triangle = Kernel::Triangle_3;
using Mesh = CGAL::Surface_mesh<Point>;
using VertexIndex = Mesh::Vertex_index;
using HalfedgeIndex = Mesh::Halfedge_index;
using EdgeIndex = Mesh::Edge_index;
using FaceIndex = Mesh::Face_index;
using TriangleList = std::vector<Triangle>;
using Primitive = CGAL::AABB_triangle_primitive<Kernel, TriangleList::const_iterator>;
using AabbTree = CGAL::AABB_tree<CGAL::AABB_traits<Kernel, Primitive>>;

/// Collapses and moves that would leave a triangle with a smaller angle (12 deg) are refused.
const double kMinCollapseAngleCos = std::cos(12.0 * M_PI / 180.0);
/// A split may not leave a triangle on a constrained edge with a smaller angle (6 deg): no flip
/// can remove it. (At 12 deg, as for collapses, the built-in seed model at 8 Hz came out with a
/// size ratio p99 of 1.210 instead of 1.207, and 300 random models gained nothing more.)
const double kMinCapAngleCos = std::cos(6.0 * M_PI / 180.0);
/// Valence flips may not make a triangle's smallest angle drop below 20 deg.
const double kMinValenceFlipAngleCos = std::cos(20.0 * M_PI / 180.0);
/// remove_caps: a triangle with a smaller angle (3 deg) is a cap.
const double kCapAngleCos = std::cos(3.0 * M_PI / 180.0);
/// See kMinFoldDeg.
const double kMinFoldCos = std::cos(detail::kMinFoldDeg * M_PI / 180.0);

/// Splitting that does not end (a folded or degenerate place of a patch): the patch falls back
/// to its fine triangles.
struct SplitRunaway : MeshingError {
  using MeshingError::MeshingError;
};

/// The target size h: from the whole size field or from a window of it (the same values).
struct SizeSampler {
  const SizeField* field = nullptr;
  const ModelWindow* window = nullptr;

  double at(const Point& p) const {
    const double xyz[3] = {p.x(), p.y(), p.z()};
    if (window) return window->size_at(xyz);
    double h;
    field->size_at(xyz, 1, &h);
    return h;
  }
};

/// What a patch's remesher reads (read-only), in the task's local vertex numbering.
struct SharedInput {
  const SurfaceComplex& fine;
  const CurveNetwork& network;
  SizeSampler size;
  const RemeshOptions& options;
  const std::vector<std::uint8_t>& keep;
  const std::vector<std::uint8_t>& frozen;  ///< per vertex, see PatchTask::frozen
  const std::vector<float>& clearance;      ///< per vertex or empty, see PatchTask::clearance
  /// (vertex, curve index) for every curve vertex, sorted: corners are on several curves.
  const std::vector<std::pair<std::uint32_t, std::uint32_t>>& vertex_curves;
  std::array<double, 3> box_extent;                               ///< the domain box is [0, extent]
  const std::vector<std::vector<std::uint32_t>>& sibling_curves;  ///< see PatchTask
};

Vector unit(const Vector& v) {
  const double l = std::sqrt(v.squared_length());
  return l > 0 ? v / l : v;
}

/// A point of the fine patch near a sized vertex and the local fine triangle it lies on: the
/// start of that vertex's closest-point queries (tighter than the AABB tree's kd-tree hint,
/// and no kd-tree to build or search).
struct Anchor {
  Point point;
  std::uint32_t triangle = 0;
};

class PatchRemesher {
 public:
  /// From the fine patch, or, when `snapshot` is given, from the mesh a run of this patch had
  /// after its rounds before the curves (see run()).
  PatchRemesher(const SharedInput& in, SidePair sides,
                const std::vector<std::uint32_t>& patch_triangles, const Mesh* snapshot)
      : in_(in),
        own_plane_(box_plane_of(sides)),
        fine_id_(mesh_.add_property_map<VertexIndex, std::uint32_t>("v:fine", kNoFineVertex).first),
        fixed_(mesh_.add_property_map<VertexIndex, bool>("v:fixed", false).first),
        anchor_(mesh_.add_property_map<VertexIndex, Anchor>("v:anchor", Anchor{}).first),
        frozen_(mesh_.add_property_map<VertexIndex, bool>("v:frozen", false).first),
        from_snapshot_(snapshot != nullptr) {
    if (snapshot) {
      // A full copy: the removed elements and free lists too, so that iteration and every later
      // insertion go exactly as in the run the snapshot was taken from.
      mesh_ = *snapshot;
      fine_id_ = mesh_.property_map<VertexIndex, std::uint32_t>("v:fine").first;
      fixed_ = mesh_.property_map<VertexIndex, bool>("v:fixed").first;
      anchor_ = mesh_.property_map<VertexIndex, Anchor>("v:anchor").first;
      frozen_ = mesh_.property_map<VertexIndex, bool>("v:frozen").first;
    } else {
      build_mesh(patch_triangles);
    }
    build_fine_surface(patch_triangles);
    cos_max_turn_ = std::cos(in.options.max_normal_turn_deg * M_PI / 180.0);
    vertex_siblings_.resize(in.fine.vertex_count());
    for (std::uint32_t s = 0; s < in.sibling_curves.size(); ++s) {
      for (std::uint32_t c : in.sibling_curves[s]) {
        for (std::uint32_t v : in.network.curves[c]) {
          auto& list = vertex_siblings_[v];
          if (list.empty() || list.back() != s) list.push_back(s);
        }
      }
    }
  }

  /// Remeshes the patch. When some curve vertex cannot be removed the result lists it and holds
  /// no triangles. `keep_snapshot` receives the mesh after the rounds before the curves, which
  /// do not depend on which curve vertices are kept (not when starting from a snapshot).
  PatchResult run(std::shared_ptr<const Mesh>* keep_snapshot) {
    PatchResult result;
    // Coarsen the interior against the fine curves first: a curve vertex then moves onto its
    // kept neighbour past few, distant interior vertices, so no triangle folds on the way.
    const int before_curves = std::min(kRoundsBeforeCurves, in_.options.iterations);
    if (!from_snapshot_) {
      for (int it = 0; it < before_curves; ++it) remesh_round();
      if (keep_snapshot) *keep_snapshot = std::make_shared<const Mesh>(mesh_);
    }
    coarsen_curves(result.failed_curve_vertices);
    if (!result.failed_curve_vertices.empty()) return result;
    bound_everywhere_ = true;
    for (int it = before_curves; it < in_.options.iterations; ++it) remesh_round();
    for (int s = 0; s < in_.options.relaxation_steps; ++s) {
      flip_edges(FlipGoal::kAngles);
      relax();
    }
    flip_edges(FlipGoal::kAngles);
    remove_caps();
    remove_tips();
    export_result(result);
    return result;
  }

 private:
  static constexpr int kRoundsBeforeCurves = 2;

  void remesh_round() {
    split_long_edges();
    collapse_short_edges();
    flip_edges(FlipGoal::kValence);
    for (int s = 0; s < in_.options.relaxation_steps; ++s) relax();
  }

  // --- construction -----------------------------------------------------------------------
  void build_mesh(const std::vector<std::uint32_t>& tris) {
    const auto& fine = in_.fine;
    // Fine vertices where the patch is non-manifold (several triangle fans) get one mesh vertex
    // per fan; these are always curve corners, so the copies map back to one sized vertex.
    std::vector<std::pair<std::uint32_t, std::uint32_t>> incident;  // (fine vertex, local tri)
    incident.reserve(3 * tris.size());
    for (std::uint32_t t = 0; t < tris.size(); ++t) {
      for (int k = 0; k < 3; ++k) incident.emplace_back(fine.triangles[3 * tris[t] + k], t);
    }
    std::sort(incident.begin(), incident.end());
    std::vector<std::array<VertexIndex, 3>> corner_vertex(tris.size());
    std::vector<std::uint32_t> list, parent;
    std::vector<std::pair<std::uint32_t, VertexIndex>> fan_vertex;
    for (std::size_t first = 0; first < incident.size();) {
      const std::uint32_t v = incident[first].first;
      list.clear();
      std::size_t last = first;
      for (; last < incident.size() && incident[last].first == v; ++last) {
        list.push_back(incident[last].second);
      }
      first = last;
      // Union-find over the triangles at v: joined when they share a second vertex.
      parent.resize(list.size());
      std::iota(parent.begin(), parent.end(), 0u);
      auto find = [&](std::uint32_t x) {
        while (parent[x] != x) x = parent[x] = parent[parent[x]];
        return x;
      };
      for (std::size_t i = 0; i < list.size(); ++i) {
        for (std::size_t j = i + 1; j < list.size(); ++j) {
          int shared = 0;
          for (int a = 0; a < 3; ++a) {
            for (int b = 0; b < 3; ++b) {
              shared +=
                  fine.triangles[3 * tris[list[i]] + a] == fine.triangles[3 * tris[list[j]] + b];
            }
          }
          if (shared >= 2)
            parent[find(static_cast<std::uint32_t>(i))] = find(static_cast<std::uint32_t>(j));
        }
      }
      fan_vertex.clear();
      const Point p(fine.points[3 * v], fine.points[3 * v + 1], fine.points[3 * v + 2]);
      for (std::size_t i = 0; i < list.size(); ++i) {
        const std::uint32_t root = find(static_cast<std::uint32_t>(i));
        auto it = std::find_if(fan_vertex.begin(), fan_vertex.end(),
                               [&](const auto& f) { return f.first == root; });
        if (it == fan_vertex.end()) {
          const VertexIndex mv = mesh_.add_vertex(p);
          frozen_[mv] = in_.frozen[v] != 0;
          if (in_.network.on_curve[v]) {
            fine_id_[mv] = v;
            fixed_[mv] = true;
          }
          fan_vertex.emplace_back(root, mv);
          it = fan_vertex.end() - 1;
        }
        anchor_[it->second] = {p, list[i]};  // a corner of this local triangle
        const std::uint32_t t = tris[list[i]];
        for (int k = 0; k < 3; ++k) {
          if (fine.triangles[3 * t + k] == v) corner_vertex[list[i]][k] = it->second;
        }
      }
    }
    for (std::size_t t = 0; t < tris.size(); ++t) {
      const auto& c = corner_vertex[t];
      if (mesh_.add_face(c[0], c[1], c[2]) == Mesh::null_face()) {
        throw MeshingError(
            "surface remeshing: patch between " + std::to_string(fine.sides[tris[t]].below) +
            " and " + std::to_string(fine.sides[tris[t]].above) + " is not a manifold surface");
      }
    }
  }

  /// The fine patch, for projecting moved vertices back onto it, and its boundary edges.
  void build_fine_surface(const std::vector<std::uint32_t>& tris) {
    const auto& fine = in_.fine;
    surface_.reserve(tris.size());
    for (std::uint32_t t : tris) {
      Point q[3];
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t v = fine.triangles[3 * t + k];
        q[k] = Point(fine.points[3 * v], fine.points[3 * v + 1], fine.points[3 * v + 2]);
      }
      surface_.emplace_back(q[0], q[1], q[2]);
    }
    normal_.reserve(surface_.size());
    for (const Triangle& tri : surface_)
      normal_.push_back(unit(CGAL::normal(tri[0], tri[1], tri[2])));
    // The deviation allowed over each fine triangle: the bound along its normal
    // (RemeshOptions::deviation_axis_scale), or less where another surface is near
    // (RemeshOptions::separation). The floor stays that of the smallest spacing, so surfaces
    // close together are kept apart as on an isotropic grid.
    const double bound = in_.options.max_deviation;
    const auto& scale = in_.options.deviation_axis_scale;
    // The length of a unit normal is 1 only up to rounding: isotropic grids skip it and keep
    // their meshes bit for bit.
    const bool isotropic = scale[0] == 1 && scale[1] == 1 && scale[2] == 1;
    free_tolerance_.assign(tris.size(), bound);
    for (std::size_t i = 0; i < tris.size() && !isotropic; ++i) {
      const Vector& n = normal_[i];
      free_tolerance_[i] =
          bound * std::sqrt(CGAL::square(scale[0] * n.x()) + CGAL::square(scale[1] * n.y()) +
                            CGAL::square(scale[2] * n.z()));
    }
    tolerance_ = free_tolerance_;
    for (std::size_t i = 0; i < tris.size() && !in_.clearance.empty(); ++i) {
      for (int k = 0; k < 3; ++k) {
        const double room = in_.clearance[fine.triangles[3 * tris[i] + k]];
        const double room_bound =
            std::max(in_.options.separation_floor * bound, in_.options.separation * room);
        tolerance_[i] = std::min(tolerance_[i], room_bound);
      }
    }
    least_tolerance_ =
        tolerance_.empty() ? bound : *std::min_element(tolerance_.begin(), tolerance_.end());
    // No internal kd-tree: every query starts from a nearby vertex's anchor instead.
    tree_.insert(surface_.begin(), surface_.end());
    tree_.build();
    // Edges used by one patch triangle only are the patch boundary (its curves).
    std::vector<std::pair<std::uint32_t, std::uint32_t>> edges;
    edges.reserve(3 * tris.size());
    auto edge_of = [&](std::uint32_t t, int k) {
      const std::uint32_t a = fine.triangles[3 * t + k], b = fine.triangles[3 * t + (k + 1) % 3];
      return std::make_pair(std::min(a, b), std::max(a, b));
    };
    for (std::uint32_t t : tris) {
      for (int k = 0; k < 3; ++k) edges.push_back(edge_of(t, k));
    }
    std::sort(edges.begin(), edges.end());
    boundary_edges_.assign(tris.size(), 0);
    for (std::size_t i = 0; i < tris.size(); ++i) {
      for (int k = 0; k < 3; ++k) {
        const auto range = std::equal_range(edges.begin(), edges.end(), edge_of(tris[i], k));
        if (range.second - range.first == 1) boundary_edges_[i] |= 1 << k;
      }
    }
  }

  /// Closest point of the fine patch to `p`, or nothing when that point lies on the patch
  /// boundary: a vertex there would sit on a curve between its sized vertices and touch the
  /// neighbouring patch.
  std::optional<Anchor> project_inside(const Point& p, VertexIndex near) const {
    const Anchor& hint = anchor_[near];
    const auto [q, primitive] =
        tree_.closest_point_and_primitive(p, {hint.point, surface_.begin() + hint.triangle});
    const auto t = static_cast<std::uint32_t>(primitive - surface_.begin());
    if (!inside_patch(q, t)) return std::nullopt;
    return Anchor{q, t};
  }

  /// Where the line through `p` along `direction` first meets the fine patch on either side of
  /// `p` (the nearer hit), as project_inside none on the patch boundary.
  std::optional<Anchor> cast_inside(const Point& p, const Vector& direction) const {
    std::optional<Anchor> nearest;
    double nearest_d2 = std::numeric_limits<double>::infinity();
    for (const double sign : {1.0, -1.0}) {
      const auto hit = tree_.first_intersection(Kernel::Ray_3(p, sign * direction));
      if (!hit) continue;
      const Point* q = boost::get<Point>(&hit->first);
      if (q == nullptr) continue;  // the ray runs in the triangle's plane
      const auto t = static_cast<std::uint32_t>(hit->second - surface_.begin());
      const double d2 = CGAL::squared_distance(p, *q);
      if (d2 < nearest_d2 && inside_patch(*q, t)) nearest = Anchor{*q, t}, nearest_d2 = d2;
    }
    return nearest;
  }

  /// Whether point q of fine triangle t lies inside the patch: not on its boundary edges.
  bool inside_patch(const Point& q, std::uint32_t t) const {
    if (boundary_edges_[t] == 0) return true;
    const Triangle& tri = surface_[t];
    const Vector n = CGAL::cross_product(tri[1] - tri[0], tri[2] - tri[0]);
    const double area2 = n * n;
    if (!(area2 > 0)) return false;
    for (int k = 0; k < 3; ++k) {
      if (!(boundary_edges_[t] & (1 << k))) continue;
      // Barycentric weight of the vertex opposite edge (k, k+1).
      const Vector sub = CGAL::cross_product(tri[(k + 1) % 3] - tri[k], q - tri[k]);
      if ((sub * n) / area2 < 1e-6) return false;
    }
    return true;
  }

  /// The sized surface's normal at edge h: the sum of its two faces' unit normals.
  Vector edge_normal(HalfedgeIndex h) const {
    Vector sum(0, 0, 0);
    for (const HalfedgeIndex side : {h, mesh_.opposite(h)}) {
      const Point &a = mesh_.point(mesh_.source(side)), &b = mesh_.point(mesh_.target(side)),
                  &c = mesh_.point(mesh_.target(mesh_.next(side)));
      const Vector n = CGAL::cross_product(b - a, c - a);
      const double length = std::sqrt(n * n);
      if (length > 0) sum = sum + n / length;
    }
    return sum;
  }

  // --- predicates -------------------------------------------------------------------------
  bool is_constrained(EdgeIndex e) const {
    if (mesh_.is_border(e)) return true;
    if (frozen_[mesh_.vertex(e, 0)] && frozen_[mesh_.vertex(e, 1)]) return true;  // a fine edge
    const std::uint32_t a = fine_id_[mesh_.vertex(e, 0)], b = fine_id_[mesh_.vertex(e, 1)];
    if (a == kNoFineVertex || b == kNoFineVertex) return false;
    const std::array<std::uint32_t, 2> key{std::min(a, b), std::max(a, b)};
    const auto& edges = in_.network.edges;
    return std::binary_search(edges.begin(), edges.end(), key);
  }

  /// The box plane (axis * 2 + side) a box-face patch lies in, or -1.
  static int box_plane_of(SidePair sides) {
    switch (sides.below) {
      case kBoxXMin:
        return 0;
      case kBoxXMax:
        return 1;
      case kBoxYMin:
        return 2;
      case kBoxYMax:
        return 3;
      case kBoxZMin:
        return 4;
      case kBoxZMax:
        return 5;
      default:
        return -1;
    }
  }

  /// True when some sibling patch (see PatchTask::sibling_curves) holds all the given fixed
  /// vertices: it could join them by the same edge or triangle.
  bool on_one_sibling(std::initializer_list<VertexIndex> vertices) const {
    std::vector<std::uint32_t> common;
    bool first = true;
    for (VertexIndex v : vertices) {
      if (!fixed_[v]) return false;
      const auto& list = vertex_siblings_[fine_id_[v]];
      if (first) {
        common = list;
        first = false;
      } else {
        std::vector<std::uint32_t> both;
        std::set_intersection(common.begin(), common.end(), list.begin(), list.end(),
                              std::back_inserter(both));
        common.swap(both);
      }
      if (common.empty()) return false;
    }
    return true;
  }

  /// An interior edge between two fixed vertices on one curve, or on a box face other than the
  /// patch's own, would run along a neighbouring patch and cut through it; one between two
  /// fixed vertices that a sibling patch also holds could be chosen by the sibling too (a thin
  /// layer's two faces between the same two curves), which pinches their region flat along
  /// it. Operations must not create either.
  bool is_bad_chord(VertexIndex a, VertexIndex b) const {
    if (!fixed_[a] || !fixed_[b]) return false;
    if (on_one_sibling({a, b})) return true;
    const Point &pa = mesh_.point(a), &pb = mesh_.point(b);
    for (int k = 0; k < 3; ++k) {
      if (own_plane_ != 2 * k && pa[k] == 0 && pb[k] == 0) return true;
      if (own_plane_ != 2 * k + 1 && pa[k] == in_.box_extent[k] && pb[k] == in_.box_extent[k]) {
        return true;
      }
    }
    using Entry = std::pair<std::uint32_t, std::uint32_t>;
    const auto ra =
        std::equal_range(in_.vertex_curves.begin(), in_.vertex_curves.end(), Entry{fine_id_[a], 0},
                         [](const Entry& x, const Entry& y) { return x.first < y.first; });
    const auto rb =
        std::equal_range(in_.vertex_curves.begin(), in_.vertex_curves.end(), Entry{fine_id_[b], 0},
                         [](const Entry& x, const Entry& y) { return x.first < y.first; });
    for (auto i = ra.first; i != ra.second; ++i) {
      for (auto j = rb.first; j != rb.second; ++j) {
        if (i->second == j->second) return true;
      }
    }
    return false;
  }

  /// True when the chord between `a` and `b` (an edge, or one an operation would make) lies
  /// farther from the fine surface at its midpoint than the deviation allowed over the fine
  /// triangle nearest to it: such chords cut thin or strongly curved parts of a region (a salt
  /// body's rim), or come near another surface (RemeshOptions::separation). Where another
  /// surface is near, the nearest fine point may be on the far face of a thin body, close to a
  /// chord that sags through the body: a nearest point that faces away from either end counts
  /// as deviating too. Short edges are not tested: they cannot deviate that much.
  /// Before the curves are coarsened only chords near another surface (at either end) are
  /// bounded: elsewhere the bound matters for the final surface only, which the later rounds
  /// keep, and on the fine mesh of the first rounds the surface queries would cost much and
  /// change little.
  bool deviates(VertexIndex a, VertexIndex b) const {
    if (!(in_.options.max_deviation > 0)) return false;
    if (!bound_everywhere_ && !near_another_surface(anchor_[a].triangle) &&
        !near_another_surface(anchor_[b].triangle)) {
      return false;
    }
    const Point &pa = mesh_.point(a), &pb = mesh_.point(b);
    const double len = std::sqrt(CGAL::squared_distance(pa, pb));
    if (len < 4 * least_tolerance_) return false;
    const Point mid = CGAL::midpoint(pa, pb);
    const auto [q, primitive] = tree_.closest_point_and_primitive(
        mid, {anchor_[a].point, surface_.begin() + anchor_[a].triangle});
    const auto t = static_cast<std::size_t>(primitive - surface_.begin());
    const double tol = tolerance_[t];
    if (len < 4 * tol) return false;
    if (CGAL::squared_distance(mid, q) > tol * tol) return true;
    return near_another_surface(t) && (normal_[t] * normal_[anchor_[a].triangle] < 0 ||
                                       normal_[t] * normal_[anchor_[b].triangle] < 0);
  }

  /// True when another surface bounds the deviation over fine triangle t.
  bool near_another_surface(std::size_t t) const { return tolerance_[t] < free_tolerance_[t]; }

  double length(EdgeIndex e) const {
    return std::sqrt(
        CGAL::squared_distance(mesh_.point(mesh_.vertex(e, 0)), mesh_.point(mesh_.vertex(e, 1))));
  }

  double target(EdgeIndex e) const {
    return in_.size.at(
        CGAL::midpoint(mesh_.point(mesh_.vertex(e, 0)), mesh_.point(mesh_.vertex(e, 1))));
  }

  Vector face_normal(FaceIndex f, VertexIndex moved, const Point& at) const {
    Point p[3];
    int k = 0;
    for (VertexIndex v : mesh_.vertices_around_face(mesh_.halfedge(f))) {
      p[k++] = v == moved ? at : mesh_.point(v);
    }
    return CGAL::cross_product(p[1] - p[0], p[2] - p[0]);
  }

  /// True when moving `v` to `to` (faces in `skip` ignored, they disappear) keeps every incident
  /// face non-degenerate and turns no normal by more than the allowed angle; with `guard_angles`
  /// also when it leaves no face with an angle below 12 deg (kMinCollapseAngleCos) that was not
  /// there.
  bool move_keeps_orientation(VertexIndex v, const Point& to, bool guard_angles,
                              FaceIndex skip0 = Mesh::null_face(),
                              FaceIndex skip1 = Mesh::null_face()) const {
    for (FaceIndex f : mesh_.faces_around_target(mesh_.halfedge(v))) {
      if (f == Mesh::null_face() || f == skip0 || f == skip1) continue;
      const Vector before = face_normal(f, v, mesh_.point(v));
      const Vector after = face_normal(f, v, to);
      const double lb = std::sqrt(before.squared_length()), la = std::sqrt(after.squared_length());
      if (!(la > 1e-12 * (lb + 1.0))) return false;
      if (before * after < cos_max_turn_ * la * lb) return false;
      if (guard_angles) {
        const double cos_after = face_min_angle_cos(f, v, to);
        if (cos_after > kMinCollapseAngleCos &&
            cos_after > face_min_angle_cos(f, v, mesh_.point(v))) {
          return false;
        }
      }
    }
    return true;
  }

  using FaceCorners = std::array<VertexIndex, 3>;  ///< a triangle's vertices in mesh order

  /// The corners of the triangles around `v`.
  std::vector<FaceCorners> star_of(VertexIndex v) const {
    std::vector<FaceCorners> star;
    for (FaceIndex f : mesh_.faces_around_target(mesh_.halfedge(v))) {
      if (f == Mesh::null_face()) continue;
      const HalfedgeIndex h = mesh_.halfedge(f);
      star.push_back({mesh_.source(h), mesh_.target(h), mesh_.target(mesh_.next(h))});
    }
    return star;
  }

  /// The cosine of the narrowest fold (fold_cos) at the edges of `faces`, with `moved` at `at`.
  /// `faces` are triangles as an operation leaves them; across an edge the neighbour is another of
  /// them or else the mesh's triangle there, unless that is one of `gone` (the triangles the
  /// operation removes).
  double tightest_fold_cos(const std::vector<FaceCorners>& faces, VertexIndex moved,
                           const Point& at, std::initializer_list<FaceIndex> gone = {}) const {
    const auto coordinates = [&](VertexIndex x) {
      const Point& p = x == moved ? at : mesh_.point(x);
      return Vec3{p.x(), p.y(), p.z()};
    };
    double tightest = -1;
    for (std::size_t i = 0; i < faces.size(); ++i) {
      const FaceCorners& face = faces[i];
      for (int k = 0; k < 3; ++k) {
        const VertexIndex p = face[k], q = face[(k + 1) % 3], r = face[(k + 2) % 3];
        VertexIndex s = Mesh::null_vertex();  // the apex across edge (p, q)
        std::size_t across_index = faces.size();
        for (std::size_t o = 0; o < faces.size() && s == Mesh::null_vertex(); ++o) {
          for (int j = 0; j < 3; ++j) {
            if (faces[o][j] == q && faces[o][(j + 1) % 3] == p) {
              s = faces[o][(j + 2) % 3];
              across_index = o;
              break;
            }
          }
        }
        if (across_index < i) continue;  // measured from that side already
        if (s == Mesh::null_vertex()) {
          const auto [h, found] = CGAL::halfedge(q, p, mesh_);
          if (!found || mesh_.is_border(h)) continue;
          const FaceIndex across = mesh_.face(h);
          if (std::find(gone.begin(), gone.end(), across) != gone.end()) continue;
          s = mesh_.target(mesh_.next(h));
        }
        const Vec3 cp = coordinates(p), cq = coordinates(q), cr = coordinates(r),
                   cs = coordinates(s);
        tightest = std::max(tightest, fold_cos(cp.data(), cq.data(), cr.data(), cs.data()));
      }
    }
    return tightest;
  }

  /// Whether an operation that turns the triangles `before` into `after` keeps every fold
  /// open (kMinFoldDeg) or no narrower than it was.
  bool keeps_folds_open(const std::vector<FaceCorners>& before,
                        const std::vector<FaceCorners>& after, VertexIndex moved, const Point& at,
                        std::initializer_list<FaceIndex> gone = {}) const {
    const double cos_after = tightest_fold_cos(after, moved, at, gone);
    if (!(cos_after > kMinFoldCos)) return true;
    return !(cos_after > tightest_fold_cos(before, Mesh::null_vertex(), Point(0, 0, 0)));
  }

  double face_min_angle_cos(FaceIndex f, VertexIndex moved, const Point& at) const {
    Point p[3];
    int k = 0;
    for (VertexIndex v : mesh_.vertices_around_face(mesh_.halfedge(f))) {
      p[k++] = v == moved ? at : mesh_.point(v);
    }
    return min_angle_cos(p[0], p[1], p[2]);
  }

  /// Collapses edge (from -> to): `from` disappears, `to` keeps its position and properties.
  bool try_collapse(HalfedgeIndex h, bool check_length) {
    const VertexIndex from = mesh_.source(h), to = mesh_.target(h);
    const EdgeIndex e = mesh_.edge(h);
    if (frozen_[from]) return false;
    if (!CGAL::Euler::does_satisfy_link_condition(e, mesh_)) return false;
    if (!mesh_.is_border(e) && mesh_.is_border(from) && mesh_.is_border(to)) return false;
    const Point target_point = mesh_.point(to);
    for (HalfedgeIndex out : CGAL::halfedges_around_source(from, mesh_)) {
      const VertexIndex w = mesh_.target(out);
      if (w == to || is_constrained(mesh_.edge(out)))
        continue;  // constrained: becomes a curve edge
      if (!CGAL::halfedge(to, w, mesh_).second && is_bad_chord(to, w)) return false;
    }
    // Nor a triangle of three fixed vertices that a sibling holds: a small body between two
    // regions, its rim kept at three vertices, would be two copies of one triangle.
    for (HalfedgeIndex hh : CGAL::halfedges_around_target(from, mesh_)) {
      const FaceIndex f = mesh_.face(hh);
      if (f == Mesh::null_face() || f == mesh_.face(h) || f == mesh_.face(mesh_.opposite(h))) {
        continue;
      }
      if (on_one_sibling({to, mesh_.source(hh), mesh_.target(mesh_.next(hh))})) return false;
    }
    if (check_length) {
      // No sliver may appear: the triangles `from` leaves behind keep a decent smallest angle,
      // or at least the smallest angle there was around `from` before.
      double cos_before = -1, cos_after = -1;  // of the smallest angles; -1: none yet
      for (HalfedgeIndex hh : CGAL::halfedges_around_target(from, mesh_)) {
        const FaceIndex f = mesh_.face(hh);
        if (f == Mesh::null_face()) continue;
        const Point& p1 = mesh_.point(mesh_.source(hh));
        const Point& p2 = mesh_.point(mesh_.target(mesh_.next(hh)));
        cos_before = std::max(cos_before, min_angle_cos(mesh_.point(from), p2, p1));
        if (f == mesh_.face(h) || f == mesh_.face(mesh_.opposite(h))) continue;
        cos_after = std::max(cos_after, min_angle_cos(target_point, p2, p1));
      }
      if (cos_after > std::max(cos_before, kMinCollapseAngleCos)) return false;
      // No edge may come out too long, or too far off the fine surface.
      for (VertexIndex w : mesh_.vertices_around_target(mesh_.halfedge(from))) {
        if (w == to) continue;
        const Point& pw = mesh_.point(w);
        const Point mid = CGAL::midpoint(pw, target_point);
        const double len = std::sqrt(CGAL::squared_distance(pw, target_point));
        if (len > in_.options.split_above * in_.size.at(mid)) return false;
        if (deviates(to, w)) return false;
      }
    }
    if (!move_keeps_orientation(from, target_point, false, mesh_.face(h),
                                mesh_.face(mesh_.opposite(h)))) {
      return false;
    }
    if (!collapse_keeps_folds_open(h)) return false;
    const std::uint32_t fine = fine_id_[to];
    const bool fixed = fixed_[to];
    const Anchor anchor = anchor_[to];
    const VertexIndex kept = CGAL::Euler::collapse_edge(e, mesh_);
    mesh_.point(kept) = target_point;
    fine_id_[kept] = fine;
    fixed_[kept] = fixed;
    anchor_[kept] = anchor;
    return true;
  }

  /// keeps_folds_open for the collapse of `h` (from -> to): the triangles around both ends
  /// become those around `to`, less the two on the edge.
  bool collapse_keeps_folds_open(HalfedgeIndex h) const {
    const VertexIndex from = mesh_.source(h), to = mesh_.target(h);
    const auto has = [](const FaceCorners& f, VertexIndex v) {
      return f[0] == v || f[1] == v || f[2] == v;
    };
    std::vector<FaceCorners> before = star_of(from), after;
    for (FaceCorners f : before) {
      if (has(f, to)) continue;
      std::replace(f.begin(), f.end(), from, to);
      after.push_back(f);
    }
    for (const FaceCorners& f : star_of(to)) {
      if (has(f, from)) continue;
      before.push_back(f);
      after.push_back(f);
    }
    return keeps_folds_open(before, after, Mesh::null_vertex(), Point(0, 0, 0),
                            {mesh_.face(h), mesh_.face(mesh_.opposite(h))});
  }

  // --- curve coarsening -------------------------------------------------------------------
  /// The interior vertex of a curve stretch nearest to its middle by length: keeping it splits
  /// the stretch into halves, where keeping one next to an end would leave a sliver edge.
  std::uint32_t middle_vertex(const std::vector<std::uint32_t>& stretch) const {
    const auto& pts = in_.fine.points;
    std::vector<double> along(stretch.size(), 0.0);
    for (std::size_t i = 1; i < stretch.size(); ++i) {
      double d2 = 0;
      for (int k = 0; k < 3; ++k) {
        const double d = pts[3 * stretch[i] + k] - pts[3 * stretch[i - 1] + k];
        d2 += d * d;
      }
      along[i] = along[i - 1] + std::sqrt(d2);
    }
    std::size_t best = 1;
    for (std::size_t i = 2; i + 1 < stretch.size(); ++i) {
      if (std::abs(along[i] - along.back() / 2) < std::abs(along[best] - along.back() / 2))
        best = i;
    }
    return stretch[best];
  }

  /// Removes every curve vertex that is not kept, so that each stretch of a curve between kept
  /// vertices becomes one edge, identical in every patch along the curve. Within a stretch the
  /// order and direction of the collapses are free (they only shape this patch's interior), so
  /// each vertex goes into whichever curve neighbour takes it without folding a triangle, over
  /// as many passes as make progress. A stretch that still holds vertices reports its middle one.
  void coarsen_curves(std::vector<std::uint32_t>& failed) {
    std::map<std::uint32_t, VertexIndex> by_fine;  // unique for curve vertices that are not kept
    for (VertexIndex v : mesh_.vertices()) {
      if (fine_id_[v] != kNoFineVertex) by_fine[fine_id_[v]] = v;
    }
    auto halfedge_to = [&](VertexIndex from, std::uint32_t fine_target) {
      for (HalfedgeIndex h : CGAL::halfedges_around_source(from, mesh_)) {
        if (fine_id_[mesh_.target(h)] == fine_target) return h;
      }
      return Mesh::null_halfedge();
    };
    // Stretches chain[start] .. chain[end] between kept vertices, ends included, on this patch.
    std::vector<std::vector<std::uint32_t>> stretches;
    for (const auto& chain : in_.network.curves) {
      if (!by_fine.count(chain[1]) && !in_.keep[chain[1]]) continue;  // curve not on this patch
      std::size_t start = 0;
      for (std::size_t end = 1; end < chain.size(); ++end) {
        if (!in_.keep[chain[end]]) continue;
        if (end - start > 1 && by_fine.count(chain[start + 1])) {
          stretches.emplace_back(chain.begin() + start, chain.begin() + end + 1);
        }
        start = end;
      }
    }
    // Passes over all stretches until none progresses: coarsening one curve can unblock a
    // vertex of another (near a corner, a vertex of the other curve may be in the way).
    for (bool progress = true; progress;) {
      progress = false;
      for (auto& alive : stretches) {
        for (std::size_t i = 1; i + 1 < alive.size();) {
          auto it = by_fine.find(alive[i]);
          const HalfedgeIndex left = halfedge_to(it->second, alive[i - 1]);
          const HalfedgeIndex right = halfedge_to(it->second, alive[i + 1]);
          if ((left != Mesh::null_halfedge() && try_collapse(left, false)) ||
              (right != Mesh::null_halfedge() && try_collapse(right, false))) {
            by_fine.erase(it);
            alive.erase(alive.begin() + static_cast<std::ptrdiff_t>(i));
            progress = true;
          } else {
            ++i;
          }
        }
      }
    }
    for (const auto& alive : stretches) {
      if (alive.size() > 2) failed.push_back(middle_vertex(alive));
    }
  }

  /// Removes caps, triangles with an angle below 3 deg (kCapAngleCos), that the other passes
  /// leave: three kept vertices of one straight curve in one triangle, a vertex split onto a
  /// straight curve's chord, a vertex relaxed onto a ridge of the fine surface between two
  /// others (neither of the last two can relax away: its projection lies on the patch boundary,
  /// or on the ridge). With the apex on the longest edge, flipping that edge leaves the surface
  /// as it was, so it needs no deviation check; else a movable apex moves toward the mean of
  /// its neighbours on the fine patch, or goes into a neighbour (try_collapse's guards).
  void remove_caps() {
    for (int pass = 0, changed = 1; changed && pass < 3; ++pass) {
      changed = 0;
      for (FaceIndex f : mesh_.faces()) {
        if (mesh_.is_removed(f)) continue;
        HalfedgeIndex longest = mesh_.halfedge(f);
        Point p[3];
        int k = 0;
        for (HalfedgeIndex h : CGAL::halfedges_around_face(mesh_.halfedge(f), mesh_)) {
          p[k++] = mesh_.point(mesh_.target(h));
          if (length(mesh_.edge(h)) > length(mesh_.edge(longest))) longest = h;
        }
        if (!(min_angle_cos(p[0], p[1], p[2]) > kCapAngleCos)) continue;
        if (flip_under(longest)) {
          ++changed;
          continue;
        }
        const VertexIndex apex = mesh_.target(mesh_.next(longest));
        if (fixed_[apex] || frozen_[apex] || mesh_.is_border(apex)) continue;
        changed += move_to_neighbours_mean(apex, f) || collapse_away(apex);
      }
    }
  }

  /// Removes tips: movable interior vertices with three triangles. Such a vertex is the apex of
  /// a three-sided cone, nearly flat where the surface is smooth, and the volume mesher can only
  /// fill a nearly flat cone with one flat tet (a 0.76 deg sliver with three faces on one
  /// interface). The three triangles become one (the collapse into a neighbour, under
  /// try_collapse's guards) where tip_lies_on_its_base. Removing one lowers its neighbours'
  /// valence, so passes repeat while they remove any.
  void remove_tips() {
    for (int pass = 0, changed = 1; changed && pass < 3; ++pass) {
      changed = 0;
      std::vector<VertexIndex> tips;
      for (VertexIndex v : mesh_.vertices()) {
        if (mesh_.degree(v) == 3 && !mesh_.is_border(v) && !fixed_[v] && !frozen_[v])
          tips.push_back(v);
      }
      for (VertexIndex v : tips) {
        if (mesh_.is_removed(v) || mesh_.degree(v) != 3) continue;
        if (!tip_lies_on_its_base(v)) continue;
        for (HalfedgeIndex out : CGAL::halfedges_around_source(v, mesh_)) {
          if (try_collapse(out, true)) {
            ++changed;
            break;
          }
        }
      }
    }
  }

  /// Whether the tip `v` (three neighbours) lies within the deviation bound over its fine
  /// triangle of the triangle of its neighbours, and that triangle's centre within the bound
  /// over the fine triangle nearest to it.
  bool tip_lies_on_its_base(VertexIndex v) const {
    Point p[3];
    int k = 0;
    for (VertexIndex w : mesh_.vertices_around_target(mesh_.halfedge(v))) p[k++] = mesh_.point(w);
    const Vector n = CGAL::cross_product(p[1] - p[0], p[2] - p[0]);
    const double n2 = n.squared_length();
    if (!(n2 > 0)) return false;
    if (!(in_.options.max_deviation > 0)) return true;  // no bound: see deviates()
    const double height = std::abs((mesh_.point(v) - p[0]) * n) / std::sqrt(n2);
    if (!(height <= tolerance_[anchor_[v].triangle])) return false;
    const Point centre = CGAL::centroid(p[0], p[1], p[2]);
    const auto [q, primitive] = tree_.closest_point_and_primitive(
        centre, {anchor_[v].point, surface_.begin() + anchor_[v].triangle});
    const auto t = static_cast<std::size_t>(primitive - surface_.begin());
    return CGAL::squared_distance(centre, q) <= CGAL::square(tolerance_[t]);
  }

  /// Flips the longest edge of a cap (`h` in the cap's face) unless it is constrained or the
  /// new edge exists or is a bad chord.
  bool flip_under(HalfedgeIndex h) {
    if (is_constrained(mesh_.edge(h))) return false;
    const VertexIndex c = mesh_.target(mesh_.next(h));
    const VertexIndex d = mesh_.target(mesh_.next(mesh_.opposite(h)));
    if (c == d || CGAL::halfedge(c, d, mesh_).second || is_bad_chord(c, d)) return false;
    if (!flip_keeps_orientation(h)) return false;
    CGAL::Euler::flip_edge(h, mesh_);
    return true;
  }

  /// Moves the apex `v` of the cap `cap` toward the mean of its neighbours on the fine patch
  /// (all the way, half or a quarter), where the smallest angle around it rises most. The cap's
  /// own normal is noise before the move; after it, it must agree with the other faces'.
  bool move_to_neighbours_mean(VertexIndex v, FaceIndex cap) {
    Vector sum(0, 0, 0);
    int count = 0;
    for (VertexIndex w : mesh_.vertices_around_target(mesh_.halfedge(v))) {
      sum = sum + (mesh_.point(w) - CGAL::ORIGIN);
      ++count;
    }
    const Point here = mesh_.point(v), mean = CGAL::ORIGIN + sum / count;
    const auto star_cos = [&](const Point& at) {  // of the smallest angle of v's faces
      double worst = -1;
      for (FaceIndex g : mesh_.faces_around_target(mesh_.halfedge(v))) {
        if (g != Mesh::null_face()) worst = std::max(worst, face_min_angle_cos(g, v, at));
      }
      return worst;
    };
    double best = star_cos(here);
    const std::vector<FaceCorners> star = star_of(v);
    std::optional<Anchor> chosen;
    for (const double fraction : {1.0, 0.5, 0.25}) {
      const auto projected = project_inside(here + fraction * (mean - here), v);
      if (!projected || !move_keeps_orientation(v, projected->point, false, cap) ||
          !keeps_folds_open(star, star, v, projected->point)) {
        continue;
      }
      Vector others(0, 0, 0);
      for (FaceIndex g : mesh_.faces_around_target(mesh_.halfedge(v))) {
        if (g != Mesh::null_face() && g != cap)
          others = others + face_normal(g, v, projected->point);
      }
      if (!(face_normal(cap, v, projected->point) * others > 0)) continue;
      const double c = star_cos(projected->point);
      if (c < best) best = c, chosen = projected;
    }
    if (!chosen || !(best < kCapAngleCos)) return false;
    mesh_.point(v) = chosen->point;
    anchor_[v] = *chosen;
    return true;
  }

  /// Collapses `v` into the neighbour that leaves the best smallest angle around it.
  bool collapse_away(VertexIndex v) {
    std::vector<std::pair<double, HalfedgeIndex>> options;
    for (HalfedgeIndex out : CGAL::halfedges_around_source(v, mesh_)) {
      double worst = -1;  // cosine of the smallest angle around v once it sits at the target
      const Point& at = mesh_.point(mesh_.target(out));
      for (HalfedgeIndex hh : CGAL::halfedges_around_target(v, mesh_)) {
        const FaceIndex g = mesh_.face(hh);
        if (g == mesh_.face(out) || g == mesh_.face(mesh_.opposite(out))) continue;
        worst = std::max(worst, min_angle_cos(at, mesh_.point(mesh_.target(mesh_.next(hh))),
                                              mesh_.point(mesh_.source(hh))));
      }
      options.emplace_back(worst, out);
    }
    std::sort(options.begin(), options.end());
    for (const auto& [worst, out] : options) {
      if (worst > kCapAngleCos) break;
      if (try_collapse(out, true)) return true;
    }
    return false;
  }

  // --- isotropic remeshing with springs ---------------------------------------------------
  bool is_flat(FaceIndex f, double len) const {
    if (f == Mesh::null_face()) return false;
    const Vector n = face_normal(f, Mesh::null_vertex(), Point(0, 0, 0));
    return n.squared_length() < 1e-6 * len * len * len * len;  // apex within len / 1000
  }

  /// True when splitting the edge of `h` at `at` would leave a new triangle on a constrained
  /// edge (a curve, a fine edge) with a smallest angle below 6 deg (kMinCapAngleCos) and below
  /// that of the old triangle there. No flip can remove such a cap later: splitting the
  /// other edges of a triangle on a long curve chord would otherwise halve its height again and
  /// again, and a surface point projected next to a curve would sit on that curve's chord.
  bool split_makes_sliver(HalfedgeIndex h, const Point& at) const {
    for (HalfedgeIndex side : {h, mesh_.opposite(h)}) {
      if (mesh_.is_border(side)) continue;
      const HalfedgeIndex to_apex = mesh_.next(side), apex_to_from = mesh_.next(to_apex);
      const Point& from = mesh_.point(mesh_.source(side));
      const Point& to = mesh_.point(mesh_.target(side));
      const Point& apex = mesh_.point(mesh_.target(to_apex));
      const double cos_before = std::max(min_angle_cos(from, to, apex), kMinCapAngleCos);
      if (is_constrained(mesh_.edge(apex_to_from)) && min_angle_cos(from, at, apex) > cos_before) {
        return true;
      }
      if (is_constrained(mesh_.edge(to_apex)) && min_angle_cos(at, to, apex) > cos_before) {
        return true;
      }
    }
    return false;
  }

  void split_long_edges() {
    // Splits converge (each halves an edge) unless the mesh is corrupt: bound them anyway, by
    // the edges the patch has and those its area needs at the target size (a coarse lateral
    // grid under slow water can need many times the fine edges).
    double needed = 0;
    for (FaceIndex f : mesh_.faces()) {
      const HalfedgeIndex h = mesh_.halfedge(f);
      const Point &a = mesh_.point(mesh_.source(h)), &b = mesh_.point(mesh_.target(h)),
                  &c = mesh_.point(mesh_.target(mesh_.next(h)));
      const double area = 0.5 * std::sqrt(CGAL::cross_product(b - a, c - a).squared_length());
      const double hc = in_.size.at(CGAL::centroid(a, b, c));
      if (hc > 0) needed += 1.5 * area / (0.433 * hc * hc);  // 3/2 edges per equilateral face
    }
    const std::size_t limit =
        16 * mesh_.num_edges() + static_cast<std::size_t>(std::min(16 * needed, 1e12)) + 1024;
    for (std::size_t i = 0; i < mesh_.num_edges(); ++i) {
      if (i > limit) throw SplitRunaway("surface remeshing: edge splits do not converge");
      const EdgeIndex e(static_cast<Mesh::size_type>(i));
      if (mesh_.is_removed(e) || is_constrained(e)) continue;
      const double len = length(e);
      const HalfedgeIndex h = mesh_.halfedge(e);
      // An edge of a flat face (its apex within a thousandth of its length of the edge's line)
      // is not split: the new vertex would sit on the apex and the new edges would be as long
      // as the old ones, again and again.
      if (is_flat(mesh_.face(h), len) || is_flat(mesh_.face(mesh_.opposite(h)), len)) continue;
      Point mid = CGAL::midpoint(mesh_.point(mesh_.source(h)), mesh_.point(mesh_.target(h)));
      // The new vertex's anchor: its surface point when projected, else an end's.
      Anchor anchor = anchor_[mesh_.source(h)];
      const bool too_long = len > in_.options.split_above * target(e);
      if (deviates(mesh_.source(h), mesh_.target(h))) {
        // Split onto the fine surface, or the new edges would deviate as much again; where the
        // surface point is on the patch boundary only a long edge is split.
        // A surface point next to an end would leave the other half as long, and deviating, as
        // the edge was: splitting there again and again would never end.
        const double shorter = 0.75 * len;
        const auto splits_well = [&](const std::optional<Anchor>& at) {
          return at &&
                 CGAL::squared_distance(at->point, mesh_.point(mesh_.source(h))) <=
                     shorter * shorter &&
                 CGAL::squared_distance(at->point, mesh_.point(mesh_.target(h))) <=
                     shorter * shorter &&
                 !split_makes_sliver(h, at->point);
        };
        auto on_surface = project_inside(mid, mesh_.source(h));
        // A chord across a body about as thick as the chord is long (a salt stem one h wide):
        // the surface nearest its middle lies by one end, so split where the surface faces the
        // middle across the chord, along the sized surface's normal.
        if (!splits_well(on_surface)) on_surface = cast_inside(mid, edge_normal(h));
        if (!splits_well(on_surface)) on_surface.reset();
        if (!on_surface && !too_long) continue;
        if (on_surface) {
          mid = on_surface->point;
          anchor = *on_surface;
        }
      } else if (!too_long) {
        continue;
      }
      if (split_makes_sliver(h, mid)) continue;
      const HalfedgeIndex hnew = CGAL::Euler::split_edge(h, mesh_);
      mesh_.point(mesh_.target(hnew)) = mid;
      anchor_[mesh_.target(hnew)] = anchor;
      CGAL::Euler::split_face(hnew, mesh_.next(mesh_.next(hnew)), mesh_);
      const HalfedgeIndex other = mesh_.opposite(h);
      CGAL::Euler::split_face(other, mesh_.next(mesh_.next(other)), mesh_);
    }
  }

  void collapse_short_edges() {
    for (std::size_t i = 0; i < mesh_.num_edges(); ++i) {
      const EdgeIndex e(static_cast<Mesh::size_type>(i));
      if (mesh_.is_removed(e) || is_constrained(e)) continue;
      if (length(e) >= in_.options.collapse_below * target(e)) continue;
      const HalfedgeIndex h = mesh_.halfedge(e);
      const VertexIndex a = mesh_.source(h), b = mesh_.target(h);
      const bool movable_a = !fixed_[a] && !frozen_[a], movable_b = !fixed_[b] && !frozen_[b];
      // Remove a movable vertex; keep a fixed, frozen or border one in place.
      if (movable_a && !(mesh_.is_border(a) && !mesh_.is_border(b))) {
        if (try_collapse(h, true)) continue;
      }
      if (movable_b && !(mesh_.is_border(b) && !mesh_.is_border(a))) {
        try_collapse(mesh_.opposite(h), true);
      }
    }
  }

  int valence_target(VertexIndex v) const { return mesh_.is_border(v) ? 4 : 6; }

  enum class FlipGoal { kValence, kAngles };

  /// Flips interior edges toward regular valence (6 inside, 4 on the boundary) or, for kAngles,
  /// wherever the smallest angle of the two triangles grows (max-min angle, Delaunay-like).
  void flip_edges(FlipGoal goal) {
    for (std::size_t i = 0; i < mesh_.num_edges(); ++i) {
      const EdgeIndex e(static_cast<Mesh::size_type>(i));
      if (mesh_.is_removed(e) || is_constrained(e)) continue;
      const HalfedgeIndex h = mesh_.halfedge(e), o = mesh_.opposite(h);
      const VertexIndex a = mesh_.target(h), b = mesh_.target(o);
      const VertexIndex c = mesh_.target(mesh_.next(h)), d = mesh_.target(mesh_.next(o));
      if (c == d || CGAL::halfedge(c, d, mesh_).second || is_bad_chord(c, d)) continue;
      const Point &pa = mesh_.point(a), &pb = mesh_.point(b), &pc = mesh_.point(c),
                  &pd = mesh_.point(d);
      const double cos_before = std::max(min_angle_cos(pb, pa, pc), min_angle_cos(pa, pb, pd));
      const double cos_after = std::max(min_angle_cos(pa, pc, pd), min_angle_cos(pc, pb, pd));
      if (goal == FlipGoal::kValence) {
        auto deviation = [&](VertexIndex v, int delta) {
          return std::abs(static_cast<int>(mesh_.degree(v)) + delta - valence_target(v));
        };
        const int before = deviation(a, 0) + deviation(b, 0) + deviation(c, 0) + deviation(d, 0);
        const int after = deviation(a, -1) + deviation(b, -1) + deviation(c, 1) + deviation(d, 1);
        if (after >= before) continue;
        if (cos_after > std::max(cos_before, kMinValenceFlipAngleCos)) continue;  // no sliver
      } else if (!(cos_after < cos_before - 1e-9)) {  // a real gain only: flips do not cycle
        continue;
      }
      if (!flip_keeps_orientation(h) || deviates(c, d)) continue;
      CGAL::Euler::flip_edge(h, mesh_);
    }
  }

  /// Whether flipping the edge of `h` (triangles (b, a, c) and (a, b, d), a its target) into
  /// (a, c, d) and (c, b, d) keeps the old pair's orientation, unfolded, and narrows no fold
  /// with the triangles around (kMinFoldDeg).
  bool flip_keeps_orientation(HalfedgeIndex h) const {
    const HalfedgeIndex o = mesh_.opposite(h);
    const Point &pa = mesh_.point(mesh_.target(h)), &pb = mesh_.point(mesh_.target(o)),
                &pc = mesh_.point(mesh_.target(mesh_.next(h))),
                &pd = mesh_.point(mesh_.target(mesh_.next(o)));
    const Vector n_old =
        CGAL::cross_product(pa - pb, pc - pb) + CGAL::cross_product(pb - pa, pd - pa);
    const Vector n1 = CGAL::cross_product(pc - pa, pd - pa);
    const Vector n2 = CGAL::cross_product(pb - pc, pd - pc);
    const double l1 = std::sqrt(n1.squared_length()), l2 = std::sqrt(n2.squared_length());
    const double lo = std::sqrt(n_old.squared_length());
    if (!(l1 > 0 && l2 > 0 && lo > 0)) return false;
    if (n1 * n_old < cos_max_turn_ * l1 * lo || n2 * n_old < cos_max_turn_ * l2 * lo) return false;
    if (!(n1 * n2 >= cos_max_turn_ * l1 * l2)) return false;
    const VertexIndex a = mesh_.target(h), b = mesh_.target(o);
    const VertexIndex c = mesh_.target(mesh_.next(h)), d = mesh_.target(mesh_.next(o));
    return keeps_folds_open({{b, a, c}, {a, b, d}}, {{a, c, d}, {c, b, d}}, Mesh::null_vertex(),
                            Point(0, 0, 0), {mesh_.face(h), mesh_.face(o)});
  }

  Vector vertex_normal(VertexIndex v) const {
    Vector n(0, 0, 0);
    for (FaceIndex f : mesh_.faces_around_target(mesh_.halfedge(v))) {
      if (f != Mesh::null_face()) n = n + face_normal(f, v, mesh_.point(v));
    }
    return unit(n);
  }

  /// True when `v` at the surface point `to` faces the way it did, and no way opposite to a
  /// neighbour's more than a deviation bound away, wherever another surface is near (its
  /// tolerance below the bound, see deviates()): a vertex moved past a rim onto the other face
  /// of a thin body, or a fold's other limb, would span the region.
  bool faces_like_its_neighbours(VertexIndex v, const Anchor& to) const {
    if (!(in_.options.max_deviation > 0)) return true;
    if (!near_another_surface(to.triangle) && !near_another_surface(anchor_[v].triangle)) {
      return true;
    }
    const Vector& n = normal_[to.triangle];
    if (n * normal_[anchor_[v].triangle] < cos_max_turn_) return false;
    for (VertexIndex w : mesh_.vertices_around_target(mesh_.halfedge(v))) {
      if (n * normal_[anchor_[w].triangle] < 0 &&
          CGAL::squared_distance(to.point, mesh_.point(w)) >=
              in_.options.max_deviation * in_.options.max_deviation) {
        return false;
      }
    }
    return true;
  }

  /// The truss: every edge a spring with rest length h; a movable vertex moves along the
  /// tangential part of its net force, then back onto the fine surface. Jacobi-style update.
  void relax() {
    std::vector<std::pair<VertexIndex, Anchor>> moves;
    for (VertexIndex v : mesh_.vertices()) {
      if (fixed_[v] || frozen_[v] || mesh_.is_border(v)) continue;
      const Point& p = mesh_.point(v);
      Vector force(0, 0, 0);
      for (VertexIndex w : mesh_.vertices_around_target(mesh_.halfedge(v))) {
        const Vector e = mesh_.point(w) - p;
        const double len = std::sqrt(e.squared_length());
        if (len <= 0) continue;
        const double rest = in_.size.at(CGAL::midpoint(p, mesh_.point(w)));
        force = force + e * ((len - rest) / len);
      }
      const Vector n = vertex_normal(v);
      force = force - n * (force * n);
      const Point moved = p + force * in_.options.spring_step;
      // Onto the fine surface, but not past a rim onto a part that faces the other way (the
      // other face of a thin body, a fold's other limb): the vertex would span the region.
      const auto projected = project_inside(moved, v);
      if (projected && faces_like_its_neighbours(v, *projected)) moves.emplace_back(v, *projected);
    }
    for (const auto& [v, to] : moves) {
      if (!move_keeps_orientation(v, to.point, true)) continue;
      const std::vector<FaceCorners> star = star_of(v);
      if (keeps_folds_open(star, star, v, to.point)) {
        mesh_.point(v) = to.point;
        anchor_[v] = to;
      }
    }
  }

  // --- output -----------------------------------------------------------------------------
  void export_result(PatchResult& out) const {
    std::map<VertexIndex, std::uint32_t> local;
    for (VertexIndex v : mesh_.vertices()) {
      if (fine_id_[v] != kNoFineVertex) continue;
      local[v] = static_cast<std::uint32_t>(out.points.size() / 3);
      const Point& p = mesh_.point(v);
      out.points.insert(out.points.end(), {p.x(), p.y(), p.z()});
    }
    for (FaceIndex f : mesh_.faces()) {
      for (VertexIndex v : mesh_.vertices_around_face(mesh_.halfedge(f))) {
        if (fine_id_[v] != kNoFineVertex) {
          out.corners.emplace_back(true, fine_id_[v]);
        } else {
          out.corners.emplace_back(false, local.at(v));
        }
      }
    }
  }

  const SharedInput& in_;
  const int own_plane_;
  Mesh mesh_;
  Mesh::Property_map<VertexIndex, std::uint32_t> fine_id_;
  Mesh::Property_map<VertexIndex, bool> fixed_;
  Mesh::Property_map<VertexIndex, Anchor> anchor_;
  Mesh::Property_map<VertexIndex, bool> frozen_;
  TriangleList surface_;
  std::vector<std::uint8_t> boundary_edges_;  // per surface_ triangle: bit k = edge (k, k+1)
  std::vector<double> tolerance_;             // per surface_ triangle: see deviates()
  std::vector<double> free_tolerance_;        // the same where no other surface is near
  std::vector<Vector> normal_;                // per surface_ triangle, unit
  double least_tolerance_ = 0;
  bool bound_everywhere_ = false;  // set once the curves are coarsened, see deviates()
  /// Per task vertex: the sibling patches (indices into SharedInput::sibling_curves) that
  /// hold it, sorted; empty off the curves.
  std::vector<std::vector<std::uint32_t>> vertex_siblings_;
  AabbTree tree_;
  double cos_max_turn_ = 0.5;
  const bool from_snapshot_;
};

}  // namespace

struct PatchSnapshots::Store {
  using Key = std::pair<std::uint32_t, std::uint32_t>;  // (patch, generation)
  std::mutex mutex;
  std::map<Key, std::shared_ptr<const Mesh>> meshes;
  std::size_t reused = 0;

  std::shared_ptr<const Mesh> find(Key key) {
    std::lock_guard<std::mutex> lock(mutex);
    const auto it = meshes.find(key);
    if (it == meshes.end()) return nullptr;
    ++reused;
    return it->second;
  }
  void put(Key key, std::shared_ptr<const Mesh> mesh) {
    std::lock_guard<std::mutex> lock(mutex);
    meshes.erase(meshes.lower_bound({key.first, 0}), meshes.lower_bound(key));  // stale ones
    meshes[key] = std::move(mesh);
  }
};

PatchSnapshots::PatchSnapshots() : store_(std::make_unique<Store>()) {}
PatchSnapshots::~PatchSnapshots() = default;

std::size_t PatchSnapshots::reused() const {
  std::lock_guard<std::mutex> lock(store_->mutex);
  return store_->reused;
}

PatchResult remesh_patch(const PatchTask& task, PatchSnapshots* snapshots) {
  const auto start = std::chrono::steady_clock::now();
  const auto vertex_curves = curves_by_vertex(task.network);
  const SizeSampler size{task.size, task.size ? nullptr : &task.size_window};
  const SharedInput in{task.fine,       task.network,       size,           task.options,
                       task.keep,       task.frozen,        task.clearance, vertex_curves,
                       task.box_extent, task.sibling_curves};
  std::vector<std::uint32_t> triangles(task.fine.triangle_count());
  std::iota(triangles.begin(), triangles.end(), 0u);
  const std::shared_ptr<const Mesh> snapshot =
      snapshots ? snapshots->store().find({task.patch, task.generation}) : nullptr;
  std::shared_ptr<const Mesh> made;
  PatchResult result;
  try {
    result = PatchRemesher(in, task.sides, triangles, snapshot.get())
                 .run(snapshots && !snapshot ? &made : nullptr);
  } catch (const SplitRunaway&) {
    // Where the remeshing runs away the fine patch is kept (every inner vertex frozen): it is
    // valid by construction; only its curves are coarsened like everywhere else.
    made.reset();
    std::vector<std::uint8_t> all_frozen(task.frozen.size(), 1);
    for (std::size_t v = 0; v < all_frozen.size(); ++v) {
      if (task.network.on_curve[v]) all_frozen[v] = task.frozen[v];
    }
    const SharedInput fallback{task.fine,       task.network,       size,           task.options,
                               task.keep,       all_frozen,         task.clearance, vertex_curves,
                               task.box_extent, task.sibling_curves};
    result = PatchRemesher(fallback, task.sides, triangles, nullptr).run(nullptr);
  }
  if (made) snapshots->store().put({task.patch, task.generation}, std::move(made));
  // Back to fine-complex numbering.
  for (auto& [is_fine, id] : result.corners) {
    if (is_fine) id = task.fine_vertex[id];
  }
  for (std::uint32_t& v : result.failed_curve_vertices) v = task.fine_vertex[v];
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace seistet::interfaces
