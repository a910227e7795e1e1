// SPDX-License-Identifier: AGPL-3.0-or-later
// Topological improvement after TetGen: edge removal and 2-3 flips inside a subdomain.
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <map>
#include <set>
#include <vector>

#include "core/vec3.h"
#include "subdomain/subdomain.h"

namespace seistet::subdomain {
namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Tet = std::array<std::uint32_t, 4>;
constexpr std::int64_t kNoTet = -1;

// The face of a tet opposite corner k, as its three corners.
std::array<std::uint32_t, 3> face_opposite(const Tet& t, int k) {
  return sorted_face(t[(k + 1) % 4], t[(k + 2) % 4], t[(k + 3) % 4]);
}

// One operation: the tets it removes and the (positively oriented) tets it makes.
struct Retriangulation {
  std::vector<std::size_t> removed;
  std::vector<Tet> made;
  double worst_cosine = 1;  // the largest smallest-dihedral cosine among `made`
};

class FlipImprover {
 public:
  FlipImprover(const std::vector<double>& boundary_points,
               const std::vector<std::uint32_t>& boundary_triangles,
               const std::vector<double>& interior_points, std::vector<std::uint32_t>& tets,
               const SizeLookup& velocity, const FlipOptions& options)
      : boundary_(boundary_points),
        interior_(interior_points),
        tets_out_(tets),
        velocity_(velocity),
        options_(options),
        nb_(boundary_points.size() / 3) {
    const std::size_t nv = nb_ + interior_.size() / 3;
    stiffness_.assign(nv, 0);
    mass_.assign(nv, 0);
    for (std::size_t f = 0; f + 2 < boundary_triangles.size(); f += 3) {
      constrained_.push_back(
          sorted_face(boundary_triangles[f], boundary_triangles[f + 1], boundary_triangles[f + 2]));
    }
    std::sort(constrained_.begin(), constrained_.end());
    const std::size_t nt = tets_out_.size() / 4;
    tets_.resize(nt);
    alive_.assign(nt, true);
    neighbour_.assign(nt, {kNoTet, kNoTet, kNoTet, kNoTet});
    cosine_.resize(nt);
    velocity_of_.resize(nt);
    struct FaceOfTet {
      std::array<std::uint32_t, 3> face;
      std::uint32_t tet;
      int corner;
      bool operator<(const FaceOfTet& o) const { return face < o.face; }
    };
    std::vector<FaceOfTet> faces;
    faces.reserve(4 * nt);
    for (std::size_t t = 0; t < nt; ++t) {
      Tet& tet = tets_[t];
      std::copy(&tets_out_[4 * t], &tets_out_[4 * t] + 4, tet.begin());
      // The relief and TetGen share one orientation; oriented_result makes it positive the
      // same way (swapping the last two corners), so an untouched mesh is unchanged.
      if (orientation(tet) == CGAL::NEGATIVE) std::swap(tet[2], tet[3]);
      cosine_[t] = cosine_of(tet);
      velocity_of_[t] = velocity_at(tet);
      accumulate(tet, velocity_of_[t], 1);
      for (int k = 0; k < 4; ++k)
        faces.push_back({face_opposite(tet, k), static_cast<std::uint32_t>(t), k});
    }
    // Faces met twice join two tets, unless they are boundary triangles (all three corners on
    // the boundary, and among the input triangles).
    std::sort(faces.begin(), faces.end());
    for (std::size_t i = 0; i + 1 < faces.size(); ++i) {
      if (faces[i].face != faces[i + 1].face) continue;
      const auto& f = faces[i].face;
      const bool on_boundary =
          f[2] < nb_ && std::binary_search(constrained_.begin(), constrained_.end(), f);
      if (!on_boundary) {
        neighbour_[faces[i].tet][faces[i].corner] = faces[i + 1].tet;
        neighbour_[faces[i + 1].tet][faces[i + 1].corner] = faces[i].tet;
      }
      ++i;
    }
  }

