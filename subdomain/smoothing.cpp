// SPDX-License-Identifier: AGPL-3.0-or-later
// Interior vertex smoothing aimed at the explicit time step.
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>

#include "core/vec3.h"
#include "subdomain/subdomain.h"

namespace seistet::subdomain {
namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;

// A move may lower a star's smallest dihedral angle only while it stays above this, so the
// mesh's smallest angle never falls (below this) by smoothing.
constexpr double kKeptDihedralDeg = 25;
const double kKeptDihedralCosine = std::cos(kKeptDihedralDeg * 3.14159265358979323846 / 180);

void length_scale(Vec3& v, double factor) {
  for (double& c : v) c *= factor;
}

class Smoother {
 public:
  Smoother(const std::vector<double>& boundary_points, std::vector<double>& interior_points,
           const std::vector<std::uint32_t>& tets, const std::vector<double>& velocity)
      : boundary_(boundary_points),
        interior_(interior_points),
        tets_(tets),
        velocity_(velocity),
        nb_(boundary_points.size() / 3),
        stiffness_(tets.size() / 4) {
    // Tets around each interior vertex (CSR).
    const std::size_t ni = interior_.size() / 3;
    first_.assign(ni + 1, 0);
    for (const std::uint32_t v : tets_)
      if (v >= nb_) ++first_[v - nb_ + 1];
    std::partial_sum(first_.begin(), first_.end(), first_.begin());
    star_.resize(first_.back());
    std::vector<std::size_t> fill(first_.begin(), first_.end() - 1);
    for (std::size_t c = 0; c < tets_.size(); ++c)
      if (tets_[c] >= nb_) star_[fill[tets_[c] - nb_]++] = static_cast<std::uint32_t>(c / 4);
    for (std::size_t t = 0; t < stiffness_.size(); ++t) stiffness_[t] = stiffness_of(t);
  }

  // One sweep over the `share` of interior vertices with the stiffest stars, stiffest first.
  // Returns the number of vertices moved.
  std::size_t sweep(double share) {
    const std::size_t ni = interior_.size() / 3;
    std::vector<std::pair<double, std::uint32_t>> order(ni);
    for (std::uint32_t i = 0; i < ni; ++i) order[i] = {-worst_of_star(i), i};
    const auto count = std::min(ni, static_cast<std::size_t>(std::ceil(share * ni)));
    std::partial_sort(order.begin(), order.begin() + count, order.end());
    std::size_t moved = 0;
    for (std::size_t k = 0; k < count; ++k) moved += relocate(order[k].second);
    return moved;
  }

 private:
  const double* point(std::uint32_t v) const {
    return v < nb_ ? &boundary_[3 * v] : &interior_[3 * (v - nb_)];
  }
  std::array<const double*, 4> corners(std::size_t t) const {
    const std::uint32_t* v = &tets_[4 * t];
    return {point(v[0]), point(v[1]), point(v[2]), point(v[3])};
  }
  double stiffness_of(std::size_t t) const { return tet_stiffness(corners(t), velocity_[t]); }
  double worst_of_star(std::uint32_t i) const {
    double worst = 0;
    for (std::size_t s = first_[i]; s < first_[i + 1]; ++s)
      worst = std::max(worst, stiffness_[star_[s]]);
    return worst;
  }

