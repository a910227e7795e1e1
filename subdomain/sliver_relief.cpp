// SPDX-License-Identifier: AGPL-3.0-or-later
// Sliver relief: an interior vertex inserted beside each flat tet TetGen left on the boundary.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <optional>
#include <vector>

#include "core/vec3.h"
#include "quality/quality.h"
#include "subdomain/subdomain.h"

namespace seistet::subdomain {
namespace {

Vec3 add_scaled(const double* p, const Vec3& direction, double length) {
  return {p[0] + length * direction[0], p[1] + length * direction[1], p[2] + length * direction[2]};
}

/// Six times the signed volume of the tet (a, b, c, d).
double orientation(const double* a, const double* b, const double* c, const double* d) {
  return dot(sub(b, a), cross(sub(c, a), sub(d, a)));
}

/// A face of the tet that p lies strictly beyond, by the index of the corner opposite it, or -1
/// when p is in the tet or on its boundary (floating-point signs: the choice of a candidate and
/// the walk to it only; the insertion checks the orientation of every tet it makes).
int face_beyond(const double* p, const std::array<const double*, 4>& corner) {
  const double whole = orientation(corner[0], corner[1], corner[2], corner[3]);
  for (int k = 0; k < 4; ++k) {
    std::array<const double*, 4> with_p = corner;
    with_p[k] = p;
    if (orientation(with_p[0], with_p[1], with_p[2], with_p[3]) * whole < 0) return k;
  }
  return -1;
}

/// A direction in which to look for a relief point from a flat tet's centre, and on how many
/// sides of the centre (1 or 2).
struct ReliefDirection {
  Vec3 unit;
  int sides;
};

/// The directions in which to look for relief points from a flat tet's centre: with faces on
/// the boundary (on_boundary(k): the face opposite corner k), the sum of their unit normals
/// toward the tet, one side (a point there lies in front of every one of them, which the tets
/// joining it to them need); and the normal of its largest face, both sides, unless that is
/// nearly the first.
template <typename OnBoundary>
std::vector<ReliefDirection> relief_directions(const std::array<const double*, 4>& corner,
                                               OnBoundary on_boundary) {
  Vec3 inward{0, 0, 0}, largest_normal{0, 0, 0};
  double largest = 0;
  for (int k = 0; k < 4; ++k) {
    const double* a = corner[(k + 1) % 4];
    Vec3 n = cross(sub(corner[(k + 2) % 4], a), sub(corner[(k + 3) % 4], a));
    const double area = norm(n);
    if (!(area > 0)) continue;
    for (double& c : n) c /= area;
    if (dot(n, sub(corner[k], a)) < 0) n = {-n[0], -n[1], -n[2]};
    if (area > largest) largest = area, largest_normal = n;
    if (on_boundary(k))
      for (int d = 0; d < 3; ++d) inward[d] += n[d];
  }
  std::vector<ReliefDirection> directions;
  const double inward_length = norm(inward);
  if (inward_length > 0) {
    directions.push_back(
        {Vec3{inward[0] / inward_length, inward[1] / inward_length, inward[2] / inward_length}, 1});
  }
  constexpr double kSameDirectionCos = 0.999;
  if (largest > 0 &&
      (directions.empty() || std::abs(dot(directions[0].unit, largest_normal)) < kSameDirectionCos))
    directions.push_back({largest_normal, 2});
  return directions;
}

/// Whether p lies in the tet, which is not flat, or on its boundary.
bool in_tet(const Vec3& p, const std::array<const double*, 4>& corner) {
  return orientation(corner[0], corner[1], corner[2], corner[3]) != 0 &&
         face_beyond(p.data(), corner) < 0;
}

Vec3 centroid(const std::array<const double*, 4>& corner) {
  Vec3 centre{0, 0, 0};
  for (const double* c : corner)
    for (int k = 0; k < 3; ++k) centre[k] += c[k] / 4;
  return centre;
}

/// Changes made to a cavity to make it star-shaped from its point before it is given up.
constexpr int kStarRepairs = 32;

/// The smallest dihedral angle and the largest stiffness among some tets.
struct Worst {
  double dihedral = 180;
  double stiffness = 0;
};

/// Whether p lies inside the circumsphere of the tet (a flat tet's is taken to hold it: it is
/// huge, and the cavity it joins is checked afterwards).
bool in_circumsphere(const std::array<const double*, 4>& corner, const double* p) {
  const Vec3 b = sub(corner[1], corner[0]), c = sub(corner[2], corner[0]),
             d = sub(corner[3], corner[0]);
  const Vec3 cd = cross(c, d), db = cross(d, b), bc = cross(b, c);
  const double denominator = 2 * dot(b, cd);
  const double scale = std::max({dot(b, b), dot(c, c), dot(d, d)});
  if (!(std::abs(denominator) > 1e-12 * scale * std::sqrt(scale))) return true;
  Vec3 centre;
  for (int k = 0; k < 3; ++k)
    centre[k] = (dot(b, b) * cd[k] + dot(c, c) * db[k] + dot(d, d) * bc[k]) / denominator;
  const Vec3 to_p = sub(p, corner[0]);
  const Vec3 offset{to_p[0] - centre[0], to_p[1] - centre[1], to_p[2] - centre[2]};
  return dot(offset, offset) < dot(centre, centre);
}

/// Candidates sorted into cubic cells, for one pass over the tets and triangles.
class CandidateCells {
 public:
  CandidateCells(const std::vector<Vec3>& points, double cell_size) : cell_size_(cell_size) {
    for (std::size_t i = 0; i < points.size(); ++i) cells_[cell_of(points[i].data())].push_back(i);
  }