  std::size_t run() {
    for (std::size_t v = 0; v < mass_.size(); ++v) {
      if (mass_[v] > 0)
        allowed_ratio_ =
            std::max(allowed_ratio_, options_.free_stiffness_share * stiffness_[v] / mass_[v]);
    }
    const double target = std::cos(options_.below_deg * 3.14159265358979323846 / 180);
    // Worst first; ties by tet index, so the order is deterministic.
    std::set<std::pair<double, std::size_t>> queue;
    for (std::size_t t = 0; t < tets_.size() && options_.below_deg > 0; ++t)
      if (cosine_[t] > target) queue.insert({-cosine_[t], t});
    std::size_t flips = 0;
    const std::size_t budget = options_.max_operations_per_tet * (queue.size() + 1);
    while (!queue.empty() && flips < budget) {
      const std::size_t t = queue.begin()->second;
      queue.erase(queue.begin());
      if (!alive_[t]) continue;
      Retriangulation best;
      best.worst_cosine = 2;
      for (int k = 0; k < 4; ++k) consider(two_three(t, k), best);
      for (int a = 0; a < 4; ++a)
        for (int b = a + 1; b < 4; ++b) consider(edge_removal(tets_[t][a], tets_[t][b], t), best);
      if (best.removed.empty()) continue;
      for (const std::size_t r : best.removed) queue.erase({-cosine_[r], r});
      for (const std::size_t made : apply(best))
        if (cosine_[made] > target) queue.insert({-cosine_[made], made});
      ++flips;
    }
    flips += flip_for_step();
    write_back();
    return flips;
  }

  // The vertices with the largest K_ii / m_i (over `step_share_visited` of the subdomain's
  // largest), stiffest first: each gets the flip across the face opposite it in one of its
  // tets, or the removal of an edge of such a face (both give it tets whose opposite faces are
  // farther), that lowers the largest K_ii / m_i of the vertices the flip touches most, while
  // the new tets' smallest angle stays above the replaced tets' or `step_keeps_deg`.
  std::size_t flip_for_step() {
    if (options_.step_share_visited <= 0) return 0;
    double largest = 0;
    for (std::size_t v = 0; v < mass_.size(); ++v)
      if (mass_[v] > 0) largest = std::max(largest, stiffness_[v] / mass_[v]);
    std::vector<std::pair<double, std::uint32_t>> order;
    for (std::uint32_t v = 0; v < mass_.size(); ++v) {
      if (mass_[v] > 0 && stiffness_[v] / mass_[v] >= options_.step_share_visited * largest)
        order.push_back({-stiffness_[v] / mass_[v], v});
    }
    std::sort(order.begin(), order.end());
    build_stars();
    const double kept = std::cos(options_.step_keeps_deg * 3.14159265358979323846 / 180);
    std::size_t flips = 0;
    for (const auto& entry : order) {
      const std::uint32_t v = entry.second;
      for (int round = 0; round < 4; ++round) {
        Retriangulation best;
        double best_after = stiffness_[v] / mass_[v];
        for (const std::size_t t : star_of(v)) {
          if (!alive_[t]) continue;
          const int k = corner_of(tets_[t], v);
          std::vector<Retriangulation> candidates;
          candidates.push_back(two_three(t, k));
          for (int a = 1; a < 4; ++a)
            for (int b = a + 1; b < 4; ++b)
              candidates.push_back(edge_removal(tets_[t][(k + a) % 4], tets_[t][(k + b) % 4], t));
          for (Retriangulation& candidate : candidates) {
            if (candidate.removed.empty()) continue;
            double replaced = -1;
            for (const std::size_t r : candidate.removed) replaced = std::max(replaced, cosine_[r]);
            if (candidate.worst_cosine > std::max(replaced, kept)) continue;
            const auto [before, after] = touched_ratios(candidate);
            if (after < before * (1 - 1e-6) && after < best_after) {
              best_after = after;
              best = std::move(candidate);
            }
          }
        }
        if (best.removed.empty()) break;
        apply(best);
        ++flips;
      }
    }
    return flips;
  }

