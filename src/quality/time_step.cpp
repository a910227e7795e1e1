// SPDX-License-Identifier: AGPL-3.0-or-later
#include "quality/time_step.h"

#include <fmt/format.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "core/parallel.h"
#include "core/vec3.h"
#include "quality/quality.h"

namespace seistet::quality {

namespace {

constexpr double kInfinity = std::numeric_limits<double>::infinity();

// Index of entry (a, b), a <= b, in the row-wise upper triangle of a 4 x 4 matrix.
constexpr int kUpper[4][4] = {{0, 1, 2, 3}, {1, 4, 5, 6}, {2, 5, 7, 8}, {3, 6, 8, 9}};

// A number in [0, 1) that depends on `id` only (splitmix64).
double unit_hash(std::uint64_t id) {
  std::uint64_t z = id + 0x9e3779b97f4a7c15ULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  z ^= z >> 31;
  return static_cast<double>(z >> 11) * 0x1.0p-53;
}

// The vector space of M^-1/2 K M^-1/2 over the parts: one entry per local vertex, shared entries
// equal on every part.
class Space {
 public:
  Space(const AcousticOperator& op, const Collective& collective, int threads)
      : op_(op),
        collective_(collective),
        threads_(threads),
        scale_(op.mass()),
        diagonal_(op.vertex_count(), 0.0) {
    sum_shared(scale_);
    for (double& s : scale_) s = s > 0 ? 1 / std::sqrt(s) : 0;
    // This part's rows of M^-1/2 K M^-1/2 (the masses are summed over the parts, the
    // stiffness only once the product is: sum_shared after each one).
    matrix_ = op.stiffness_rows(threads);
    for (std::size_t i = 0; i < scale_.size(); ++i) {
      for (std::size_t e = matrix_.row_start[i]; e < matrix_.row_start[i + 1]; ++e)
        matrix_.value[e] *= scale_[i] * scale_[matrix_.column[e]];
    }
    op.add_stiffness_diagonal(diagonal_);
    sum_shared(diagonal_);
    for (std::size_t i = 0; i < diagonal_.size(); ++i) {
      diagonal_[i] *= scale_[i] * scale_[i];
      largest_diagonal_ = std::max(largest_diagonal_, diagonal_[i]);
    }
    if (collective_.max) collective_.max(&largest_diagonal_, 1);
  }

  /// max_i A_ii: the Rayleigh quotient of a unit vector, so lambda_max is at least this.
  double largest_diagonal() const { return largest_diagonal_; }

  std::size_t size() const { return scale_.size(); }

  double dot(const std::vector<double>& a, const std::vector<double>& b) const {
    double sum = 0;
    for (std::size_t i = collective_.counts_shared ? 0 : op_.shared_count(); i < a.size(); ++i)
      sum += a[i] * b[i];
    if (collective_.sum) collective_.sum(&sum, 1);
    return sum;
  }

  // y = M^-1/2 K M^-1/2 x.
  void apply(const std::vector<double>& x, std::vector<double>& y) const {
    matrix_.multiply(x, y, threads_);
    sum_shared(y);
  }

  // The same start on every split of the mesh: a random sign per global vertex id, times A_ii.
  // The fastest modes are local and oscillate, so weighting the stiff vertices gives the start a
  // fair share of them; a positive smooth start has almost none, and Lanczos then settles on a
  // lower eigenvalue for many steps.
  std::vector<double> start() const {
    std::vector<double> q(size());
    for (std::size_t i = 0; i < q.size(); ++i) {
      const double sign = unit_hash(op_.global_id(static_cast<std::uint32_t>(i))) < 0.5 ? -1 : 1;
      q[i] = sign * diagonal_[i];
    }
    const double norm = std::sqrt(dot(q, q));
    if (norm > 0)
      for (double& v : q) v /= norm;
    return q;
  }

 private:
  void sum_shared(std::vector<double>& v) const {
    if (collective_.sum_shared) collective_.sum_shared(v.data(), op_.shared_count());
  }