  // The star of interior vertex i with i at `y`: its largest stiffness (+inf when a tet would
  // not be positively oriented, exact predicate) and the cosine of its smallest dihedral angle.
  // Stops early (stiffness +inf) once a tet is at least `give_up` stiff.
  struct StarShape {
    double stiffness = 0, dihedral_cosine = -1;
  };
  StarShape star_with(std::uint32_t i, const Vec3& y,
                      double give_up = std::numeric_limits<double>::infinity()) {
    double* x = &interior_[3 * i];
    const Vec3 old{x[0], x[1], x[2]};
    std::copy(y.begin(), y.end(), x);
    StarShape shape;
    for (std::size_t s = first_[i]; s < first_[i + 1]; ++s) {
      shape.stiffness =
          std::max(shape.stiffness, tet_stiffness(corners(star_[s]), velocity_[star_[s]]));
      if (shape.stiffness >= give_up) break;
    }
    for (std::size_t s = first_[i]; s < first_[i + 1] && shape.stiffness < give_up; ++s) {
      const auto p = corners(star_[s]);
      std::array<Kernel::Point_3, 4> q;
      for (int c = 0; c < 4; ++c) q[c] = {p[c][0], p[c][1], p[c][2]};
      if (CGAL::orientation(q[0], q[1], q[2], q[3]) != CGAL::POSITIVE) {
        shape.stiffness = std::numeric_limits<double>::infinity();
        break;
      }
      shape.dihedral_cosine = std::max(shape.dihedral_cosine, smallest_dihedral_cosine(p));
    }
    if (shape.stiffness >= give_up) shape.stiffness = std::numeric_limits<double>::infinity();
    std::copy(old.begin(), old.end(), x);
    return shape;
  }

  // Tries the centroid of the star's other vertices and steps away from the face opposite i in
  // its stiffest tet, each at full, half and quarter length; keeps the candidate that lowers
  // the star's largest stiffness most.
  bool relocate(std::uint32_t i) {
    const std::size_t begin = first_[i], end = first_[i + 1];
    if (begin == end) return false;
    const std::uint32_t me = i + static_cast<std::uint32_t>(nb_);
    const double* x = &interior_[3 * i];
    Vec3 centroid{0, 0, 0};
    double length = 0;
    std::size_t others = 0, stiffest = star_[begin];
    for (std::size_t s = begin; s < end; ++s) {
      const std::uint32_t t = star_[s];
      if (stiffness_[t] > stiffness_[stiffest]) stiffest = t;
      for (int c = 0; c < 4; ++c) {
        const std::uint32_t v = tets_[4 * t + c];
        if (v == me) continue;
        const double* p = point(v);
        for (int k = 0; k < 3; ++k) centroid[k] += p[k];
        length += std::sqrt(dot(sub(p, x), sub(p, x)));
        ++others;
      }
    }
    for (double& c : centroid) c /= static_cast<double>(others);
    length /= static_cast<double>(others);
    std::vector<Vec3> candidates{centroid};
    // Away from the opposite face of the stiffest tet: raises its altitude from i.
    std::array<const double*, 3> face{};
    int f = 0;
    for (int c = 0; c < 4; ++c)
      if (tets_[4 * stiffest + c] != me) face[f++] = point(tets_[4 * stiffest + c]);
    Vec3 normal = cross(sub(face[1], face[0]), sub(face[2], face[0]));
    const double norm = std::sqrt(dot(normal, normal));
    if (norm > 0) {
      length_scale(normal, (dot(normal, sub(x, face[0])) < 0 ? -1 : 1) / norm);
      for (const double step : {0.2, 0.1, 0.05}) {
        candidates.push_back({x[0] + step * length * normal[0], x[1] + step * length * normal[1],
                              x[2] + step * length * normal[2]});
      }
    }
    const StarShape current = star_with(i, {x[0], x[1], x[2]});
    // The star's smallest dihedral angle may fall to min(its own, kKeptDihedralDeg), no lower.
    const double allowed_cosine = std::max(current.dihedral_cosine, kKeptDihedralCosine);
    double best = current.stiffness * (1 - 1e-6);
    Vec3 chosen{};
    bool found = false;
    for (const Vec3& c : candidates) {
      for (const double fraction : {1.0, 0.5, 0.25}) {
        const Vec3 y{x[0] + fraction * (c[0] - x[0]), x[1] + fraction * (c[1] - x[1]),
                     x[2] + fraction * (c[2] - x[2])};
        const StarShape moved = star_with(i, y, current.stiffness * (1 - 1e-6));
        if (moved.stiffness < current.stiffness * (1 - 1e-6) &&
            moved.dihedral_cosine <= allowed_cosine) {
          if (moved.stiffness < best) best = moved.stiffness, chosen = y, found = true;
          break;
        }
      }
    }
    if (!found) return false;
    std::copy(chosen.begin(), chosen.end(), &interior_[3 * i]);
    for (std::size_t s = begin; s < end; ++s) stiffness_[star_[s]] = stiffness_of(star_[s]);
    return true;
  }