 private:
  const double* point(std::uint32_t v) const {
    return v < nb_ ? &boundary_[3 * v] : &interior_[3 * (v - nb_)];
  }
  CGAL::Orientation orientation(const Tet& t) const {
    std::array<Kernel::Point_3, 4> q;
    for (int c = 0; c < 4; ++c) {
      const double* p = point(t[c]);
      q[c] = {p[0], p[1], p[2]};
    }
    return CGAL::orientation(q[0], q[1], q[2], q[3]);
  }
  double cosine_of(const Tet& t) const {
    return smallest_dihedral_cosine({point(t[0]), point(t[1]), point(t[2]), point(t[3])});
  }
  static int corner_of(const Tet& t, std::uint32_t v) {
    for (int k = 0; k < 4; ++k)
      if (t[k] == v) return k;
    return -1;
  }

  void build_stars() {
    star_first_.assign(mass_.size() + 1, 0);
    for (std::size_t t = 0; t < tets_.size(); ++t)
      if (alive_[t])
        for (const std::uint32_t v : tets_[t]) ++star_first_[v + 1];
    for (std::size_t v = 0; v < mass_.size(); ++v) star_first_[v + 1] += star_first_[v];
    star_.resize(star_first_.back());
    std::vector<std::size_t> fill(star_first_.begin(), star_first_.end() - 1);
    for (std::size_t t = 0; t < tets_.size(); ++t)
      if (alive_[t])
        for (const std::uint32_t v : tets_[t]) star_[fill[v]++] = t;
  }
  std::vector<std::size_t> star_of(std::uint32_t v) const {
    std::vector<std::size_t> star(star_.begin() + static_cast<std::ptrdiff_t>(star_first_[v]),
                                  star_.begin() + static_cast<std::ptrdiff_t>(star_first_[v + 1]));
    const auto added = added_star_.find(v);
    if (added != added_star_.end())
      star.insert(star.end(), added->second.begin(), added->second.end());
    return star;
  }

  // The velocity at the tet's centroid.
  double velocity_at(const Tet& t) const {
    double centre[3] = {0, 0, 0};
    for (const std::uint32_t v : t)
      for (int k = 0; k < 3; ++k) centre[k] += point(v)[k] / 4;
    return velocity_(centre);
  }

  // Adds (sign 1) or takes away (-1) the tet's share of its corners' diagonal stiffness K_ii
  // and lumped mass m_i of the mass-lumped P1 acoustic operator.
  void accumulate(const Tet& t, double velocity, double sign) {
    std::array<double, 4> k{};
    const double m = corner_terms(t, velocity, k);
    for (int c = 0; c < 4; ++c) {
      stiffness_[t[c]] += sign * k[c];
      mass_[t[c]] += sign * m;
    }
  }
  // K_ii = |grad phi_i|^2 V of each corner (into k) and the lumped mass V / (4 v^2) per corner.
  double corner_terms(const Tet& t, double velocity, std::array<double, 4>& k) const {
    return corner_stiffness_and_mass({point(t[0]), point(t[1]), point(t[2]), point(t[3])}, velocity,
                                     k);
  }

  // Whether the change leaves the largest K_ii / m_i (the Rayleigh quotient of M^-1 K at a
  // vertex, a lower bound of its largest eigenvalue) over the vertices it touches no larger: a
  // flip that leaves a vertex with few or flat tets would lower the time step.
  bool keeps_step(const Retriangulation& change) const {
    const auto [before, after] = touched_ratios(change);
    return after <= std::max(before, allowed_ratio_);
  }