  const AcousticOperator& op_;
  const Collective& collective_;
  int threads_;
  std::vector<double> scale_;     ///< M^-1/2
  std::vector<double> diagonal_;  ///< A_ii
  double largest_diagonal_ = 0;
  AcousticOperator::SparseRows matrix_;  ///< this part's rows of A = M^-1/2 K M^-1/2
};

// The Lanczos recurrence from space.start(): calls visit(j, q_j) for each basis vector, and
// stop(alpha, beta, b) after each step (alpha has j + 1 entries, beta j, b is the next
// off-diagonal entry); ends when stop says so or
// the Krylov space is exhausted (then the tridiagonal matrix's eigenvalues are exact).
struct Tridiagonal {
  std::vector<double> alpha, beta;  ///< diagonal, off-diagonal
  bool exhausted = false;
};
template <typename Visit, typename Stop>
Tridiagonal lanczos(const Space& space, Visit visit, Stop stop) {
  Tridiagonal t;
  auto& [alpha, beta, exhausted] = t;
  std::vector<double> q = space.start(), q_previous(space.size(), 0.0), w;
  double beta_previous = 0, scale = 0;
  for (int j = 0;; ++j) {
    visit(j, q);
    space.apply(q, w);
    for (std::size_t i = 0; i < w.size(); ++i) w[i] -= beta_previous * q_previous[i];
    const double a = space.dot(w, q);
    for (std::size_t i = 0; i < w.size(); ++i) w[i] -= a * q[i];
    const double b = std::sqrt(space.dot(w, w));
    alpha.push_back(a);
    scale = std::max(scale, std::abs(a) + b);
    if (stop(alpha, beta, b)) break;
    if (!(b > 1e-12 * scale)) {
      exhausted = true;
      break;
    }
    beta.push_back(b);
    std::swap(q_previous, q);
    for (std::size_t i = 0; i < w.size(); ++i) q[i] = w[i] / b;
    beta_previous = b;
  }
  return t;
}

Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> tridiagonal_eigen(const std::vector<double>& alpha,
                                                                 const std::vector<double>& beta,
                                                                 int options) {
  const Eigen::Index m = static_cast<Eigen::Index>(alpha.size());
  Eigen::VectorXd diagonal = Eigen::Map<const Eigen::VectorXd>(alpha.data(), m);
  Eigen::VectorXd off = Eigen::Map<const Eigen::VectorXd>(beta.data(), m - 1);
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> solver;
  solver.computeFromTridiagonal(diagonal, off, options);
  return solver;
}

}  // namespace

AcousticOperator::AcousticOperator(std::vector<std::uint64_t> global_ids, std::size_t shared)
    : global_ids_(std::move(global_ids)),
      shared_(shared),
      mass_(global_ids_.size(), 0.0),
      position_(global_ids_.size(), Vec3{0, 0, 0}) {
  if (shared_ > global_ids_.size())
    throw std::invalid_argument("AcousticOperator: more shared vertices than vertices");
}

void AcousticOperator::add_tet(const std::array<std::uint32_t, 4>& v,
                               const std::array<const double*, 4>& p, double velocity,
                               double target_size, double sizing_velocity) {
  for (const std::uint32_t k : v) {
    if (k >= global_ids_.size())
      throw std::invalid_argument("AcousticOperator: vertex id out of range");
  }
  if (!(velocity > 0)) throw std::invalid_argument("AcousticOperator: velocity must be positive");
  if (!(sizing_velocity >= 0))
    throw std::invalid_argument("AcousticOperator: sizing velocity must not be negative");
  if (sizing_velocity == 0) sizing_velocity = velocity;
  const Vec3 e1 = sub(p[1], p[0]), e2 = sub(p[2], p[0]), e3 = sub(p[3], p[0]);
  const double det = dot(e1, cross(e2, e3));  // 6 V, signed
  if (!(det != 0) || !std::isfinite(det)) {
    ++flat_tets_;
    return;
  }
  std::array<Vec3, 4> gradient{Vec3{}, cross(e2, e3), cross(e3, e1), cross(e1, e2)};
  for (int c = 1; c < 4; ++c) {
    for (int k = 0; k < 3; ++k) {
      gradient[c][k] /= det;
      gradient[0][k] -= gradient[c][k];
    }
  }
  const double volume = std::abs(det) / 6;
  std::array<double, 10> k{};
  for (int a = 0; a < 4; ++a) {
    for (int b = a; b < 4; ++b) k[kUpper[a][b]] = volume * dot(gradient[a], gradient[b]);
  }
  tets_.push_back(v);
  stiffness_.push_back(k);
  target_over_sizing_velocity_.push_back(target_size > 0
                                             ? static_cast<float>(target_size / sizing_velocity)
                                             : std::numeric_limits<float>::infinity());
  for (int c = 0; c < 4; ++c) {
    mass_[v[c]] += volume / (4 * velocity * velocity);
    position_[v[c]] = {p[c][0], p[c][1], p[c][2]};
  }
  volume_over_sizing_v3_ += volume / (sizing_velocity * sizing_velocity * sizing_velocity);
  min_sizing_over_velocity_ = std::min(min_sizing_over_velocity_, sizing_velocity / velocity);
}

void AcousticOperator::SparseRows::multiply(const std::vector<double>& x, std::vector<double>& y,
                                            int threads) const {
  const std::size_t rows = row_start.size() - 1;
  y.resize(rows);
  run_parallel_ranges(
      static_cast<std::int64_t>(rows), threads, [&](std::int64_t first, std::int64_t last) {
        for (auto i = static_cast<std::size_t>(first); i < static_cast<std::size_t>(last); ++i) {
          double sum = 0;
          for (std::size_t e = row_start[i]; e < row_start[i + 1]; ++e)
            sum += value[e] * x[column[e]];
          y[i] = sum;
        }
      });
}

AcousticOperator::SparseRows AcousticOperator::stiffness_rows(int threads) const {
  const std::size_t n = vertex_count();
  // The corners at each vertex, in tet order (4 t + corner).
  std::vector<std::size_t> corner_start(n + 1, 0);
  for (const auto& v : tets_)
    for (const std::uint32_t k : v) ++corner_start[k + 1];
  for (std::size_t i = 0; i < n; ++i) corner_start[i + 1] += corner_start[i];
  std::vector<std::size_t> corners(corner_start.back()),
      next(corner_start.begin(), corner_start.end() - 1);
  for (std::size_t t = 0; t < tets_.size(); ++t)
    for (int a = 0; a < 4; ++a) corners[next[tets_[t][a]]++] = 4 * t + a;

  // Row i's columns: the vertices of its corners' tets in the order they first appear, each
  // value summed in tet order. Rows come in blocks, each block's columns and values built on
  // its own by one worker (with a map from vertex to its place in the current row), then
  // joined in block order: the same rows on any thread count.
  constexpr std::size_t kBlockRows = 4096;
  struct Block {
    std::vector<std::uint32_t> column;
    std::vector<double> value;
  };
  std::vector<Block> blocks((n + kBlockRows - 1) / kBlockRows);
  SparseRows rows;
  rows.row_start.assign(n + 1, 0);
  std::vector<std::size_t> workers(static_cast<std::size_t>(std::max(1, threads)));
  for (std::size_t w = 0; w < workers.size(); ++w) workers[w] = w;
  run_parallel(workers, threads, [&](std::size_t w) {
    constexpr std::size_t kNone = std::numeric_limits<std::size_t>::max();
    std::vector<std::size_t> place(n, kNone);
    for (std::size_t b = w; b < blocks.size(); b += workers.size()) {
      Block& block = blocks[b];
      for (std::size_t i = b * kBlockRows; i < std::min(n, (b + 1) * kBlockRows); ++i) {
        const std::size_t row = block.column.size();
        for (std::size_t c = corner_start[i]; c < corner_start[i + 1]; ++c) {
          const std::size_t t = corners[c] / 4;
          const int a = static_cast<int>(corners[c] % 4);
          for (int k = 0; k < 4; ++k) {
            const std::uint32_t column = tets_[t][k];
            if (place[column] == kNone) {
              place[column] = block.column.size();
              block.column.push_back(column);
              block.value.push_back(0.0);
            }
            block.value[place[column]] += stiffness_[t][kUpper[a][k]];
          }
        }
        rows.row_start[i + 1] = block.column.size() - row;
        for (std::size_t e = row; e < block.column.size(); ++e) place[block.column[e]] = kNone;
      }
    }
  });
  for (std::size_t i = 0; i < n; ++i) rows.row_start[i + 1] += rows.row_start[i];
  rows.column.reserve(rows.row_start.back());
  rows.value.reserve(rows.row_start.back());
  for (Block& block : blocks) {
    rows.column.insert(rows.column.end(), block.column.begin(), block.column.end());
    rows.value.insert(rows.value.end(), block.value.begin(), block.value.end());
    block = Block{};
  }
  return rows;
}

void AcousticOperator::add_stiffness_diagonal(std::vector<double>& y) const {
  for (std::size_t t = 0; t < tets_.size(); ++t) {
    for (int a = 0; a < 4; ++a) y[tets_[t][a]] += stiffness_[t][kUpper[a][a]];
  }
}

AcousticOperator::Star AcousticOperator::star(std::uint32_t v) const {
  Star s;
  s.position = position_.at(v);
  for (std::size_t t = 0; t < tets_.size(); ++t) {
    if (std::find(tets_[t].begin(), tets_[t].end(), v) == tets_[t].end()) continue;
    ++s.tets;
    const auto& v = tets_[t];
    const std::array<const double*, 4> corners{position_[v[0]].data(), position_[v[1]].data(),
                                               position_[v[2]].data(), position_[v[3]].data()};
    s.min_dihedral = std::min(s.min_dihedral, tet_shape(corners).min_dihedral);
    s.min_target_over_sizing_velocity =
        std::min<double>(s.min_target_over_sizing_velocity, target_over_sizing_velocity_[t]);
  }
  return s;
}

StableStep stable_step(const AcousticOperator& op, const Collective& collective,
                       const StableStepOptions& options) {
  StableStep result;
  double flat = static_cast<double>(op.flat_tets());
  if (collective.sum) collective.sum(&flat, 1);
  if (flat > 0) {
    result.lambda_max = std::numeric_limits<double>::infinity();
    result.converged = true;
    return result;
  }
  const Space space(op, collective, options.threads);
  constexpr int kCheckEvery = 10;
  double last_check = 0;
  // Settled: the largest Ritz value moved by less than `options.tolerance` over the last
  // kCheckEvery steps, its residual bound |b s_last| puts an eigenvalue within 1e-3 of it, and it
  // is not below max_i A_ii (which lambda_max is not: stalling on a lower eigenvalue fails this).
  const auto converged = [&](const std::vector<double>& alpha, const std::vector<double>& beta,
                             double b) {
    const int steps = static_cast<int>(alpha.size());
    if (steps >= options.max_iterations) return true;
    if (steps % kCheckEvery != 0) return false;
    const auto solver = tridiagonal_eigen(alpha, beta, Eigen::ComputeEigenvectors);
    const double top = solver.eigenvalues()(steps - 1);
    const double residual = std::abs(b * solver.eigenvectors()(steps - 1, steps - 1));
    const bool settled = std::abs(top - last_check) <= options.tolerance * std::abs(top) &&
                         residual <= 1e-3 * std::abs(top) &&
                         top >= (1 - 1e-9) * space.largest_diagonal();
    last_check = top;
    result.converged = settled;
    return settled;
  };
  const Tridiagonal t = lanczos(
      space, [](int, const std::vector<double>&) {}, converged);
  const std::vector<double>&alpha = t.alpha, &beta = t.beta;
  const int m = static_cast<int>(alpha.size());
  if (t.exhausted) result.converged = true;
  result.iterations = m;
  const auto solver = tridiagonal_eigen(alpha, beta, Eigen::ComputeEigenvectors);
  result.lambda_max = solver.eigenvalues()(m - 1);
  result.dt = result.lambda_max > 0 ? 2 / std::sqrt(result.lambda_max)
                                    : std::numeric_limits<double>::infinity();

  // The Ritz vector of lambda_max: the same recurrence again, summing s_j q_j.
  const Eigen::VectorXd s = solver.eigenvectors().col(m - 1);
  std::vector<double> mode(space.size(), 0.0);
  lanczos(
      space,
      [&](int j, const std::vector<double>& q) {
        for (std::size_t i = 0; i < q.size(); ++i) mode[i] += s(j) * q[i];
      },
      [m](const std::vector<double>& a, const std::vector<double>&, double) {
        return static_cast<int>(a.size()) >= m;
      });
  for (std::size_t i = 0; i < mode.size(); ++i) {
    const double amplitude = std::abs(mode[i]);
    const auto v = static_cast<std::uint32_t>(i);
    if (amplitude > result.mode_amplitude || (amplitude == result.mode_amplitude &&
                                              op.global_id(v) < op.global_id(result.mode_vertex))) {
      result.mode_amplitude = amplitude;
      result.mode_vertex = v;
    }
  }
  return result;
}

PeriodicLattice periodic_bcc_lattice(int n, double a) {
  if (n < 2) throw std::invalid_argument("periodic_bcc_lattice: n must be at least 2");
  PeriodicLattice lattice;
  const auto cubes = static_cast<std::uint32_t>(n) * n * n;
  lattice.vertex_count = 2 * static_cast<std::size_t>(cubes);
  const auto corner_id = [n](std::array<int, 3> c) {
    return static_cast<std::uint32_t>(((c[0] % n) * n + c[1] % n) * n + c[2] % n);
  };
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      for (int k = 0; k < n; ++k) {
        const std::array<int, 3> cube{i, j, k};
        const Vec3 centre{(i + 0.5) * a, (j + 0.5) * a, (k + 0.5) * a};
        for (int axis = 0; axis < 3; ++axis) {
          // The centres of this cube and the next one along `axis`, and the 4 edges of the
          // square face between them.
          std::array<int, 3> next = cube;
          ++next[axis];
          Vec3 next_centre = centre;
          next_centre[axis] += a;
          const int u = (axis + 1) % 3, w = (axis + 2) % 3;
          constexpr int kSquare[5][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}, {0, 0}};
          for (int e = 0; e < 4; ++e) {
            std::array<std::array<double, 3>, 4> corners{centre, next_centre, Vec3{}, Vec3{}};
            std::array<std::uint32_t, 4> ids{cubes + corner_id(cube), cubes + corner_id(next), 0,
                                             0};
            for (int end = 0; end < 2; ++end) {
              std::array<int, 3> c = cube;
              c[axis] += 1;
              c[u] += kSquare[e + end][0];
              c[w] += kSquare[e + end][1];
              ids[2 + end] = corner_id(c);
              corners[2 + end] = {c[0] * a, c[1] * a, c[2] * a};
            }
            lattice.tets.push_back(ids);
            lattice.corners.push_back(corners);
          }
        }
      }
    }
  }
  return lattice;
}

