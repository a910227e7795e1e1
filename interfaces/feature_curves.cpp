// SPDX-License-Identifier: AGPL-3.0-or-later
#include "interfaces/feature_curves.h"

#include <algorithm>
#include <cmath>
#include <map>

namespace seistet::interfaces {
namespace {

double distance(const SurfaceComplex& c, std::uint32_t a, std::uint32_t b) {
  double s = 0;
  for (int k = 0; k < 3; ++k) {
    const double d = c.points[3 * a + k] - c.points[3 * b + k];
    s += d * d;
  }
  return std::sqrt(s);
}

}  // namespace

CurveNetwork trace_feature_curves(const SurfaceComplex& fine) {
  const std::vector<FeatureEdge> edges = classify_feature_edges(fine);
  const std::size_t nv = fine.vertex_count();
  // Adjacency as (neighbour, edge index), sorted for determinism.
  std::vector<std::vector<std::pair<std::uint32_t, std::uint32_t>>> adjacent(nv);
  for (std::uint32_t e = 0; e < edges.size(); ++e) {
    adjacent[edges[e].a].push_back({edges[e].b, e});
    adjacent[edges[e].b].push_back({edges[e].a, e});
  }
  CurveNetwork network;
  network.edges.reserve(edges.size());
  for (const FeatureEdge& e : edges) network.edges.push_back({e.a, e.b});
  network.on_curve.assign(nv, 0);
  std::vector<std::uint8_t> is_corner(nv, 0);
  for (std::size_t v = 0; v < nv; ++v) {
    if (adjacent[v].empty()) continue;
    network.on_curve[v] = 1;
    std::sort(adjacent[v].begin(), adjacent[v].end());
    is_corner[v] = adjacent[v].size() != 2 ||
                   edges[adjacent[v][0].second].signature != edges[adjacent[v][1].second].signature;
  }
  std::vector<std::uint8_t> edge_used(edges.size(), 0);
  auto walk = [&](std::uint32_t start, std::uint32_t first_edge) {
    std::vector<std::uint32_t> chain{start};
    std::uint32_t v = start, e = first_edge;
    while (true) {
      edge_used[e] = 1;
      v = edges[e].a == v ? edges[e].b : edges[e].a;
      chain.push_back(v);
      if (is_corner[v] || v == start) break;
      const auto& adj = adjacent[v];
      e = adj[0].second == e ? adj[1].second : adj[0].second;
    }
    network.curves.push_back(std::move(chain));
  };
  for (std::uint32_t v = 0; v < nv; ++v) {
    if (!is_corner[v]) continue;
    for (const auto& [w, e] : adjacent[v]) {
      if (!edge_used[e]) walk(v, e);
    }
  }
  for (std::uint32_t v = 0; v < nv; ++v) {  // closed loops: start at their smallest vertex
    for (const auto& [w, e] : adjacent[v]) {
      if (!edge_used[e]) walk(v, e);
    }
  }
  return network;
}

std::vector<std::uint8_t> resample_curves(const SurfaceComplex& fine, const CurveNetwork& network,
                                          const SizeField& size, std::vector<std::uint8_t> keep) {
  keep.resize(fine.vertex_count(), 0);
  // Curves sharing both ends: each must keep an interior vertex.
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> curves_per_ends;
  auto ends_of = [](const std::vector<std::uint32_t>& c) {
    return std::minmax(c.front(), c.back());
  };
  for (const auto& c : network.curves) ++curves_per_ends[ends_of(c)];

  for (const auto& chain : network.curves) {
    keep[chain.front()] = keep[chain.back()] = 1;
    const std::size_t m = chain.size();
    // Normalised length: integral of ds / h, midpoint rule per fine edge.
    std::vector<double> s(m, 0.0);
    for (std::size_t i = 1; i < m; ++i) {
      double mid[3];
      for (int k = 0; k < 3; ++k) {
        mid[k] = 0.5 * (fine.points[3 * chain[i - 1] + k] + fine.points[3 * chain[i] + k]);
      }
      double h;
      size.size_at(mid, 1, &h);
      s[i] = s[i - 1] + distance(fine, chain[i - 1], chain[i]) / h;
    }
    const bool closed = chain.front() == chain.back();
    const bool shares_ends = curves_per_ends[ends_of(chain)] > 1;
    long segments = std::max(1L, std::lround(s.back()));
    if (closed) segments = std::max(segments, 3L);
    if (shares_ends) segments = std::max(segments, 2L);
    std::size_t i = 1;
    for (long k = 1; k < segments; ++k) {
      const double goal = s.back() * static_cast<double>(k) / segments;
      while (i + 1 < m - 1 && s[i + 1] <= goal) ++i;
      std::size_t best = i;
      if (i + 1 < m - 1 && std::abs(s[i + 1] - goal) < std::abs(s[i] - goal)) best = i + 1;
      if (best >= 1 && best < m - 1) keep[chain[best]] = 1;
    }
  }
  return keep;
}

}  // namespace seistet::interfaces