  const std::vector<double>& boundary_;
  std::vector<double>& interior_;
  const std::vector<std::uint32_t>& tets_;
  const std::vector<double>& velocity_;
  std::size_t nb_;
  std::vector<double> stiffness_;
  std::vector<std::size_t> first_;
  std::vector<std::uint32_t> star_;
};

}  // namespace

double smallest_dihedral_cosine(const std::array<const double*, 4>& p) {
  // Outward normals of the faces opposite each corner; the dihedral angle at the edge between
  // faces a and b has cosine -n_a . n_b / (|n_a| |n_b|).
  std::array<Vec3, 4> n;
  for (int c = 0; c < 4; ++c) {
    const double* a = p[(c + 1) % 4];
    const double* b = p[(c + 2) % 4];
    const double* d = p[(c + 3) % 4];
    n[c] = cross(sub(b, a), sub(d, a));
    const double length = std::sqrt(dot(n[c], n[c]));
    if (!(length > 0)) return 1;
    length_scale(n[c], (dot(n[c], sub(p[c], a)) > 0 ? -1 : 1) / length);
  }
  double largest = -1;
  for (int a = 0; a < 4; ++a)
    for (int b = a + 1; b < 4; ++b) largest = std::max(largest, -dot(n[a], n[b]));
  return largest;
}

double scaled_corner_gradients(const std::array<const double*, 4>& p, std::array<Vec3, 4>& g) {
  const Vec3 e1 = sub(p[1], p[0]), e2 = sub(p[2], p[0]), e3 = sub(p[3], p[0]);
  g[1] = cross(e2, e3);
  g[2] = cross(e3, e1);
  g[3] = cross(e1, e2);
  for (int k = 0; k < 3; ++k) g[0][k] = -(g[1][k] + g[2][k] + g[3][k]);
  return dot(e1, g[1]);
}

double corner_stiffness_and_mass(const std::array<const double*, 4>& p, double velocity,
                                 std::array<double, 4>& k) {
  std::array<Vec3, 4> g;
  const double det = std::abs(scaled_corner_gradients(p, g));
  for (int c = 0; c < 4; ++c)
    k[c] = det > 0 ? dot(g[c], g[c]) / (6 * det) : std::numeric_limits<double>::infinity();
  return det / (24 * velocity * velocity);
}

double tet_stiffness(const std::array<const double*, 4>& p, double velocity) {
  std::array<Vec3, 4> g;
  const double det = scaled_corner_gradients(p, g);
  if (!(std::abs(det) > 0)) return std::numeric_limits<double>::infinity();
  const double sum = dot(g[0], g[0]) + dot(g[1], g[1]) + dot(g[2], g[2]) + dot(g[3], g[3]);
  return 4 * velocity * velocity * sum / (det * det);
}

std::size_t smooth_for_time_step(const std::vector<double>& boundary_points,
                                 std::vector<double>& interior_points,
                                 const std::vector<std::uint32_t>& tets,
                                 const std::vector<double>& velocity,
                                 const SmoothingOptions& options) {
  if (velocity.size() * 4 != tets.size())
    throw std::invalid_argument("smooth_for_time_step: one velocity per tet is needed");
  Smoother smoother(boundary_points, interior_points, tets, velocity);
  std::size_t moved = 0;
  for (int s = 0; s < options.sweeps; ++s) moved += smoother.sweep(options.share);
  return moved;
}

}  // namespace seistet::subdomain