double bcc_mean_edge_per_side() { return (2 + 2 * std::sqrt(3.0)) / 6; }

double bcc_step_per_edge() {
  // Mean edge 1, velocity 1. The fastest modes of the lattice are periodic over 2 cubes, so
  // 4 cubes a side hold them (the test checks that 6 give the same value).
  static const double factor = [] {
    const PeriodicLattice lattice = periodic_bcc_lattice(4, 1 / bcc_mean_edge_per_side());
    std::vector<std::uint64_t> ids(lattice.vertex_count);
    for (std::size_t i = 0; i < ids.size(); ++i) ids[i] = i;
    AcousticOperator op(std::move(ids), 0);
    for (std::size_t t = 0; t < lattice.tets.size(); ++t) {
      const auto& c = lattice.corners[t];
      op.add_tet(lattice.tets[t], {c[0].data(), c[1].data(), c[2].data(), c[3].data()}, 1.0);
    }
    return stable_step(op, {}, {1e-12}).dt;
  }();
  return factor;
}

double bcc_vertices_per_volume(double h) {
  const double side = h / bcc_mean_edge_per_side();
  return 2 / (side * side * side);
}

void compare_to_ideal(TimeStepReport& report, double volume_over_sizing_velocity_cubed,
                      double min_sizing_over_velocity, double fmax, double epw) {
  const double per_wavelength = fmax * epw;
  report.min_sizing_over_velocity = min_sizing_over_velocity;
  report.dt_ideal = bcc_step_per_edge() * min_sizing_over_velocity / per_wavelength;
  // The lattice's vertices per volume for h = s / (fmax epw), integrated over the tets.
  report.ideal_vertices = bcc_vertices_per_volume(1.0) * std::pow(per_wavelength, 3) *
                          volume_over_sizing_velocity_cubed;
  report.dt_ratio = report.dt_ideal > 0 ? report.dt_stable / report.dt_ideal : 0;
  report.vertex_ratio =
      report.ideal_vertices > 0 ? static_cast<double>(report.vertices) / report.ideal_vertices : 0;
  report.work_ratio = report.dt_ratio > 0 ? report.vertex_ratio / report.dt_ratio
                                          : std::numeric_limits<double>::infinity();
}