  // The largest K_ii / m_i over the vertices the change touches, before and after it.
  std::pair<double, double> touched_ratios(const Retriangulation& change) const {
    std::map<std::uint32_t, std::pair<double, double>> corner;  // K_ii and m_i after the change
    for (const std::size_t r : change.removed)
      for (const std::uint32_t v : tets_[r]) corner[v] = {stiffness_[v], mass_[v]};
    double before = 0;
    for (const auto& [v, km] : corner) before = std::max(before, km.first / km.second);
    std::array<double, 4> k{};
    for (const std::size_t r : change.removed) {
      const double m = corner_terms(tets_[r], velocity_of_[r], k);
      for (int c = 0; c < 4; ++c)
        corner[tets_[r][c]].first -= k[c], corner[tets_[r][c]].second -= m;
    }
    for (const Tet& t : change.made) {
      const double m = corner_terms(t, velocity_at(t), k);
      for (int c = 0; c < 4; ++c) corner[t[c]].first += k[c], corner[t[c]].second += m;
    }
    double after = 0;
    for (const auto& [v, km] : corner) after = std::max(after, km.first / km.second);
    return {before, after};
  }

  // Keeps the candidate as the best when it raises the smallest angle of the tets it replaces,
  // more than the best so far, and keeps the step.
  void consider(Retriangulation&& candidate, Retriangulation& best) const {
    if (candidate.removed.empty() || !(candidate.worst_cosine < best.worst_cosine)) return;
    double replaced = -1;
    for (const std::size_t r : candidate.removed) replaced = std::max(replaced, cosine_[r]);
    if (!(candidate.worst_cosine < replaced - options_.min_gain_cosine)) return;
    if (!keeps_step(candidate)) return;
    best = std::move(candidate);
  }

  // Replaces tet t and its neighbour across the face opposite corner k by the three tets
  // around the edge joining their far corners, when all three are positively oriented.
  Retriangulation two_three(std::size_t t, int k) const {
    const std::int64_t other = neighbour_[t][k];
    if (other == kNoTet) return {};
    const Tet& a = tets_[t];
    const Tet& b = tets_[static_cast<std::size_t>(other)];
    const std::uint32_t top = a[k];
    std::uint32_t bottom = 0;
    for (const std::uint32_t v : b)
      if (corner_of(a, v) < 0) bottom = v;
    Retriangulation result;
    result.removed = {t, static_cast<std::size_t>(other)};
    result.worst_cosine = -1;
    // The face opposite `top`, oriented so that (f0, f1, f2, top) is positive.
    const std::array<std::uint32_t, 3> f{a[(k + 1) % 4], a[(k + 2) % 4], a[(k + 3) % 4]};
    Tet probe{f[0], f[1], f[2], top};
    const bool flipped = orientation(probe) != CGAL::POSITIVE;
    for (int e = 0; e < 3; ++e) {
      std::uint32_t u = f[e], w = f[(e + 1) % 3];
      if (!flipped) std::swap(u, w);
      const Tet made{u, w, top, bottom};
      if (orientation(made) != CGAL::POSITIVE) return {};
      result.made.push_back(made);
      result.worst_cosine = std::max(result.worst_cosine, cosine_of(made));
    }
    return fills_the_same_space(result) ? result : Retriangulation{};
  }

  // Six times the volume of the positively oriented tet.
  double six_volume(const Tet& t) const {
    const double* p0 = point(t[0]);
    return dot(sub(point(t[1]), p0), cross(sub(point(t[2]), p0), sub(point(t[3]), p0)));
  }
  // A safeguard beside the orientation tests: the made tets have the removed tets' volume.
  bool fills_the_same_space(const Retriangulation& change) const {
    double removed = 0, made = 0;
    for (const std::size_t r : change.removed) removed += six_volume(tets_[r]);
    for (const Tet& t : change.made) made += six_volume(t);
    return std::abs(made - removed) <= 1e-9 * removed;
  }

