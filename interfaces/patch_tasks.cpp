// SPDX-License-Identifier: AGPL-3.0-or-later
// Task extraction: the self-contained PatchTask of one patch, cut out of the whole complex and
// renumbered in fine-index order, and the lookup of the curves through each vertex that it is
// cut with. Split from surface_remesh.cpp; index bookkeeping only, so no CGAL.
#include <algorithm>
#include <array>
#include <cstdint>
#include <utility>
#include <vector>

#include "interfaces/surface_remesh_internal.h"

namespace seistet::interfaces::detail {

std::vector<std::pair<std::uint32_t, std::uint32_t>> curves_by_vertex(const CurveNetwork& network) {
  std::vector<std::pair<std::uint32_t, std::uint32_t>> vertex_curves;
  for (std::uint32_t c = 0; c < network.curves.size(); ++c) {
    for (std::uint32_t v : network.curves[c]) vertex_curves.emplace_back(v, c);
  }
  std::sort(vertex_curves.begin(), vertex_curves.end());
  vertex_curves.erase(std::unique(vertex_curves.begin(), vertex_curves.end()), vertex_curves.end());
  return vertex_curves;
}

std::vector<std::vector<std::uint32_t>> curves_of_patches(const SurfaceComplex& fine,
                                                          const CurveNetwork& network,
                                                          const PatchList& patches) {
  using Edge = std::array<std::uint32_t, 3>;  // sorted ends, curve
  std::vector<Edge> curve_edges;
  for (std::uint32_t c = 0; c < network.curves.size(); ++c) {
    const auto& chain = network.curves[c];
    for (std::size_t i = 0; i + 1 < chain.size(); ++i) {
      curve_edges.push_back(
          {std::min(chain[i], chain[i + 1]), std::max(chain[i], chain[i + 1]), c});
    }
  }
  std::sort(curve_edges.begin(), curve_edges.end());
  std::vector<std::vector<std::uint32_t>> out(patches.size());
  for (std::size_t p = 0; p < patches.size(); ++p) {
    for (std::uint32_t t : patches[p].second) {
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t a = fine.triangles[3 * t + k], b = fine.triangles[3 * t + (k + 1) % 3];
        if (!network.on_curve[a] || !network.on_curve[b]) continue;
        const Edge lo{std::min(a, b), std::max(a, b), 0};
        for (auto it = std::lower_bound(curve_edges.begin(), curve_edges.end(), lo);
             it != curve_edges.end() && (*it)[0] == lo[0] && (*it)[1] == lo[1]; ++it) {
          out[p].push_back((*it)[2]);
        }
      }
    }
    std::sort(out[p].begin(), out[p].end());
    out[p].erase(std::unique(out[p].begin(), out[p].end()), out[p].end());
  }
  return out;
}

std::vector<std::vector<std::uint32_t>> sibling_patches(const PatchList& patches) {
  std::vector<std::pair<std::int32_t, std::uint32_t>> by_region;  // (region, patch)
  for (std::uint32_t p = 0; p < patches.size(); ++p) {
    for (const std::int32_t region : {patches[p].first.below, patches[p].first.above}) {
      if (region >= 0) by_region.emplace_back(region, p);
    }
  }
  std::sort(by_region.begin(), by_region.end());
  std::vector<std::vector<std::uint32_t>> out(patches.size());
  for (std::size_t first = 0; first < by_region.size();) {
    std::size_t last = first;
    while (last < by_region.size() && by_region[last].first == by_region[first].first) ++last;
    for (std::size_t i = first; i < last; ++i) {
      for (std::size_t j = first; j < last; ++j) {
        if (i != j) out[by_region[i].second].push_back(by_region[j].second);
      }
    }
    first = last;
  }
  for (auto& list : out) {
    std::sort(list.begin(), list.end());
    list.erase(std::unique(list.begin(), list.end()), list.end());
  }
  return out;
}