std::string site_kind(const std::array<double, 3>& p, const std::array<double, 3>& lo,
                      const std::array<double, 3>& hi, bool on_surface) {
  int faces = 0;
  for (int k = 0; k < 3; ++k) {
    const double tolerance = 1e-9 * std::max(hi[k] - lo[k], 1.0);
    if (std::abs(p[k] - lo[k]) <= tolerance || std::abs(p[k] - hi[k]) <= tolerance) ++faces;
  }
  if (faces == 3) return "box corner";
  if (faces == 2) return "box edge";
  if (faces == 1) return "box face";
  return on_surface ? "interface" : "interior";
}

TimeStepReport measure_time_step(const TetMesh& mesh, std::size_t surface_vertices, double fmax,
                                 double epw, bool size_by_vs) {
  const std::size_t n = mesh.vertex_count();
  if (n > std::numeric_limits<std::uint32_t>::max())
    throw std::invalid_argument("measure_time_step: too many vertices for one process");
  if (mesh.velocity.size() != mesh.tet_count())
    throw std::invalid_argument("measure_time_step: the mesh needs one velocity per tet");
  std::vector<std::uint64_t> ids(n);
  for (std::size_t i = 0; i < n; ++i) ids[i] = i;
  AcousticOperator op(std::move(ids), 0);
  std::array<double, 3> lo{kInfinity, kInfinity, kInfinity}, hi{-kInfinity, -kInfinity, -kInfinity};
  for (std::size_t i = 0; i < mesh.coords.size(); ++i) {
    lo[i % 3] = std::min(lo[i % 3], mesh.coords[i]);
    hi[i % 3] = std::max(hi[i % 3], mesh.coords[i]);
  }
  for (std::size_t t = 0; t < mesh.tet_count(); ++t) {
    std::array<std::uint32_t, 4> v;
    std::array<const double*, 4> p;
    for (int c = 0; c < 4; ++c) {
      v[c] = static_cast<std::uint32_t>(mesh.tets[4 * t + c]);
      p[c] = &mesh.coords.at(3 * static_cast<std::size_t>(v[c]));
    }
    const double vs = size_by_vs && t < mesh.vs.size() ? mesh.vs[t] : 0.0;
    op.add_tet(v, p, mesh.velocity[t], t < mesh.target_size.size() ? mesh.target_size[t] : 0.0,
               vs > 0 ? vs : 0.0);
  }
  const StableStep step = stable_step(op);
  TimeStepReport report;
  report.dt_stable = step.dt;
  report.iterations = step.iterations;
  report.converged = step.converged;
  report.vertices = n;
  if (step.mode_amplitude >= 0) {
    const AcousticOperator::Star star = op.star(step.mode_vertex);
    report.mode_vertex = step.mode_vertex;
    report.mode_position = star.position;
    report.mode_site = site_kind(star.position, lo, hi, step.mode_vertex < surface_vertices);
    report.mode_tets = star.tets;
    report.mode_min_dihedral = star.min_dihedral;
    report.mode_target_ratio = star.min_target_over_sizing_velocity * fmax * epw;
  }
  compare_to_ideal(report, op.volume_over_sizing_velocity_cubed(), op.min_sizing_over_velocity(),
                   fmax, epw);
  return report;
}