  // The tets around edge (a, b) and the ring of their other corners in order, or nothing when
  // the edge is on the boundary or its ring is too long.
  bool ring_of(std::uint32_t a, std::uint32_t b, std::size_t start,
               std::vector<std::size_t>& around, std::vector<std::uint32_t>& ring) const {
    around.clear();
    ring.clear();
    std::size_t t = start;
    // The first ring vertex: a corner of the start tet other than a and b.
    std::uint32_t next = 0;
    for (const std::uint32_t v : tets_[t])
      if (v != a && v != b) next = v;
    do {
      around.push_back(t);
      ring.push_back(next);
      if (ring.size() > options_.max_ring) return false;
      // t is (a, b, next, fourth); the tet after it around the edge shares (a, b, fourth).
      std::uint32_t fourth = 0;
      for (const std::uint32_t v : tets_[t])
        if (v != a && v != b && v != next) fourth = v;
      const std::int64_t across = neighbour_[t][corner_of(tets_[t], next)];
      if (across == kNoTet) return false;
      next = fourth;
      t = static_cast<std::size_t>(across);
    } while (t != start);
    return ring.size() >= 3;
  }

  // Removes edge (a, b) of tet `start`: the ring polygon around it is triangulated (the
  // triangulation whose tets with a and with b have the best worst angle, Klincsek's dynamic
  // programme) and each triangle joined to a and to b.
  Retriangulation edge_removal(std::uint32_t a, std::uint32_t b, std::size_t start) const {
    std::vector<std::size_t> around;
    std::vector<std::uint32_t> ring;
    if (!ring_of(a, b, start, around, ring)) return {};
    const std::size_t m = ring.size();
    // Orient the ring so that (a, b, r_i, r_i+1) are positive like the tets around the edge.
    if (orientation({a, b, ring[0], ring[1]}) != CGAL::POSITIVE)
      std::reverse(ring.begin(), ring.end());
    // The tets a triangle (i, j, k) of the ring (in ring order) makes, and their worst cosine
    // (2 when one is not positively oriented).
    auto triangle_cost = [&](std::size_t i, std::size_t j, std::size_t k) {
      const Tet with_a{ring[i], ring[k], ring[j], a};
      const Tet with_b{ring[i], ring[j], ring[k], b};
      if (orientation(with_a) != CGAL::POSITIVE || orientation(with_b) != CGAL::POSITIVE)
        return 2.0;
      return std::max(cosine_of(with_a), cosine_of(with_b));
    };
    // cost[i][j]: the best worst cosine over triangulations of the sub-polygon i..j.
    std::vector<std::vector<double>> cost(m, std::vector<double>(m, -1));
    std::vector<std::vector<std::size_t>> split(m, std::vector<std::size_t>(m, 0));
    for (std::size_t length = 2; length < m; ++length) {
      for (std::size_t i = 0; i + length < m; ++i) {
        const std::size_t j = i + length;
        cost[i][j] = 2;
        for (std::size_t k = i + 1; k < j; ++k) {
          const double c = std::max({cost[i][k], cost[k][j], triangle_cost(i, k, j)});
          if (c < cost[i][j]) cost[i][j] = c, split[i][j] = k;
        }
      }
    }
    if (!(cost[0][m - 1] < 2)) return {};
    Retriangulation result;
    result.removed = around;
    result.worst_cosine = cost[0][m - 1];
    std::vector<std::pair<std::size_t, std::size_t>> pending{{0, m - 1}};
    while (!pending.empty()) {
      const auto [i, j] = pending.back();
      pending.pop_back();
      if (j < i + 2) continue;
      const std::size_t k = split[i][j];
      result.made.push_back({ring[i], ring[j], ring[k], a});
      result.made.push_back({ring[i], ring[k], ring[j], b});
      pending.push_back({i, k});
      pending.push_back({k, j});
    }
    return fills_the_same_space(result) ? result : Retriangulation{};
  }

