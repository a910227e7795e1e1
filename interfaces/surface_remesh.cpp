// SPDX-License-Identifier: AGPL-3.0-or-later
// The rounds of surface remeshing: remesh_complex, which hands each round's patches to a runner
// until the curves are settled, then assembles the sized complex, checks it and freezes the fine
// surface where it crosses or collapses. Split from this file by job: one patch's remeshing is
// in patch_remesher.cpp, its task in patch_tasks.cpp and their bytes in patch_wire.cpp.
#include "interfaces/surface_remesh.h"

#include <CGAL/box_intersection_d.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <numeric>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "core/errors.h"
#include "core/parallel.h"
#include "interfaces/surface_remesh_geometry.h"
#include "interfaces/surface_remesh_internal.h"

namespace seistet::interfaces {
namespace {

using detail::add_repair_zones;
using detail::curves_by_vertex;
using detail::curves_of_patches;
using detail::kNoFineVertex;
using detail::make_patch_task;
using detail::min_angle_cos;
using detail::Point;
using detail::RepairZone;
using detail::sibling_patches;
using detail::Vector;
using detail::WholeComplex;

CGAL::Bbox_3 bbox(const std::array<double, 6>& b) { return {b[0], b[1], b[2], b[3], b[4], b[5]}; }

double degrees_of(double cosine) { return std::acos(cosine) * (180.0 / M_PI); }

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  const std::size_t k = std::min(v.size() - 1, static_cast<std::size_t>(q * (v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

std::vector<PatchResult> run_threaded(const PatchRound& round, int threads) {
  std::vector<PatchResult> results(round.count);
  std::vector<std::size_t> order(round.count);
  std::iota(order.begin(), order.end(), 0);
  run_parallel(order, threads, [&](std::size_t k) {
    results[k] = remesh_patch(round.make_task(k), round.snapshots);
  });
  return results;
}

/// A runner's result must fit the complex before it is used: ids index arrays.
void check_result(const PatchResult& r, const SurfaceComplex& fine, const CurveNetwork& network,
                  const std::string& name) {
  const std::size_t own = r.points.size() / 3;
  bool ok = r.points.size() % 3 == 0 && r.corners.size() % 3 == 0;
  for (const auto& [is_fine, id] : r.corners) {
    ok = ok && (is_fine ? id < fine.vertex_count() && network.on_curve[id] : id < own);
  }
  for (std::uint32_t v : r.failed_curve_vertices) {
    ok = ok && v < fine.vertex_count() && network.on_curve[v];
  }
  if (!ok) throw MeshingError("surface remeshing: the result for " + name + " is inconsistent");
}

constexpr int kMaxRounds = 60;        ///< patch rounds in all (curve rounds and repairs)
constexpr int kMaxRepairRounds = 10;  ///< a zone grows twofold where crossings come back
constexpr std::size_t kMaxCrossings = 1 << 16;
/// Repair rounds for closed openings (RemeshOptions::min_wedge_deg); crossings have the others.
constexpr int kMaxWedgeRounds = 3;

using PatchList = std::vector<std::pair<SidePair, std::vector<std::uint32_t>>>;

/// The sized complex from the patch results. Canonical numbering: kept curve vertices by fine
/// index, then each patch's own vertices in patch order.
SurfaceComplex assemble_sized(const SurfaceComplex& fine, const CurveNetwork& network,
                              const std::vector<std::uint8_t>& keep, const PatchList& patches,
                              const std::vector<PatchResult>& results) {
  SurfaceComplex out;
  const std::vector<std::uint32_t> sized_id =
      detail::sized_ids_of_kept_curve_vertices(network, keep);
  for (std::uint32_t v = 0; v < fine.vertex_count(); ++v) {
    if (sized_id[v] == kNoFineVertex) continue;
    out.points.insert(out.points.end(), fine.points.begin() + 3 * v,
                      fine.points.begin() + 3 * v + 3);
  }
  for (std::size_t p = 0; p < patches.size(); ++p) {
    const auto base = static_cast<std::uint32_t>(out.vertex_count());
    const PatchResult& r = results[p];
    out.points.insert(out.points.end(), r.points.begin(), r.points.end());
    for (std::size_t c = 0; c < r.corners.size(); ++c) {
      const auto [is_fine, id] = r.corners[c];
      out.triangles.push_back(is_fine ? sized_id[id] : base + id);
      if (c % 3 == 2) out.sides.push_back(patches[p].first);
    }
  }
  return out;
}

/// Pairs of triangles that give one region the same directed edge: two patches that chose the
/// same chord between curve vertices, which coincide (sorted by triangle).
std::vector<TriangleIntersection> find_doubled_edges(const SurfaceComplex& c) {
  std::vector<std::array<std::uint32_t, 4>> directed;  // region, a, b, triangle
  for (std::uint32_t t = 0; t < c.triangle_count(); ++t) {
    for (const std::int32_t region : {c.sides[t].below, c.sides[t].above}) {
      if (region < 0) continue;
      for (int k = 0; k < 3; ++k) {
        std::uint32_t a = c.triangles[3 * t + k], b = c.triangles[3 * t + (k + 1) % 3];
        if (region == c.sides[t].above) std::swap(a, b);
        directed.push_back({static_cast<std::uint32_t>(region), a, b, t});
      }
    }
  }
  std::sort(directed.begin(), directed.end());
  std::vector<TriangleIntersection> out;
  for (std::size_t i = 0; i + 1 < directed.size(); ++i) {
    const auto &x = directed[i], &y = directed[i + 1];
    if (x[0] == y[0] && x[1] == y[1] && x[2] == y[2]) out.push_back({x[3], y[3], {0, 0, 0}});
  }
  return out;
}

/// The triangles of every region's closed shell that TetGen cannot mesh as meant (listed as
/// pairs (t, t)): one that encloses almost nothing (its volume below a thousandth of a
/// sphere's of the same area), a small body whose sized surface collapsed flat; and one turned
/// inside out, a small body whose sized surface folded through itself, so it looks like a cavity
/// (negative volume) but the region's winding number just beyond it, on its outer side, is -1
/// where a true cavity's is 0 (TetGen would carve the body away).
std::vector<TriangleIntersection> find_degenerate_shells(const SurfaceComplex& c) {
  // (region, triangle) records, outward for the region; shells by edges two records share.
  std::vector<std::pair<std::int32_t, std::uint32_t>> records;
  for (std::uint32_t t = 0; t < c.triangle_count(); ++t) {
    for (const std::int32_t region : {c.sides[t].below, c.sides[t].above}) {
      if (region >= 0) records.emplace_back(region, t);
    }
  }
  std::vector<std::uint32_t> parent(records.size());
  std::iota(parent.begin(), parent.end(), 0u);
  const auto find = [&](std::uint32_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  std::vector<std::array<std::uint32_t, 4>> edges;  // region, a, b, record
  for (std::uint32_t r = 0; r < records.size(); ++r) {
    const std::uint32_t* v = &c.triangles[3 * records[r].second];
    for (int k = 0; k < 3; ++k) {
      edges.push_back({static_cast<std::uint32_t>(records[r].first), std::min(v[k], v[(k + 1) % 3]),
                       std::max(v[k], v[(k + 1) % 3]), r});
    }
  }
  std::sort(edges.begin(), edges.end());
  for (std::size_t i = 0; i < edges.size();) {
    std::size_t j = i;
    while (j < edges.size() && edges[j][0] == edges[i][0] && edges[j][1] == edges[i][1] &&
           edges[j][2] == edges[i][2]) {
      ++j;
    }
    if (j - i == 2) parent[find(edges[i + 1][3])] = find(edges[i][3]);
    i = j;
  }
  std::vector<double> volume(records.size(), 0), area(records.size(), 0);
  std::vector<double> largest_area(records.size(), -1);
  std::vector<std::uint32_t> largest(records.size(), 0);  // per shell: its largest face's record
  for (std::uint32_t r = 0; r < records.size(); ++r) {
    const std::uint32_t* v = &c.triangles[3 * records[r].second];
    const Point a(c.points[3 * v[0]], c.points[3 * v[0] + 1], c.points[3 * v[0] + 2]);
    const Point b(c.points[3 * v[1]], c.points[3 * v[1] + 1], c.points[3 * v[1] + 2]);
    const Point d(c.points[3 * v[2]], c.points[3 * v[2] + 1], c.points[3 * v[2] + 2]);
    const Vector n = CGAL::cross_product(b - a, d - a);
    const double sign = records[r].first == c.sides[records[r].second].below ? 1 : -1;
    const std::uint32_t root = find(r);
    volume[root] += sign * ((a - CGAL::ORIGIN) * n) / 6;
    area[root] += 0.5 * std::sqrt(n.squared_length());
    if (n.squared_length() > largest_area[root])
      largest_area[root] = n.squared_length(), largest[root] = r;
  }
  // A probe just beyond each negative shell's largest face, on its outer side, against the
  // region's triangles (outward for it; gathered once per region).
  std::map<std::int32_t, std::vector<std::uint32_t>> outward;
  const auto outward_triangles = [&](std::int32_t region) -> const std::vector<std::uint32_t>& {
    auto [it, added] = outward.try_emplace(region);
    if (added) {
      for (const auto& [r, t] : records) {
        if (r != region) continue;
        const std::uint32_t* v = &c.triangles[3 * t];
        if (region == c.sides[t].below)
          it->second.insert(it->second.end(), {v[0], v[1], v[2]});
        else
          it->second.insert(it->second.end(), {v[0], v[2], v[1]});
      }
    }
    return it->second;
  };
  std::vector<char> inverted(records.size(), 0);
  for (std::uint32_t root = 0; root < records.size(); ++root) {
    if (find(root) != root || !(volume[root] < 0)) continue;
    const auto [region, t] = records[largest[root]];
    const std::uint32_t* v = &c.triangles[3 * t];
    const Point a(c.points[3 * v[0]], c.points[3 * v[0] + 1], c.points[3 * v[0] + 2]);
    const Point b(c.points[3 * v[1]], c.points[3 * v[1] + 1], c.points[3 * v[1] + 2]);
    const Point d(c.points[3 * v[2]], c.points[3 * v[2] + 1], c.points[3 * v[2] + 2]);
    Vector n = CGAL::cross_product(b - a, d - a);
    if (region == c.sides[t].above) n = -n;
    const double perimeter = std::sqrt((b - a).squared_length()) +
                             std::sqrt((d - b).squared_length()) +
                             std::sqrt((a - d).squared_length());
    // A hundredth of the face's inradius: nearer than any other face of a complex that does
    // not cross itself.
    const double step = 0.01 * std::sqrt(n.squared_length()) / perimeter;
    const Point probe = CGAL::centroid(a, b, d) + n * (step / std::sqrt(n.squared_length()));
    inverted[root] = winding_number(c.points, outward_triangles(region),
                                    {probe.x(), probe.y(), probe.z()}) < -0.5;
  }
  std::vector<TriangleIntersection> out;
  for (std::uint32_t r = 0; r < records.size(); ++r) {
    const std::uint32_t root = find(r);
    const double sphere = area[root] * std::sqrt(area[root] / M_PI) / 6;  // volume, same area
    // A lens 24 cells across and 2 thick has 0.36, a layer one node thick across a box 1000
    // nodes wide 0.004; a small body collapsed to one flat tet of 0.02 deg (random model 1128)
    // had 0.0005, and TetGen meshed it as a lone tet its neighbour did not see.
    if (std::abs(volume[root]) < 1e-3 * sphere || inverted[root]) {
      out.push_back({records[r].second, records[r].second, {0, 0, 0}});
    }
  }
  return out;
}

/// The smallest fine opening of a region along the curve between two kept vertices (a < b, by
/// their sized ids).
struct SpanOpening {
  std::uint32_t a = 0, b = 0;
  std::int32_t region = 0;
  double degrees = 360;
  bool operator<(const SpanOpening& o) const {
    return std::tie(a, b, region) < std::tie(o.a, o.b, o.region);
  }
};

/// The fine openings (region_wedges of the fine complex) gathered over each curve span between
/// kept vertices, sorted; the span's ends are named by their ids in the sized complex
/// (assemble_sized numbers the kept curve vertices first, in fine order).
std::vector<SpanOpening> fine_span_openings(const std::vector<RegionWedge>& fine_wedges,
                                            const CurveNetwork& network,
                                            const std::vector<std::uint8_t>& keep) {
  const std::vector<std::uint32_t> sized_id =
      detail::sized_ids_of_kept_curve_vertices(network, keep);
  std::vector<SpanOpening> spans, span;
  for (const auto& curve : network.curves) {
    std::uint32_t start = kNoFineVertex;
    for (std::size_t i = 0; i < curve.size(); ++i) {
      const std::uint32_t v = curve[i];
      if (i > 0 && start != kNoFineVertex) {
        const std::uint32_t lo = std::min(curve[i - 1], v), hi = std::max(curve[i - 1], v);
        auto it = std::lower_bound(
            fine_wedges.begin(), fine_wedges.end(), std::make_pair(lo, hi),
            [](const RegionWedge& w, const std::pair<std::uint32_t, std::uint32_t>& e) {
              return std::make_pair(w.a, w.b) < e;
            });
        for (; it != fine_wedges.end() && it->a == lo && it->b == hi; ++it) {
          auto found = std::find_if(span.begin(), span.end(),
                                    [&](const SpanOpening& o) { return o.region == it->region; });
          if (found == span.end()) found = span.insert(span.end(), {0, 0, it->region, 360});
          found->degrees = std::min(found->degrees, it->degrees);
        }
      }
      if (sized_id[v] == kNoFineVertex) continue;
      if (start != kNoFineVertex) {
        for (SpanOpening& o : span) {
          o.a = std::min(sized_id[start], sized_id[v]);
          o.b = std::max(sized_id[start], sized_id[v]);
          spans.push_back(o);
        }
      }
      span.clear();
      start = v;
    }
  }
  std::sort(spans.begin(), spans.end());
  return spans;
}

/// The sized curve chords where a region's opening (`sized_wedges`, region_wedges of `sized`)
/// is below `floor_deg` and more than a degree below the smallest fine one along the chord's
/// span (the remeshing closed it), each as the pair of triangles bounding the region there.
std::vector<TriangleIntersection> find_closed_wedges(const SurfaceComplex& sized,
                                                     const std::vector<RegionWedge>& sized_wedges,
                                                     const std::vector<SpanOpening>& spans,
                                                     double floor_deg) {
  std::vector<TriangleIntersection> out;
  if (!(floor_deg > 0)) return out;
  for (const RegionWedge& w : sized_wedges) {
    if (!(w.degrees < floor_deg)) continue;
    const SpanOpening key{w.a, w.b, w.region, 0};
    const auto it = std::lower_bound(spans.begin(), spans.end(), key);
    if (it == spans.end() || it->a != w.a || it->b != w.b || it->region != w.region) continue;
    if (!(w.degrees < it->degrees - 1)) continue;
    TriangleIntersection x{w.first, w.second, {0, 0, 0}};
    for (int k = 0; k < 3; ++k) {
      for (int j = 0; j < 3; ++j)
        x.at[j] += sized.points[3 * sized.triangles[3 * w.first + k] + j] / 3;
    }
    out.push_back(x);
  }
  return out;
}

/// What the sized complex may not hand on: crossing triangles, doubled edges, flat shells.
std::vector<TriangleIntersection> find_defects(const SurfaceComplex& sized) {
  std::vector<TriangleIntersection> found = find_self_intersections(sized, kMaxCrossings);
  for (const auto& more : {find_doubled_edges(sized), find_degenerate_shells(sized)}) {
    found.insert(found.end(), more.begin(), more.end());
  }
  return found;
}

/// The defects a change to a complex without any made: crossings of the `changed` triangles
/// (sorted), flat shells, doubled edges, and openings closed (find_closed_wedges over `spans`)
/// at a changed triangle.
std::vector<TriangleIntersection> defects_of_change(const SurfaceComplex& sized,
                                                    const std::vector<std::uint32_t>& changed,
                                                    const std::vector<SpanOpening>& spans,
                                                    const RemeshOptions& options) {
  std::vector<TriangleIntersection> defects = find_intersections_of(sized, changed, kMaxCrossings);
  for (const auto& more : {find_degenerate_shells(sized), find_doubled_edges(sized)})
    defects.insert(defects.end(), more.begin(), more.end());
  for (const TriangleIntersection& w :
       find_closed_wedges(sized, region_wedges(sized), spans, options.min_wedge_deg)) {
    if (std::binary_search(changed.begin(), changed.end(), w.first) ||
        std::binary_search(changed.begin(), changed.end(), w.second)) {
      defects.push_back(w);
    }
  }
  return defects;
}

/// collapse_curve_vertices on a complex without defects; where the collapses made defects
/// (crossings among the changed triangles, flat shells, doubled edges, or an opening closed at a
/// changed triangle), the collapses that changed those triangles are forbidden and the pass runs
/// again from the start (all of them, if that takes long). Frozen fine vertices (kept where
/// patches crossed) stay. Returns the number of curve vertices collapsed; `keep` loses them.
std::size_t collapse_curves_without_defects(SurfaceComplex& sized, const SurfaceComplex& fine,
                                            const CurveNetwork& network,
                                            std::vector<std::uint8_t>& keep,
                                            const std::vector<std::uint8_t>& frozen,
                                            const std::vector<float>& clearance,
                                            const std::vector<RegionWedge>& fine_wedges,
                                            const SizeField& size, const RemeshOptions& options) {
  if (!options.box_curve_collapses) return 0;
  const SurfaceComplex before = sized;
  const std::vector<std::uint8_t> keep_before = keep;
  std::vector<std::uint8_t> forbidden = frozen;
  constexpr int kRetries = 4;
  for (int pass = 0; pass <= kRetries; ++pass) {
    const detail::CurveCollapses done = detail::collapse_curve_vertices(
        sized, fine, network, keep, forbidden, clearance, size, options);
    if (done.collapsed.empty()) return 0;
    const std::vector<TriangleIntersection> defects = defects_of_change(
        sized, done.changed, fine_span_openings(fine_wedges, network, keep), options);
    if (defects.empty()) return done.collapsed.size();
    sized = before;
    keep = keep_before;
    if (pass == kRetries) return 0;
    bool blamed = false;
    for (const TriangleIntersection& d : defects) {
      for (const std::uint32_t t : {d.first, d.second}) {
        const auto it = std::lower_bound(done.changed.begin(), done.changed.end(), t);
        if (it == done.changed.end() || *it != t) continue;
        forbidden[done.changed_by[static_cast<std::size_t>(it - done.changed.begin())]] = 1;
        blamed = true;
      }
    }
    // A defect no changed triangle is part of (a shell or doubled edge elsewhere): no collapse.
    if (!blamed) return 0;
  }
  return 0;
}

/// improve_box_faces on a complex without defects (the box is the fine complex's extent),
/// undone altogether when it made one: crossings of the changed triangles, flat shells, doubled
/// edges, or an opening closed at a changed triangle. Returns the triangles changed.
std::size_t improve_box_faces_without_defects(SurfaceComplex& sized, const SurfaceComplex& fine,
                                              const std::vector<SpanOpening>& spans,
                                              const RemeshOptions& options) {
  if (options.box_face_sweeps <= 0 || fine.points.empty()) return 0;
  const SurfaceComplex before = sized;
  const std::vector<std::uint32_t> changed =
      detail::improve_box_faces(sized, detail::node_box(fine), options.box_face_sweeps);
  if (changed.empty()) return 0;
  if (!defects_of_change(sized, changed, spans, options).empty()) {
    sized = before;
    return 0;
  }
  return changed.size();
}

/// smooth_interface_vertices within half of the smallest deviation room the patches allow
/// (separation_floor times max_deviation) on a complex without defects; where it made defects,
/// the vertices of the changed triangles in them are frozen and it runs again from the start
/// (nothing is smoothed if that takes long). Returns the number of triangles changed.
std::size_t smooth_interfaces_without_defects(SurfaceComplex& sized, const SurfaceComplex& fine,
                                              const std::vector<SpanOpening>& spans,
                                              const RemeshOptions& options) {
  if (options.interface_smoothing_sweeps <= 0 || !(options.max_deviation > 0) ||
      fine.points.empty()) {
    return 0;
  }
  const double room = 0.5 * options.separation_floor * options.max_deviation;
  const std::array<double, 6> box = detail::node_box(fine);
  const SurfaceComplex before = sized;
  std::vector<std::uint8_t> frozen(sized.vertex_count(), 0);
  constexpr int kRetries = 4;
  for (int pass = 0; pass <= kRetries; ++pass) {
    const std::vector<std::uint32_t> changed = detail::smooth_interface_vertices(
        sized, box, room, options.interface_smoothing_sweeps, frozen);
    if (changed.empty()) return 0;
    const std::vector<TriangleIntersection> defects =
        defects_of_change(sized, changed, spans, options);
    if (defects.empty()) return changed.size();
    sized = before;
    bool blamed = false;
    for (const TriangleIntersection& d : defects) {
      for (const std::uint32_t t : {d.first, d.second}) {
        if (!std::binary_search(changed.begin(), changed.end(), t)) continue;
        for (int k = 0; k < 3; ++k) frozen[sized.triangles[3 * t + k]] = 1;
        blamed = true;
      }
    }
    // A defect no changed triangle is part of (a shell or doubled edge elsewhere): no smoothing.
    if (!blamed) return 0;
  }
  return 0;
}

/// slide_curve_vertices on a complex without defects, then the slides of the curve vertices of
/// triangles in any defect undone until none is left (all of them, if that takes long). Returns
/// the number of curve vertices that stay slid. Slides move vertices and change no connectivity,
/// so the only new defects can be crossings of the triangles around slid vertices, flat shells
/// and openings they close (find_closed_wedges over `spans`; those closed before do not count).
std::size_t slide_curves_without_defects(SurfaceComplex& sized, const SurfaceComplex& fine,
                                         const CurveNetwork& network,
                                         const std::vector<std::uint8_t>& keep,
                                         const std::vector<SpanOpening>& spans,
                                         const RemeshOptions& options) {
  if (options.curve_slide_sweeps <= 0) return 0;
  const std::vector<double> before = sized.points;
  const auto closed_wedges = [&] {
    return find_closed_wedges(sized, region_wedges(sized), spans, options.min_wedge_deg);
  };
  std::vector<std::pair<std::uint32_t, std::uint32_t>> closed_before;
  for (const TriangleIntersection& w : closed_wedges())
    closed_before.emplace_back(w.first, w.second);
  std::sort(closed_before.begin(), closed_before.end());
  auto slid = [&](std::uint32_t v) {
    return !std::equal(before.begin() + 3 * v, before.begin() + 3 * v + 3,
                       sized.points.begin() + 3 * v);
  };
  if (detail::slide_curve_vertices(sized, fine, network, keep, options.curve_slide_sweeps,
                                   options.max_deviation) == 0) {
    return 0;
  }
  constexpr int kUndoPasses = 4;
  for (int pass = 0;; ++pass) {
    std::vector<std::uint32_t> moved;
    for (std::uint32_t t = 0; t < sized.triangle_count(); ++t) {
      const std::uint32_t* v = &sized.triangles[3 * t];
      if (slid(v[0]) || slid(v[1]) || slid(v[2])) moved.push_back(t);
    }
    std::vector<TriangleIntersection> defects = find_intersections_of(sized, moved, kMaxCrossings);
    const std::vector<TriangleIntersection> flat = find_degenerate_shells(sized);
    defects.insert(defects.end(), flat.begin(), flat.end());
    for (const TriangleIntersection& w : closed_wedges()) {
      if (!std::binary_search(closed_before.begin(), closed_before.end(),
                              std::make_pair(w.first, w.second))) {
        defects.push_back(w);
      }
    }
    if (defects.empty()) break;
    if (pass == kUndoPasses) {
      sized.points = before;
      return 0;
    }
    for (const TriangleIntersection& d : defects) {
      for (std::uint32_t t : {d.first, d.second}) {
        for (int k = 0; k < 3; ++k) {
          const std::uint32_t v = sized.triangles[3 * t + k];
          if (slid(v)) {
            std::copy(before.begin() + 3 * v, before.begin() + 3 * v + 3,
                      sized.points.begin() + 3 * v);
          }
        }
      }
    }
  }
  std::size_t count = 0;
  for (std::uint32_t v = 0; v < sized.vertex_count(); ++v) count += slid(v);
  return count;
}

/// The fallback toward the fine surface where sized triangles cross: every fine vertex within
/// the zones from `first_zone` on (add_repair_zones) is frozen; a frozen curve vertex is also
/// kept (`newly_kept`), so every patch along that curve keeps it. Patches with a newly frozen
/// inner vertex are marked `dirty`. Returns false when nothing new could be frozen.
bool freeze_around(const std::vector<RepairZone>& zones, std::size_t first_zone,
                   const SurfaceComplex& fine, const CurveNetwork& network,
                   const std::vector<std::uint32_t>& vertex_patch,
                   std::vector<std::uint8_t>& frozen, std::vector<std::uint32_t>& newly_kept,
                   std::vector<char>& dirty) {
  using Box = CGAL::Box_intersection_d::Box_with_info_d<double, 3, std::uint32_t>;
  std::vector<Box> new_zones;
  new_zones.reserve(zones.size() - first_zone);
  for (std::size_t z = first_zone; z < zones.size(); ++z)
    new_zones.emplace_back(bbox(zones[z].box), 0u);
  std::vector<Box> vertices;
  vertices.reserve(fine.vertex_count());
  for (std::uint32_t v = 0; v < fine.vertex_count(); ++v) {
    if (frozen[v]) continue;
    const double* q = &fine.points[3 * v];
    vertices.emplace_back(CGAL::Bbox_3(q[0], q[1], q[2], q[0], q[1], q[2]), v);
  }
  std::vector<std::uint32_t> hit;
  CGAL::box_intersection_d(vertices.begin(), vertices.end(), new_zones.begin(), new_zones.end(),
                           [&](const Box& v, const Box&) { hit.push_back(v.info()); });
  std::sort(hit.begin(), hit.end());
  hit.erase(std::unique(hit.begin(), hit.end()), hit.end());
  for (std::uint32_t v : hit) {
    frozen[v] = 1;
    if (network.on_curve[v]) {
      newly_kept.push_back(v);
    } else if (vertex_patch[v] != kNoFineVertex) {
      dirty[vertex_patch[v]] = 1;
    }
  }
  return !hit.empty();
}

}  // namespace

SurfaceComplex remesh_complex(const SurfaceComplex& fine, const CurveNetwork& network,
                              const SizeField& size, const RemeshOptions& options,
                              RemeshStats* stats, const PatchRunner& runner) {
  // Patches: triangle lists per SidePair, in SidePair order.
  std::map<SidePair, std::vector<std::uint32_t>> patch_map;
  for (std::uint32_t t = 0; t < fine.triangle_count(); ++t) patch_map[fine.sides[t]].push_back(t);
  detail::PatchList patches(patch_map.begin(), patch_map.end());
  patch_map.clear();

  std::vector<std::uint8_t> keep = resample_curves(fine, network, size, {});
  std::vector<PatchResult> results(patches.size());
  const auto vertex_curves = curves_by_vertex(network);
  std::array<double, 3> box_extent{0, 0, 0};
  for (std::size_t i = 0; i < fine.points.size(); ++i) {
    box_extent[i % 3] = std::max(box_extent[i % 3], fine.points[i]);
  }
  // The curve vertices of each patch: what its task needs, and which patches a newly kept
  // vertex affects.
  std::vector<std::vector<std::uint32_t>> patch_curve_vertices(patches.size());
  for (std::size_t p = 0; p < patches.size(); ++p) {
    auto& list = patch_curve_vertices[p];
    for (std::uint32_t t : patches[p].second) {
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t v = fine.triangles[3 * t + k];
        if (network.on_curve[v]) list.push_back(v);
      }
    }
    std::sort(list.begin(), list.end());
    list.erase(std::unique(list.begin(), list.end()), list.end());
  }
  // Each patch's siblings and their curves: what its task needs so that it cannot pinch a
  // region flat (PatchTask::sibling_curves).
  const auto patch_curves = curves_of_patches(fine, network, patches);
  const auto siblings = sibling_patches(patches);
  // Where fine vertices are frozen (see freeze_around); the generation of each patch's set.
  std::vector<std::uint8_t> frozen(fine.vertex_count(), 0);
  std::vector<std::uint32_t> generation(patches.size(), 0);
  std::vector<std::uint32_t> vertex_patch(fine.vertex_count(), kNoFineVertex);  // inner vertices
  for (std::size_t p = 0; p < patches.size(); ++p) {
    for (std::uint32_t t : patches[p].second) {
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t v = fine.triangles[3 * t + k];
        if (!network.on_curve[v]) vertex_patch[v] = static_cast<std::uint32_t>(p);
      }
    }
  }
  // The room between fine surfaces, where it is less than what the deviation bound allows
  // (along the coarsest axis, RemeshOptions::deviation_axis_scale): two rings of fine edges
  // (about two grid spacings) around a vertex are its own surface.
  const auto& scale = options.deviation_axis_scale;
  const double largest_bound =
      options.max_deviation * std::max({1.0, scale[0], scale[1], scale[2]});
  const std::vector<float> clearance =
      options.max_deviation > 0 && options.separation > 0
          ? surface_clearance(fine, largest_bound / options.separation, 2, options.threads)
          : std::vector<float>{};
  std::vector<char> dirty(patches.size(), 1);
  PatchSnapshots snapshots;  // for the patches this process remeshes again in a later round
  double patch_seconds = 0, critical_seconds = 0;
  int round = 0, repair_round = 0, crossing_round = 0;
  // Openings of regions at the fine curves, and how often closed sized ones were repaired.
  const std::vector<RegionWedge> fine_wedges = region_wedges(fine);
  int wedge_rounds = 0;
  std::size_t closed_wedges_repaired = 0;
  std::vector<RepairZone> repair_zones;
  SurfaceComplex out;
  std::vector<TriangleIntersection> crossings;
  for (;; ++round) {
    const WholeComplex whole{fine,          network,    size,         options,
                             keep,          frozen,     clearance,    generation,
                             vertex_curves, box_extent, patch_curves, siblings};
    // Patches are independent: the pending ones go to the runner largest first, and results
    // land by patch index, so they do not depend on where or in which order they ran.
    std::vector<std::size_t> pending;
    for (std::size_t p = 0; p < patches.size(); ++p) {
      if (dirty[p]) pending.push_back(p);
    }
    std::stable_sort(pending.begin(), pending.end(), [&](std::size_t a, std::size_t b) {
      return patches[a].second.size() > patches[b].second.size();
    });
    PatchRound patch_round;
    patch_round.count = pending.size();
    patch_round.patches.assign(pending.begin(), pending.end());
    patch_round.snapshots = &snapshots;
    patch_round.make_task = [&](std::size_t k) {
      const std::size_t p = pending[k];
      return make_patch_task(whole, static_cast<std::uint32_t>(p), patches[p].first,
                             patches[p].second, patch_curve_vertices[p]);
    };
    patch_round.name = [&](std::size_t k) {
      const SidePair sides = patches[pending[k]].first;
      return "interface patch " + std::to_string(pending[k]) + " (between " +
             std::to_string(sides.below) + " and " + std::to_string(sides.above) + ")";
    };
    std::vector<PatchResult> round_results =
        runner ? runner(patch_round) : run_threaded(patch_round, options.threads);
    if (round_results.size() != pending.size()) {
      throw MeshingError("surface remeshing: a round returned " +
                         std::to_string(round_results.size()) + " results for " +
                         std::to_string(pending.size()) + " patches");
    }
    double slowest = 0;
    for (std::size_t k = 0; k < pending.size(); ++k) {
      check_result(round_results[k], fine, network, patch_round.name(k));
      patch_seconds += round_results[k].seconds;
      slowest = std::max(slowest, round_results[k].seconds);
      results[pending[k]] = std::move(round_results[k]);
    }
    critical_seconds += slowest;

    // Newly kept curve vertices; only the patches that hold one are redone.
    std::vector<std::uint32_t> newly_kept;
    for (std::size_t p : pending) {
      for (std::uint32_t u : results[p].failed_curve_vertices) newly_kept.push_back(u);
    }
    std::fill(dirty.begin(), dirty.end(), 0);
    bool repairing = false;
    if (newly_kept.empty()) {
      // The curves are settled: the patches fit together; check that they do not cross, then
      // that they closed no opening.
      out = assemble_sized(fine, network, keep, patches, results);
      crossings = find_defects(out);
      std::vector<TriangleIntersection> to_repair = crossings;
      if (crossings.empty() && wedge_rounds < kMaxWedgeRounds) {
        to_repair = find_closed_wedges(out, region_wedges(out),
                                       fine_span_openings(fine_wedges, network, keep),
                                       options.min_wedge_deg);
        closed_wedges_repaired += to_repair.size();
        wedge_rounds += !to_repair.empty();
      }
      if (to_repair.empty() || repair_round == kMaxRepairRounds) break;
      const std::size_t first_zone = repair_zones.size();
      add_repair_zones(out, to_repair, repair_zones);
      if (!freeze_around(repair_zones, first_zone, fine, network, vertex_patch, frozen, newly_kept,
                         dirty)) {
        break;  // the fine complex itself crosses here: nothing finer to fall back to
      }
      ++repair_round;
      crossing_round += !crossings.empty();
      repairing = true;
    }
    for (std::uint32_t u : newly_kept) keep[u] = 1;
    std::sort(newly_kept.begin(), newly_kept.end());
    for (std::size_t p = 0; p < patches.size(); ++p) {
      const bool touched = std::any_of(
          patch_curve_vertices[p].begin(), patch_curve_vertices[p].end(), [&](std::uint32_t v) {
            return std::binary_search(newly_kept.begin(), newly_kept.end(), v);
          });
      // Frozen vertices change the rounds before the curves: older snapshots no longer apply.
      if (repairing && (touched || dirty[p])) ++generation[p];
      dirty[p] = dirty[p] || touched;
    }
    if (round >= kMaxRounds) {
      throw MeshingError("surface remeshing: curve coarsening and repair did not converge");
    }
  }
  const std::size_t collapsed =
      crossings.empty() ? collapse_curves_without_defects(out, fine, network, keep, frozen,
                                                          clearance, fine_wedges, size, options)
                        : 0;
  const std::vector<SpanOpening> spans = fine_span_openings(fine_wedges, network, keep);
  const std::size_t slid =
      crossings.empty() ? slide_curves_without_defects(out, fine, network, keep, spans, options)
                        : 0;
  const std::size_t interface_triangles =
      crossings.empty() ? smooth_interfaces_without_defects(out, fine, spans, options) : 0;
  const std::size_t box_face_triangles =
      crossings.empty() ? improve_box_faces_without_defects(out, fine, spans, options) : 0;
  std::size_t kept_count = 0;
  for (std::uint32_t v = 0; v < fine.vertex_count(); ++v)
    kept_count += keep[v] && network.on_curve[v];

  if (stats) {
    stats->repair_rounds = repair_round;
    stats->crossing_repair_rounds = crossing_round;
    stats->frozen_vertices = static_cast<std::size_t>(
        std::count_if(frozen.begin(), frozen.end(), [](std::uint8_t f) { return f != 0; }));
    if (crossings.size() > 4) crossings.resize(4);
    stats->intersections = std::move(crossings);
    stats->patches = patches.size();
    stats->curves = network.curves.size();
    stats->curve_vertices_kept = kept_count;
    stats->curve_rounds = round + 1;
    stats->curve_vertices_slid = slid;
    stats->curve_vertices_collapsed = collapsed;
    stats->box_face_triangles_improved = box_face_triangles;
    stats->interface_triangles_smoothed = interface_triangles;
    stats->closed_wedges_repaired = closed_wedges_repaired;
    const std::vector<RegionWedge> sized_wedges = region_wedges(out);
    stats->closed_wedges_left =
        find_closed_wedges(out, sized_wedges, spans, options.min_wedge_deg).size();
    for (const RegionWedge& w : fine_wedges)
      stats->min_fine_opening_deg = std::min(stats->min_fine_opening_deg, w.degrees);
    for (const RegionWedge& w : sized_wedges)
      stats->min_sized_opening_deg = std::min(stats->min_sized_opening_deg, w.degrees);
    stats->patch_seconds = patch_seconds;
    stats->patch_critical_seconds = critical_seconds;
    double min_angle = 180, sum = 0;
    std::vector<double> ratios;
    for (std::size_t t = 0; t < out.triangle_count(); ++t) {
      const double* p[3];
      for (int k = 0; k < 3; ++k) p[k] = &out.points[3 * out.triangles[3 * t + k]];
      const double a = degrees_of(min_angle_cos(Point(p[0][0], p[0][1], p[0][2]),
                                                Point(p[1][0], p[1][1], p[1][2]),
                                                Point(p[2][0], p[2][1], p[2][2])));
      if (a < min_angle) {
        min_angle = a;
        for (int j = 0; j < 3; ++j) stats->worst_triangle_at[j] = (p[0][j] + p[1][j] + p[2][j]) / 3;
        stats->worst_triangle_sides = out.sides[t];
      }
      stats->triangles_below_20_deg += a < 20;
      sum += a;
      for (int k = 0; k < 3; ++k) {
        const double* q = p[(k + 1) % 3];
        double mid[3], len2 = 0;
        for (int j = 0; j < 3; ++j) {
          mid[j] = 0.5 * (p[k][j] + q[j]);
          len2 += (q[j] - p[k][j]) * (q[j] - p[k][j]);
        }
        double h;
        size.size_at(mid, 1, &h);
        ratios.push_back(std::sqrt(len2) / h);
      }
    }
    stats->min_angle_deg = out.triangle_count() ? min_angle : 0;
    stats->mean_min_angle_deg = out.triangle_count() ? sum / out.triangle_count() : 0;
    stats->edge_ratio_p05 = percentile(ratios, 0.05);
    stats->edge_ratio_p50 = percentile(ratios, 0.50);
    stats->edge_ratio_p95 = percentile(ratios, 0.95);
  }
  return out;
}

namespace detail {

std::vector<std::uint32_t> sized_ids_of_kept_curve_vertices(const CurveNetwork& network,
                                                            const std::vector<std::uint8_t>& keep) {
  std::vector<std::uint32_t> sized_id(keep.size(), kNoFineVertex);
  std::uint32_t next = 0;
  for (std::uint32_t v = 0; v < keep.size(); ++v) {
    if (keep[v] && network.on_curve[v]) sized_id[v] = next++;
  }
  return sized_id;
}

void add_repair_zones(const SurfaceComplex& sized,
                      const std::vector<TriangleIntersection>& crossings,
                      std::vector<RepairZone>& zones) {
  using Box = CGAL::Box_intersection_d::Box_with_info_d<double, 3, std::uint32_t>;
  std::vector<Box> places;  // the crossing pairs' bounding boxes
  std::vector<double> longest(crossings.size(), 0);
  places.reserve(crossings.size());
  for (std::size_t i = 0; i < crossings.size(); ++i) {
    CGAL::Bbox_3 around;
    for (const std::uint32_t t : {crossings[i].first, crossings[i].second}) {
      for (int k = 0; k < 3; ++k) {
        const double* a = &sized.points[3 * sized.triangles[3 * t + k]];
        const double* b = &sized.points[3 * sized.triangles[3 * t + (k + 1) % 3]];
        longest[i] = std::max(
            longest[i], std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                                  (a[2] - b[2]) * (a[2] - b[2])));
        around += CGAL::Bbox_3(a[0], a[1], a[2], a[0], a[1], a[2]);
      }
    }
    places.emplace_back(around, static_cast<std::uint32_t>(i));
  }
  std::vector<int> level(crossings.size(), 0);
  std::vector<Box> before;
  before.reserve(zones.size());
  for (std::size_t z = 0; z < zones.size(); ++z)
    before.emplace_back(bbox(zones[z].box), static_cast<std::uint32_t>(z));
  std::vector<Box> queries = places;  // box_intersection_d reorders its ranges
  CGAL::box_intersection_d(queries.begin(), queries.end(), before.begin(), before.end(),
                           [&](const Box& place, const Box& zone) {
                             int& l = level[place.info()];
                             l = std::max(l, zones[zone.info()].level + 1);
                           });
  for (std::size_t i = 0; i < crossings.size(); ++i) {
    const double margin = std::ldexp(longest[i], level[i]);
    const CGAL::Bbox_3& b = places[i].bbox();
    zones.push_back({{b.xmin() - margin, b.ymin() - margin, b.zmin() - margin, b.xmax() + margin,
                      b.ymax() + margin, b.zmax() + margin},
                     level[i]});
  }
}

}  // namespace detail

}  // namespace seistet::interfaces