std::string to_json(const TimeStepReport& r) {
  using nlohmann::json;
  const auto finite = [](double x) { return std::isfinite(x) ? json(x) : json(nullptr); };
  json j = {{"dt_stable_s", finite(r.dt_stable)},
            {"dt_ideal_s", finite(r.dt_ideal)},
            {"dt_ratio", finite(r.dt_ratio)},
            {"min_sizing_over_velocity", r.min_sizing_over_velocity},
            {"vertices", r.vertices},
            {"ideal_vertices", finite(r.ideal_vertices)},
            {"vertex_ratio", finite(r.vertex_ratio)},
            {"work_ratio", finite(r.work_ratio)},
            {"lanczos_iterations", r.iterations},
            {"converged", r.converged},
            {"fastest_mode",
             {{"vertex", r.mode_vertex},
              {"xyz", r.mode_position},
              {"site", r.mode_site},
              {"tets", r.mode_tets},
              {"min_dihedral_deg", r.mode_min_dihedral},
              {"target_over_wavelength_target", finite(r.mode_target_ratio)}}},
            {"seconds", r.seconds}};
  return j.dump(2);
}

std::string summary(const TimeStepReport& r) {
  std::string line = fmt::format(
      "time step: {:.4g} s = {:.3f} of the ideal lattice's, vertices {:.2f}x, solver work {:.2f}x "
      "the ideal; fastest mode at ({:.1f}, {:.1f}, {:.1f}), {}, {} tets, min dihedral {:.1f} deg",
      r.dt_stable, r.dt_ratio, r.vertex_ratio, r.work_ratio, r.mode_position[0], r.mode_position[1],
      r.mode_position[2], r.mode_site, r.mode_tets, r.mode_min_dihedral);
  if (std::isfinite(r.mode_target_ratio))
    line += fmt::format(", target size {:.2f} of the wavelength's", r.mode_target_ratio);
  return line + "\n";
}

}  // namespace seistet::quality