  // Replaces the removed tets by the made ones and links the made ones to each other and to
  // the tets around them. Returns the indices of the made tets.
  std::vector<std::size_t> apply(const Retriangulation& change) {
    std::map<std::array<std::uint32_t, 3>, std::int64_t> outside;
    for (const std::size_t r : change.removed) {
      alive_[r] = false;
      accumulate(tets_[r], velocity_of_[r], -1);
      for (int k = 0; k < 4; ++k) {
        // A face between two removed tets is inside the cavity: no made tet links to it.
        const auto [at, first] = outside.emplace(face_opposite(tets_[r], k), neighbour_[r][k]);
        if (!first) outside.erase(at);
      }
    }
    std::map<std::array<std::uint32_t, 3>, std::pair<std::size_t, int>> open;
    std::vector<std::size_t> made;
    for (const Tet& tet : change.made) {
      const std::size_t t = tets_.size();
      tets_.push_back(tet);
      alive_.push_back(true);
      neighbour_.push_back({kNoTet, kNoTet, kNoTet, kNoTet});
      cosine_.push_back(cosine_of(tet));
      velocity_of_.push_back(velocity_at(tet));
      accumulate(tet, velocity_of_.back(), 1);
      if (!star_first_.empty())
        for (const std::uint32_t v : tet) added_star_[v].push_back(t);
      made.push_back(t);
      for (int k = 0; k < 4; ++k) {
        const auto face = face_opposite(tet, k);
        const auto inner = open.find(face);
        if (inner != open.end()) {
          neighbour_[t][k] = static_cast<std::int64_t>(inner->second.first);
          neighbour_[inner->second.first][inner->second.second] = static_cast<std::int64_t>(t);
          open.erase(inner);
          continue;
        }
        const auto outer = outside.find(face);
        if (outer == outside.end()) {
          open.emplace(face, std::make_pair(t, k));
          continue;
        }
        const std::int64_t n = outer->second;
        neighbour_[t][k] = n;
        if (n != kNoTet) {
          Tet& across = tets_[static_cast<std::size_t>(n)];
          for (int j = 0; j < 4; ++j)
            if (face_opposite(across, j) == face)
              neighbour_[static_cast<std::size_t>(n)][j] = static_cast<std::int64_t>(t);
        }
      }
    }
    return made;
  }

  void write_back() {
    tets_out_.clear();
    for (std::size_t t = 0; t < tets_.size(); ++t)
      if (alive_[t]) tets_out_.insert(tets_out_.end(), tets_[t].begin(), tets_[t].end());
  }

  const std::vector<double>& boundary_;
  const std::vector<double>& interior_;
  std::vector<std::uint32_t>& tets_out_;
  const SizeLookup& velocity_;
  const FlipOptions& options_;
  std::size_t nb_;
  double allowed_ratio_ = 0;  // K_ii / m_i any vertex may get (FlipOptions::free_stiffness_share)
  std::vector<double> stiffness_, mass_;
  // Tets around each vertex for the step flips, dead ones among them: those alive when they
  // start (CSR) and those made since.
  std::vector<std::size_t> star_first_, star_;
  std::map<std::uint32_t, std::vector<std::size_t>>
      added_star_;  // per vertex: K_ii and m_i over the alive tets
  std::vector<std::array<std::uint32_t, 3>> constrained_;  // the boundary triangles, sorted
  std::vector<Tet> tets_;
  std::vector<bool> alive_;
  std::vector<std::array<std::int64_t, 4>> neighbour_;
  std::vector<double> cosine_;
  std::vector<double> velocity_of_;
};

}  // namespace

std::size_t improve_by_flips(const std::vector<double>& boundary_points,
                             const std::vector<std::uint32_t>& boundary_triangles,
                             const std::vector<double>& interior_points,
                             std::vector<std::uint32_t>& tets, const SizeLookup& velocity,
                             const FlipOptions& options) {
  if (tets.empty() || (options.below_deg <= 0 && options.step_share_visited <= 0)) return 0;
  FlipImprover improver(boundary_points, boundary_triangles, interior_points, tets, velocity,
                        options);
  return improver.run();
}

}  // namespace seistet::subdomain