  /// Calls visit(i) for every candidate whose cell meets the box [lo, hi] grown by one cell.
  template <typename Visit>
  void for_each_near(const Vec3& lo, const Vec3& hi, Visit visit) const {
    const Cell a = cell_of(lo.data()), b = cell_of(hi.data());
    const double range = static_cast<double>(b[0] - a[0] + 3) *
                         static_cast<double>(b[1] - a[1] + 3) *
                         static_cast<double>(b[2] - a[2] + 3);
    if (range > static_cast<double>(cells_.size())) {  // a box much larger than a cell
      for (const auto& [cell, members] : cells_) {
        bool near = true;
        for (int k = 0; k < 3; ++k) near = near && cell[k] >= a[k] - 1 && cell[k] <= b[k] + 1;
        if (near)
          for (const std::size_t i : members) visit(i);
      }
      return;
    }
    for (std::int64_t x = a[0] - 1; x <= b[0] + 1; ++x)
      for (std::int64_t y = a[1] - 1; y <= b[1] + 1; ++y)
        for (std::int64_t z = a[2] - 1; z <= b[2] + 1; ++z) {
          const auto it = cells_.find({x, y, z});
          if (it == cells_.end()) continue;
          for (const std::size_t i : it->second) visit(i);
        }
  }

 private:
  using Cell = std::array<std::int64_t, 3>;
  Cell cell_of(const double* p) const {
    return {static_cast<std::int64_t>(std::floor(p[0] / cell_size_)),
            static_cast<std::int64_t>(std::floor(p[1] / cell_size_)),
            static_cast<std::int64_t>(std::floor(p[2] / cell_size_))};
  }
  double cell_size_;
  std::map<Cell, std::vector<std::size_t>> cells_;  ///< the candidates of each occupied cell
};

}  // namespace

std::vector<ReliefPoint> relief_points(const std::vector<double>& points,
                                       std::size_t boundary_vertex_count,
                                       const std::vector<std::uint32_t>& boundary_triangles,
                                       const std::vector<std::uint32_t>& tets,
                                       const ReliefOptions& options) {
  const std::size_t nt = tets.size() / 4;
  const auto at = [&](std::uint32_t v) { return &points[3 * static_cast<std::size_t>(v)]; };
  const auto point = [&](std::uint32_t v) {
    const double* p = at(v);
    return Vec3{p[0], p[1], p[2]};
  };
  std::vector<std::array<std::uint32_t, 3>> boundary_faces;
  for (std::size_t f = 0; f + 2 < boundary_triangles.size(); f += 3) {
    boundary_faces.push_back(
        sorted_face(boundary_triangles[f], boundary_triangles[f + 1], boundary_triangles[f + 2]));
  }
  std::sort(boundary_faces.begin(), boundary_faces.end());
  // Candidates: from each flat boundary tet's centre along each of its directions, at each
  // height.
  std::vector<Vec3> candidate;
  std::vector<double> clearance;    // the distance a candidate must keep from the boundary
  std::vector<std::size_t> source;  // the bad tet of each candidate
  double largest_clearance = 0;
  for (std::size_t t = 0; t < nt; ++t) {
    const std::uint32_t* v = &tets[4 * t];
    if (!std::all_of(v, v + 4, [&](std::uint32_t u) { return u < boundary_vertex_count; }))
      continue;
    const std::array<const double*, 4> corner{at(v[0]), at(v[1]), at(v[2]), at(v[3])};
    const quality::TetShape shape = quality::tet_shape(corner);
    if (!(shape.min_dihedral < options.below_deg)) continue;
    const std::vector<ReliefDirection> directions = relief_directions(corner, [&](int k) {
      return std::binary_search(boundary_faces.begin(), boundary_faces.end(),
                                sorted_face(v[(k + 1) % 4], v[(k + 2) % 4], v[(k + 3) % 4]));
    });
    const Vec3 centre = centroid(corner);
    std::vector<std::pair<double, double>> heights;  // (height, clearance)
    for (const double height : options.heights) heights.emplace_back(height, options.clearance);
    if (shape.min_dihedral < options.thin_below_deg)
      heights.emplace_back(options.thin_height, options.thin_clearance);
    for (const ReliefDirection& direction : directions) {
      for (const auto& [height, room] : heights) {
        for (const double side : {1.0, -1.0}) {
          if (side < 0 && direction.sides == 1) continue;
          candidate.push_back(
              add_scaled(centre.data(), direction.unit, side * height * shape.mean_edge));
          clearance.push_back(room * shape.mean_edge);
          source.push_back(t);
          largest_clearance = std::max(largest_clearance, clearance.back());
        }
      }
    }
  }
  if (candidate.empty()) return {};

  // One pass over the tets (is a candidate inside the region?) and one over the boundary
  // triangles (how far is it from the boundary?).
  const CandidateCells cells(candidate, std::max(largest_clearance, 1e-9));
  std::vector<std::uint8_t> inside(candidate.size(), 0);
  std::vector<std::size_t> inside_tet(candidate.size(), 0);
  std::vector<double> nearest(candidate.size(), std::numeric_limits<double>::infinity());
  auto box = [&](const std::uint32_t* v, int n) {
    Vec3 lo{INFINITY, INFINITY, INFINITY}, hi{-INFINITY, -INFINITY, -INFINITY};
    for (int k = 0; k < n; ++k)
      for (int d = 0; d < 3; ++d) {
        lo[d] = std::min(lo[d], at(v[k])[d]);
        hi[d] = std::max(hi[d], at(v[k])[d]);
      }
    return std::pair{lo, hi};
  };
  for (std::size_t t = 0; t < nt; ++t) {
    const std::uint32_t* v = &tets[4 * t];
    const auto [lo, hi] = box(v, 4);
    const std::array<const double*, 4> corner{at(v[0]), at(v[1]), at(v[2]), at(v[3])};
    cells.for_each_near(lo, hi, [&](std::size_t i) {
      if (inside[i] || !in_tet(candidate[i], corner)) return;
      // Clear of the tet's corners too, which may be interior vertices.
      for (const double* c : corner)
        if (!(norm(sub(candidate[i].data(), c)) >= clearance[i])) return;
      inside[i] = 1;
      inside_tet[i] = t;
    });
  }
  for (std::size_t f = 0; f + 2 < boundary_triangles.size(); f += 3) {
    const std::uint32_t* v = &boundary_triangles[f];
    const auto [lo, hi] = box(v, 3);
    cells.for_each_near(lo, hi, [&](std::size_t i) {
      nearest[i] = std::min(nearest[i], squared_distance_to_triangle(candidate[i], point(v[0]),
                                                                     point(v[1]), point(v[2])));
    });
  }

  // Per bad tet the candidates clear of the boundary, farthest first.
  std::vector<ReliefPoint> chosen;
  for (std::size_t first = 0; first < candidate.size();) {
    std::size_t last = first;
    while (last < candidate.size() && source[last] == source[first]) ++last;
    std::vector<std::size_t> clear;
    for (std::size_t i = first; i < last; ++i) {
      if (inside[i] && std::sqrt(nearest[i]) >= clearance[i]) clear.push_back(i);
    }
    std::stable_sort(clear.begin(), clear.end(),
                     [&](std::size_t a, std::size_t b) { return nearest[a] > nearest[b]; });
    if (clear.size() > options.alternatives) clear.resize(options.alternatives);
    for (const std::size_t i : clear)
      chosen.push_back({candidate[i], source[i], inside_tet[i], clearance[i]});
    first = last;
  }
  return chosen;
}

std::size_t relieve_slivers(const std::vector<double>& boundary_points,
                            const std::vector<std::uint32_t>& boundary_triangles,
                            SubdomainMesh& mesh, const SizeLookup& velocity,
                            const ReliefOptions& options) {
  const std::size_t nb = boundary_points.size() / 3;
  std::size_t relieved = 0;
  std::vector<double> points = boundary_points;
  points.insert(points.end(), mesh.interior_points.begin(), mesh.interior_points.end());
  const std::size_t nv = points.size() / 3, nt = mesh.tets.size() / 4;
  const std::vector<ReliefPoint> reliefs =
      relief_points(points, nb, boundary_triangles, mesh.tets, options);
  if (reliefs.empty()) return 0;
  const auto at = [&](std::uint32_t v) { return &points[3 * std::size_t{v}]; };
  // The tets around each vertex (compressed rows), to find the tet across a face.
  std::vector<std::size_t> first(nv + 1, 0);
  for (const std::uint32_t v : mesh.tets) ++first[v + 1];
  for (std::size_t v = 0; v < nv; ++v) first[v + 1] += first[v];
  std::vector<std::uint32_t> star(first[nv]);
  {
    std::vector<std::size_t> fill(first.begin(), first.end() - 1);
    for (std::size_t c = 0; c < mesh.tets.size(); ++c)
      star[fill[mesh.tets[c]]++] = static_cast<std::uint32_t>(c / 4);
  }
  const auto has = [&](std::size_t t, std::uint32_t v) {
    const std::uint32_t* c = &mesh.tets[4 * t];
    return c[0] == v || c[1] == v || c[2] == v || c[3] == v;
  };
  // The tet across face `k` (opposite corner k) of tet t, or nt on the boundary.
  const auto across = [&](std::size_t t, int k) {
    const std::uint32_t* c = &mesh.tets[4 * t];
    const std::uint32_t a = c[(k + 1) % 4], b = c[(k + 2) % 4], d = c[(k + 3) % 4];
    for (std::size_t s = first[a]; s < first[a + 1]; ++s) {
      if (star[s] != t && has(star[s], b) && has(star[s], d)) return std::size_t{star[s]};
    }
    return nt;
  };
  // TetGen orients all its tets alike: the sign of their total volume. A new tet must share
  // it (a flat tet's own sign could be rounding).
  double volume = 0;
  for (std::size_t t = 0; t < nt; ++t) {
    const std::uint32_t* c = &mesh.tets[4 * t];
    volume += orientation(at(c[0]), at(c[1]), at(c[2]), at(c[3]));
  }
  const double handedness = volume > 0 ? 1 : -1;
  // K_ii and m_i of every vertex (corner_stiffness_and_mass summed over its tets), kept up to
  // date as points go in, and the largest K_ii / m_i any vertex may get for free.
  std::vector<double> vertex_stiffness(nv, 0.0), vertex_mass(nv, 0.0);
  double largest_ratio = 0;
  {
    std::array<double, 4> k{};
    for (std::size_t t = 0; t < nt; ++t) {
      const std::uint32_t* c = &mesh.tets[4 * t];
      const std::array<const double*, 4> corner{at(c[0]), at(c[1]), at(c[2]), at(c[3])};
      const double m = corner_stiffness_and_mass(corner, velocity(centroid(corner).data()), k);
      for (int j = 0; j < 4; ++j) vertex_stiffness[c[j]] += k[j], vertex_mass[c[j]] += m;
    }
    for (std::size_t v = 0; v < nv; ++v) {
      if (vertex_mass[v] > 0)
        largest_ratio = std::max(largest_ratio, vertex_stiffness[v] / vertex_mass[v]);
    }
  }
  const double free_ratio = options.free_stiffness_share * largest_ratio;
  const auto worst_of = [&](const std::vector<std::array<const double*, 4>>& tets) {
    Worst worst;
    for (const auto& c : tets) {
      const Vec3 centre = centroid(c);
      worst.dihedral = std::min(worst.dihedral, quality::tet_shape(c).min_dihedral);
      worst.stiffness = std::max(worst.stiffness, tet_stiffness(c, velocity(centre.data())));
    }
    return worst;
  };

  std::vector<std::uint8_t> taken(nt, 0);  // tets of the cavities replaced so far
  std::vector<std::uint32_t> added_tets;
  // The tet that holds p, walking from `start` toward it (nt if the walk leaves the mesh).
  const auto locate = [&](const double* p, std::size_t start) {
    std::size_t t = start;
    for (int step = 0; step < 64 && t != nt; ++step) {
      const std::uint32_t* c = &mesh.tets[4 * t];
      const std::array<const double*, 4> corner{at(c[0]), at(c[1]), at(c[2]), at(c[3])};
      const int exit = face_beyond(p, corner);
      if (exit < 0) return t;
      t = across(t, exit);
    }
    return nt;
  };
  const auto in_cavity = [](const std::vector<std::size_t>& cavity, std::size_t t) {
    return std::find(cavity.begin(), cavity.end(), t) != cavity.end();
  };
  // The Bowyer-Watson cavity of p (the connected tets whose circumsphere holds it, from the
  // tet around it, never across the boundary, the sliver joined) and the worst of the tets
  // that join p to its hull, if p sees every hull face from inside (every new tet has the
  // mesh's orientation) and every cavity vertex is on the hull.
  struct Insertion {
    std::vector<std::size_t> cavity;
    Worst before, after;
    struct Terms {
      std::uint32_t vertex;
      double stiffness, mass;  ///< K_ii and m_i
    };
    std::vector<Terms> vertex_terms;  ///< of the cavity's vertices with the point in
    bool keeps_step = false;
  };
  // The cavity's vertices' K_ii and m_i with `new_tets` in place of `old_tets` (their corner ids
  // in new_ids and old_ids, the point as `point_id`); keeps_step when no K_ii / m_i among them
  // nor the point's exceeds both the largest before and the free ratio.
  const auto step_terms =
      [&](Insertion& result, const std::vector<std::array<const double*, 4>>& old_tets,
          const std::vector<std::array<const double*, 4>>& new_tets,
          const std::vector<std::array<std::uint32_t, 4>>& old_ids,
          const std::vector<std::array<std::uint32_t, 4>>& new_ids, std::uint32_t point_id) {
        std::map<std::uint32_t, std::pair<double, double>> terms;
        double before = 0;
        for (const auto& ids : old_ids) {
          for (const std::uint32_t v : ids) {
            terms[v] = {vertex_stiffness[v], vertex_mass[v]};
            before = std::max(before, vertex_stiffness[v] / vertex_mass[v]);
          }
        }
        std::array<double, 4> k{};
        for (std::size_t i = 0; i < old_tets.size(); ++i) {
          const double m =
              corner_stiffness_and_mass(old_tets[i], velocity(centroid(old_tets[i]).data()), k);
          for (int j = 0; j < 4; ++j)
            terms[old_ids[i][j]].first -= k[j], terms[old_ids[i][j]].second -= m;
        }
        for (std::size_t i = 0; i < new_tets.size(); ++i) {
          const double m =
              corner_stiffness_and_mass(new_tets[i], velocity(centroid(new_tets[i]).data()), k);
          for (int j = 0; j < 4; ++j)
            terms[new_ids[i][j]].first += k[j], terms[new_ids[i][j]].second += m;
        }
        double after = 0;
        for (const auto& [v, km] : terms) {
          after = std::max(after, km.first / km.second);
          if (v != point_id) result.vertex_terms.push_back({v, km.first, km.second});
        }
        result.keeps_step = after <= std::max(before, free_ratio);
      };
  // Whether p sees the face of tet t opposite its corner k from inside.
  const auto sees = [&](const double* p, std::size_t t, int k) {
    const std::uint32_t* c = &mesh.tets[4 * t];
    std::array<const double*, 4> replaced{at(c[0]), at(c[1]), at(c[2]), at(c[3])};
    replaced[k] = p;
    return orientation(replaced[0], replaced[1], replaced[2], replaced[3]) * handedness > 0;
  };
  // Makes the cavity star-shaped from p: where p does not see a face of its hull from inside,
  // the tet beyond joins, or, where the face is on the boundary (or beyond is taken), the tet
  // that has it leaves. False when the sliver or the holder would have to leave, or after
  // `kStarRepairs` changes. Near a boundary that bends, the circumsphere test alone takes in
  // tets whose boundary faces p lies behind.
  const auto make_star_shaped = [&](const double* p, std::vector<std::size_t>& cavity,
                                    std::size_t holder, std::size_t sliver) {
    for (int change = 0; change <= kStarRepairs; ++change) {
      std::size_t leaving = cavity.size();
      std::size_t joining = nt;
      for (std::size_t i = 0; i < cavity.size() && leaving == cavity.size() && joining == nt; ++i) {
        for (int k = 0; k < 4; ++k) {
          const std::size_t n = across(cavity[i], k);
          if ((n != nt && in_cavity(cavity, n)) || sees(p, cavity[i], k)) continue;
          if (n != nt && !taken[n]) {
            joining = n;
          } else {
            if (cavity[i] == sliver || cavity[i] == holder) return false;
            leaving = i;
          }
          break;
        }
      }
      if (joining != nt) {
        cavity.push_back(joining);
      } else if (leaving != cavity.size()) {
        cavity.erase(cavity.begin() + static_cast<std::ptrdiff_t>(leaving));
      } else {
        return true;
      }
    }
    return false;
  };
  const auto insertion = [&](const double* p, std::size_t holder, std::size_t sliver) {
    Insertion result;
    std::vector<std::size_t>& cavity = result.cavity;
    cavity.push_back(holder);
    for (std::size_t i = 0; i < cavity.size(); ++i) {
      for (int k = 0; k < 4; ++k) {
        const std::size_t n = across(cavity[i], k);
        if (n == nt || taken[n] || in_cavity(cavity, n)) continue;
        const std::uint32_t* c = &mesh.tets[4 * n];
        const std::array<const double*, 4> corner{at(c[0]), at(c[1]), at(c[2]), at(c[3])};
        if (n == sliver || in_circumsphere(corner, p)) cavity.push_back(n);
      }
    }
    if (!in_cavity(cavity, sliver)) return std::optional<Insertion>{};
    if (!make_star_shaped(p, cavity, holder, sliver)) return std::optional<Insertion>{};
    std::vector<std::array<const double*, 4>> old_tets, new_tets;
    std::vector<std::array<std::uint32_t, 4>> old_ids, new_ids;
    std::vector<std::uint32_t> hull_vertices, cavity_vertices;
    const auto point_id = static_cast<std::uint32_t>(nv);  // stands for p in new_ids
    for (const std::size_t t : cavity) {
      const std::uint32_t* c = &mesh.tets[4 * t];
      old_tets.push_back({at(c[0]), at(c[1]), at(c[2]), at(c[3])});
      old_ids.push_back({c[0], c[1], c[2], c[3]});
      for (int k = 0; k < 4; ++k) {
        const std::size_t n = across(t, k);
        if (n != nt && in_cavity(cavity, n)) continue;
        std::array<const double*, 4> replaced = old_tets.back();
        replaced[k] = p;
        if (!(orientation(replaced[0], replaced[1], replaced[2], replaced[3]) * handedness > 0))
          return std::optional<Insertion>{};
        new_tets.push_back(replaced);
        new_ids.push_back(old_ids.back());
        new_ids.back()[k] = point_id;
        for (int j = 0; j < 4; ++j)
          if (j != k) hull_vertices.push_back(c[j]);
      }
      cavity_vertices.insert(cavity_vertices.end(), c, c + 4);
    }
    std::sort(hull_vertices.begin(), hull_vertices.end());
    std::sort(cavity_vertices.begin(), cavity_vertices.end());
    cavity_vertices.erase(std::unique(cavity_vertices.begin(), cavity_vertices.end()),
                          cavity_vertices.end());
    if (!std::includes(hull_vertices.begin(), hull_vertices.end(), cavity_vertices.begin(),
                       cavity_vertices.end()))
      return std::optional<Insertion>{};
    result.before = worst_of(old_tets);
    result.after = worst_of(new_tets);
    step_terms(result, old_tets, new_tets, old_ids, new_ids, point_id);
    return std::optional<Insertion>{std::move(result)};
  };

  // Per sliver, of its relief points and those on the line from its centre through them
  // nearer or farther, the one whose Bowyer-Watson insertion makes the tets it replaces better
  // at the smallest angle, the stiffest tet and the vertices' K_ii / m_i (below the floor:
  // the angle and either) with the best smallest angle.
  std::vector<const ReliefPoint*> inserted;  // the relief points whose tries went in
  for (std::size_t first = 0; first < reliefs.size();) {
    std::size_t last = first;
    while (last < reliefs.size() && reliefs[last].tet == reliefs[first].tet) ++last;
    const std::size_t sliver = reliefs[first].tet;
    if (taken[sliver]) {
      first = last;
      continue;
    }
    const std::uint32_t* s = &mesh.tets[4 * sliver];
    const Vec3 centre = centroid({at(s[0]), at(s[1]), at(s[2]), at(s[3])});
    std::optional<Insertion> best;
    Vec3 best_at{};
    const ReliefPoint* best_relief = nullptr;
    for (std::size_t r = first; r < last; ++r) {
      const ReliefPoint& relief = reliefs[r];
      if (taken[relief.inside_tet]) continue;
      bool clear = true;  // of the points already in
      for (std::size_t c = 0; c < inserted.size() && clear; ++c)
        clear = norm(sub(relief.at.data(), inserted[c]->at.data())) >= relief.clearance;
      if (!clear) continue;
      for (const double stretch : {1.0, 0.75, 1.25, 0.5, 1.5}) {
        Vec3 p;
        for (int j = 0; j < 3; ++j) p[j] = centre[j] + stretch * (relief.at[j] - centre[j]);
        const std::size_t holder = locate(p.data(), relief.inside_tet);
        if (holder == nt || taken[holder]) continue;
        std::optional<Insertion> candidate = insertion(p.data(), holder, relief.tet);
        if (!candidate || !(candidate->after.dihedral > candidate->before.dihedral)) continue;
        const bool less_stiff = candidate->after.stiffness <= candidate->before.stiffness;
        // Below the angle floor either guard on the step suffices; above it, both must hold.
        if (candidate->before.dihedral < options.thin_below_deg
                ? !(less_stiff || candidate->keeps_step)
                : !(less_stiff && candidate->keeps_step))
          continue;
        if (!best || candidate->after.dihedral > best->after.dihedral) {
          best = std::move(candidate);
          best_at = p;
          best_relief = &relief;
        }
      }
    }
    first = last;
    if (!best) continue;
    inserted.push_back(best_relief);
    const std::vector<std::size_t>& cavity = best->cavity;
    for (const std::size_t t : cavity) taken[t] = 1;
    for (const auto& terms : best->vertex_terms) {
      vertex_stiffness[terms.vertex] = terms.stiffness;
      vertex_mass[terms.vertex] = terms.mass;
    }
    const auto index = static_cast<std::uint32_t>(nb + mesh.interior_points.size() / 3);
    mesh.interior_points.insert(mesh.interior_points.end(), best_at.begin(), best_at.end());
    for (const std::size_t t : cavity) {
      const std::uint32_t* c = &mesh.tets[4 * t];
      for (int k = 0; k < 4; ++k) {
        const std::size_t n = across(t, k);
        if (n != nt && in_cavity(cavity, n)) continue;
        std::array<std::uint32_t, 4> tet{c[0], c[1], c[2], c[3]};
        tet[k] = index;
        added_tets.insert(added_tets.end(), tet.begin(), tet.end());
      }
    }
    ++relieved;
  }
  if (added_tets.empty()) return 0;
  std::vector<std::uint32_t> kept;
  kept.reserve(mesh.tets.size() + added_tets.size());
  for (std::size_t t = 0; t < nt; ++t)
    if (!taken[t]) kept.insert(kept.end(), &mesh.tets[4 * t], &mesh.tets[4 * t] + 4);
  kept.insert(kept.end(), added_tets.begin(), added_tets.end());
  mesh.tets = std::move(kept);
  return relieved;
}

}  // namespace seistet::subdomain