PatchTask make_patch_task(const WholeComplex& whole, std::uint32_t patch, SidePair sides,
                          const std::vector<std::uint32_t>& triangles,
                          const std::vector<std::uint32_t>& curve_vertices) {
  const SurfaceComplex& fine = whole.fine;
  PatchTask task;
  task.patch = patch;
  task.sides = sides;
  task.generation = whole.generation[patch];
  task.box_extent = whole.box_extent;
  task.options = whole.options;
  task.size = &whole.size;
  // Every curve through a curve vertex of the patch, in curve order.
  using Entry = std::pair<std::uint32_t, std::uint32_t>;
  std::vector<std::uint32_t> curves;
  for (std::uint32_t v : curve_vertices) {
    const auto range =
        std::equal_range(whole.vertex_curves.begin(), whole.vertex_curves.end(), Entry{v, 0},
                         [](const Entry& a, const Entry& b) { return a.first < b.first; });
    for (auto it = range.first; it != range.second; ++it) curves.push_back(it->second);
  }
  std::sort(curves.begin(), curves.end());
  curves.erase(std::unique(curves.begin(), curves.end()), curves.end());
  // Local index per fine vertex, through a dense table (a binary search per triangle corner
  // cost a tenth of the surface stage). It is kept per thread and only the entries a task set
  // are cleared, so a task costs its own size, not the complex's.
  thread_local std::vector<std::uint32_t> local_of;
  local_of.resize(std::max(local_of.size(), fine.vertex_count()), kNoFineVertex);
  std::vector<std::uint32_t>& ids = task.fine_vertex;
  struct ClearOnExit {  // also when an allocation fails half-way
    std::vector<std::uint32_t>& table;
    const std::vector<std::uint32_t>& set;
    ~ClearOnExit() {
      for (std::uint32_t v : set) table[v] = kNoFineVertex;
    }
  } clear_on_exit{local_of, ids};
  const auto add = [&](std::uint32_t v) {
    if (local_of[v] == kNoFineVertex) {
      local_of[v] = 0;
      ids.push_back(v);
    }
  };
  for (std::uint32_t t : triangles) {
    for (int k = 0; k < 3; ++k) add(fine.triangles[3 * t + k]);
  }
  for (std::uint32_t c : curves) {
    for (std::uint32_t v : whole.network.curves[c]) add(v);
  }
  std::sort(ids.begin(), ids.end());
  for (std::uint32_t i = 0; i < ids.size(); ++i) local_of[ids[i]] = i;
  const auto local = [&](std::uint32_t v) { return local_of[v]; };
  task.fine.points.reserve(3 * ids.size());
  task.network.on_curve.reserve(ids.size());
  task.keep.reserve(ids.size());
  task.frozen.reserve(ids.size());
  task.clearance.reserve(whole.clearance.empty() ? 0 : ids.size());
  for (std::uint32_t v : ids) {
    task.frozen.push_back(whole.frozen[v]);
    if (!whole.clearance.empty()) task.clearance.push_back(whole.clearance[v]);
    task.fine.points.insert(task.fine.points.end(), fine.points.begin() + 3 * v,
                            fine.points.begin() + 3 * v + 3);
    task.network.on_curve.push_back(whole.network.on_curve[v]);
    task.keep.push_back(whole.keep[v]);
  }
  task.fine.triangles.reserve(3 * triangles.size());
  for (std::uint32_t t : triangles) {
    for (int k = 0; k < 3; ++k) task.fine.triangles.push_back(local(fine.triangles[3 * t + k]));
  }
  task.fine.sides.assign(triangles.size(), sides);
  for (std::uint32_t c : curves) {
    std::vector<std::uint32_t> chain;
    chain.reserve(whole.network.curves[c].size());
    for (std::uint32_t v : whole.network.curves[c]) chain.push_back(local(v));
    task.network.curves.push_back(std::move(chain));
  }
  // Each sibling's bounding curves among the task's curves (by their index there).
  for (std::uint32_t q : whole.siblings[patch]) {
    std::vector<std::uint32_t> shared;
    for (std::uint32_t c : whole.patch_curves[q]) {
      const auto it = std::lower_bound(curves.begin(), curves.end(), c);
      if (it != curves.end() && *it == c) {
        shared.push_back(static_cast<std::uint32_t>(it - curves.begin()));
      }
    }
    if (!shared.empty()) task.sibling_curves.push_back(std::move(shared));
  }
  // The feature edges between the task's vertices (those the remesher can ask about).
  const auto& edges = whole.network.edges;
  for (std::uint32_t a : ids) {
    if (!whole.network.on_curve[a]) continue;
    for (auto it = std::lower_bound(edges.begin(), edges.end(), std::array<std::uint32_t, 2>{a, 0});
         it != edges.end() && (*it)[0] == a; ++it) {
      if (local_of[(*it)[1]] != kNoFineVertex) {
        task.network.edges.push_back({local(a), local((*it)[1])});
      }
    }
  }
  return task;
}

}  // namespace seistet::interfaces::detail
