// SPDX-License-Identifier: AGPL-3.0-or-later
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <condition_variable>
#include <map>
#include <mutex>
#include <thread>

#include "quality/time_step.h"

namespace seistet::quality {
namespace {

std::vector<std::uint64_t> identity_ids(std::size_t n) {
  std::vector<std::uint64_t> ids(n);
  for (std::size_t i = 0; i < n; ++i) ids[i] = i;
  return ids;
}

// The lattice's operator, with `moved` displaced by `shift` in every tet that holds it.
AcousticOperator lattice_operator(const PeriodicLattice& lattice, double velocity,
                                  std::uint32_t moved = UINT32_MAX,
                                  std::array<double, 3> shift = {0, 0, 0}) {
  AcousticOperator op(identity_ids(lattice.vertex_count), 0);
  for (std::size_t t = 0; t < lattice.tets.size(); ++t) {
    auto corners = lattice.corners[t];
    for (int c = 0; c < 4; ++c) {
      if (lattice.tets[t][c] != moved) continue;
      for (int k = 0; k < 3; ++k) corners[c][k] += shift[k];
    }
    op.add_tet(lattice.tets[t],
               {corners[0].data(), corners[1].data(), corners[2].data(), corners[3].data()},
               velocity);
  }
  return op;
}

// lambda_max of M^-1/2 K M^-1/2 by a dense eigensolver, the matrix built column by column.
double dense_lambda_max(const AcousticOperator& op) {
  const std::size_t n = op.vertex_count();
  Eigen::MatrixXd a(n, n);
  const AcousticOperator::SparseRows k = op.stiffness_rows(2);
  std::vector<double> x(n), y(n);
  for (std::size_t j = 0; j < n; ++j) {
    std::fill(x.begin(), x.end(), 0.0);
    x[j] = 1 / std::sqrt(op.mass()[j]);
    k.multiply(x, y, 2);
    for (std::size_t i = 0; i < n; ++i) a(i, j) = y[i] / std::sqrt(op.mass()[i]);
  }
  return Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(a, Eigen::EigenvaluesOnly)
      .eigenvalues()
      .maxCoeff();
}

TEST(TimeStep, SingleRegularTetHasTheAnalyticStep) {
  // Regular tet of edge a: M^-1 K has eigenvalue 8 v^2 / a^2 (three times), so dt = a / (sqrt 2 v).
  const double s = 1.5, a = 2 * std::sqrt(2.0) * s, v = 2500;
  const double p[4][3] = {{s, s, s}, {s, -s, -s}, {-s, -s, s}, {-s, s, -s}};
  AcousticOperator op(identity_ids(4), 0);
  op.add_tet({0, 1, 2, 3}, {p[0], p[1], p[2], p[3]}, v);
  const StableStep step = stable_step(op);
  EXPECT_TRUE(step.converged);
  EXPECT_NEAR(step.dt, a / (std::sqrt(2.0) * v), 1e-12 * step.dt);
  EXPECT_NEAR(step.lambda_max, 8 * v * v / (a * a), 1e-9 * step.lambda_max);
}

TEST(TimeStep, LatticeStepMatchesADenseSolveAndTheInfiniteLattice) {
  const double a = 1 / bcc_mean_edge_per_side();  // mean edge 1
  const AcousticOperator four = lattice_operator(periodic_bcc_lattice(4, a), 1.0);
  const double dense = dense_lambda_max(four);
  const StableStep lanczos = stable_step(four, {}, {1e-12});
  EXPECT_TRUE(lanczos.converged);
  EXPECT_NEAR(lanczos.lambda_max, dense, 1e-9 * dense);
  // A larger period has the same largest eigenvalue: 4 cubes hold the fastest modes.
  const StableStep six =
      stable_step(lattice_operator(periodic_bcc_lattice(6, a), 1.0), {}, {1e-12});
  EXPECT_NEAR(six.lambda_max, dense, 1e-6 * dense);
  EXPECT_NEAR(bcc_step_per_edge(), 2 / std::sqrt(dense), 1e-9);
  // Between the regular tet's a / sqrt(2) and zero, as a lattice of near-regular tets must be.
  EXPECT_GT(bcc_step_per_edge(), 0.3);
  EXPECT_LT(bcc_step_per_edge(), 1 / std::sqrt(2.0));
}

TEST(TimeStep, SameStepAndModeOnAnyThreadCount) {
  // A distorted lattice (one vertex pushed), so that the mode is local and the sums matter;
  // 4394 vertices: two blocks of rows, built by different workers.
  const PeriodicLattice lattice = periodic_bcc_lattice(13, 1.0);
  const AcousticOperator op = lattice_operator(lattice, 1.0, 7, {0.3, -0.2, 0.1});
  StableStepOptions one, three;
  three.threads = 3;
  const StableStep a = stable_step(op, {}, one), b = stable_step(op, {}, three);
  EXPECT_EQ(a.lambda_max, b.lambda_max);
  EXPECT_EQ(a.iterations, b.iterations);
  EXPECT_EQ(a.mode_vertex, b.mode_vertex);
  EXPECT_EQ(a.mode_amplitude, b.mode_amplitude);
}

TEST(TimeStep, StepScalesWithEdgeOverVelocity) {
  const StableStep base = stable_step(lattice_operator(periodic_bcc_lattice(4, 1.0), 1.0));
  const StableStep scaled = stable_step(lattice_operator(periodic_bcc_lattice(4, 30.0), 3000.0));
  EXPECT_NEAR(scaled.dt, base.dt * 30 / 3000, 1e-6 * scaled.dt);
}

TEST(TimeStep, OneBadTetSetsTheStepAndLocatesTheMode) {
  const double a = 1.0;
  const int n = 6;
  const PeriodicLattice lattice = periodic_bcc_lattice(n, a);
  const double good = stable_step(lattice_operator(lattice, 1.0)).dt;
  // Push one cube centre 98 % of the way to the midpoint of a cube edge: the tet on that edge and
  // the next cube centre becomes a sliver (2 % of its height).
  const std::uint32_t moved = n * n * n + (2 * n + 3) * n + 2;
  const AcousticOperator op = lattice_operator(lattice, 1.0, moved, {0.49 * a, 0, -0.49 * a});
  const StableStep bad = stable_step(op);
  EXPECT_TRUE(bad.converged);
  EXPECT_LT(bad.dt, 0.5 * good);
  EXPECT_NEAR(bad.lambda_max, dense_lambda_max(op), 1e-6 * bad.lambda_max);
  // The mode sits on a corner of one of the flattened tets.
  bool on_flattened = false;
  for (std::size_t t = 0; t < lattice.tets.size(); ++t) {
    const auto& v = lattice.tets[t];
    const bool holds_moved = std::find(v.begin(), v.end(), moved) != v.end();
    const bool holds_mode = std::find(v.begin(), v.end(), bad.mode_vertex) != v.end();
    if (holds_moved && holds_mode) on_flattened = true;
  }
  EXPECT_TRUE(on_flattened) << "mode at vertex " << bad.mode_vertex;
  const AcousticOperator::Star star = op.star(moved);
  EXPECT_EQ(star.tets, 24u);  // a cube centre of the BCC lattice has 24 tets
  EXPECT_LT(star.min_dihedral, 15);
}

TEST(TimeStep, FlatTetGivesZeroStep) {
  const double p[4][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}};
  AcousticOperator op(identity_ids(4), 0);
  op.add_tet({0, 1, 2, 3}, {p[0], p[1], p[2], p[3]}, 1000);
  EXPECT_EQ(op.flat_tets(), 1u);
  EXPECT_EQ(stable_step(op).dt, 0);
}

// Two parts in two threads that meet at each collective call.
class TwoParts {
 public:
  Collective collective(int part) {
    Collective c;
    c.counts_shared = part == 0;
    c.sum_shared = [this, part](double* v, std::size_t n) { sum(part, v, n); };
    c.sum = c.sum_shared;
    c.max = [this, part](double* v, std::size_t n) { combine(part, v, n, true); };
    return c;
  }

 private:
  void barrier() {
    std::unique_lock<std::mutex> lock(mutex_);
    const long generation = generation_;
    if (++arrived_ == 2) {
      arrived_ = 0;
      ++generation_;
      wake_.notify_all();
    } else {
      wake_.wait(lock, [&] { return generation_ != generation; });
    }
  }
  void sum(int part, double* values, std::size_t n) { combine(part, values, n, false); }
  void combine(int part, double* values, std::size_t n, bool largest) {
    data_[part] = values;
    barrier();
    if (part == 0) {
      for (std::size_t i = 0; i < n; ++i) {
        const double a = data_[0][i], b = data_[1][i];
        data_[0][i] = data_[1][i] = largest ? std::max(a, b) : a + b;
      }
    }
    barrier();
  }
  std::mutex mutex_;
  std::condition_variable wake_;
  int arrived_ = 0;
  long generation_ = 0;
  std::array<double*, 2> data_{};
};

TEST(TimeStep, SplitMeshGivesTheWholeMeshStep) {
  const PeriodicLattice lattice = periodic_bcc_lattice(4, 10.0);
  // Velocity varies by tet so that the parts differ; part 0 takes the tets of the low half.
  const auto velocity = [&](std::size_t t) { return 1500.0 + 40.0 * (t % 17); };
  const auto part_of = [&](std::size_t t) { return lattice.corners[t][0][0] < 20.0 ? 0 : 1; };
  std::vector<int> used(lattice.vertex_count, 0);
  for (std::size_t t = 0; t < lattice.tets.size(); ++t)
    for (const auto v : lattice.tets[t]) used[v] |= 1 << part_of(t);
  std::array<AcousticOperator, 2> parts{AcousticOperator({}, 0), AcousticOperator({}, 0)};
  for (int part = 0; part < 2; ++part) {
    // Local numbering: the vertices both parts hold (by global id), then this part's own.
    std::vector<std::uint64_t> ids;
    for (std::uint64_t v = 0; v < used.size(); ++v)
      if (used[v] == 3) ids.push_back(v);
    const std::size_t shared = ids.size();
    for (std::uint64_t v = 0; v < used.size(); ++v)
      if (used[v] == (1 << part)) ids.push_back(v);
    std::map<std::uint64_t, std::uint32_t> local;
    for (std::uint32_t i = 0; i < ids.size(); ++i) local[ids[i]] = i;
    parts[part] = AcousticOperator(ids, shared);
    for (std::size_t t = 0; t < lattice.tets.size(); ++t) {
      if (part_of(t) != part) continue;
      const auto& c = lattice.corners[t];
      std::array<std::uint32_t, 4> v;
      for (int k = 0; k < 4; ++k) v[k] = local.at(lattice.tets[t][k]);
      parts[part].add_tet(v, {c[0].data(), c[1].data(), c[2].data(), c[3].data()}, velocity(t));
    }
  }
  AcousticOperator whole(identity_ids(lattice.vertex_count), 0);
  for (std::size_t t = 0; t < lattice.tets.size(); ++t) {
    const auto& c = lattice.corners[t];
    whole.add_tet(lattice.tets[t], {c[0].data(), c[1].data(), c[2].data(), c[3].data()},
                  velocity(t));
  }
  const StableStep expected = stable_step(whole);
  TwoParts meeting;
  std::array<StableStep, 2> got;
  std::thread other([&] { got[1] = stable_step(parts[1], meeting.collective(1)); });
  got[0] = stable_step(parts[0], meeting.collective(0));
  other.join();
  for (int part = 0; part < 2; ++part) {
    EXPECT_NEAR(got[part].lambda_max, expected.lambda_max, 1e-9 * expected.lambda_max);
    EXPECT_EQ(got[part].iterations, expected.iterations);
  }
  // The part holding the largest amplitude names the whole mesh's mode vertex.
  const int best = got[0].mode_amplitude >= got[1].mode_amplitude ? 0 : 1;
  EXPECT_EQ(parts[best].global_id(got[best].mode_vertex), expected.mode_vertex);
}

TEST(TimeStep, TheLatticeItselfScoresOneAgainstTheIdeal) {
  // The figures the lattice itself would report (its step and vertex count for mean edge h at
  // fmax * epw = v / h) give ratios of exactly 1; a TetMesh of the lattice cannot be periodic, so
  // they are put in by hand.
  TimeStepReport report;
  report.dt_stable = bcc_step_per_edge() * 2.0 / 1000;  // lattice of mean edge 2 m at 1000 m/s
  report.vertices = 2000;
  // 1000 cubes' worth of volume at h = 2: side a = 2 / m, 2 vertices per cube.
  const double side = 2 / bcc_mean_edge_per_side();
  compare_to_ideal(report, 1000 * side * side * side / 1e9, 1, 1000 / 2.0 / 4, 4);
  EXPECT_NEAR(report.dt_ratio, 1, 1e-12);
  EXPECT_NEAR(report.vertex_ratio, 1, 1e-12);
  EXPECT_NEAR(report.work_ratio, 1, 1e-12);
}

// An elastic lattice sized by vs (h = vs / (fmax epw)) in a medium of vp = 1.8 vs is the ideal
// for that sizing: it scores 1, while against the vp-sized ideal it would read a step vs / vp
// and (vp / vs)^3 the vertices.
TEST(TimeStep, ALatticeSizedByVsScoresOneAgainstTheVsSizedIdeal) {
  const double vs = 1000, vp = 1800, h = 20, epw = 4, fmax = vs / h / epw;
  const PeriodicLattice lattice = periodic_bcc_lattice(4, h / bcc_mean_edge_per_side());
  AcousticOperator elastic(identity_ids(lattice.vertex_count), 0),
      by_vp(identity_ids(lattice.vertex_count), 0);
  for (std::size_t t = 0; t < lattice.tets.size(); ++t) {
    const auto& c = lattice.corners[t];
    elastic.add_tet(lattice.tets[t], {c[0].data(), c[1].data(), c[2].data(), c[3].data()}, vp, h,
                    vs);
    by_vp.add_tet(lattice.tets[t], {c[0].data(), c[1].data(), c[2].data(), c[3].data()}, vp, h);
  }
  EXPECT_DOUBLE_EQ(elastic.min_sizing_over_velocity(), vs / vp);
  for (const AcousticOperator* op : {&elastic, &by_vp}) {
    TimeStepReport report;
    report.dt_stable = stable_step(*op, {}, {1e-12}).dt;
    report.vertices = lattice.vertex_count;
    compare_to_ideal(report, op->volume_over_sizing_velocity_cubed(),
                     op->min_sizing_over_velocity(), fmax, epw);
    const double expected = op == &elastic ? 1 : vs / vp;
    EXPECT_NEAR(report.dt_ratio, expected, 1e-6);
    EXPECT_NEAR(report.vertex_ratio, op == &elastic ? 1 : std::pow(vp / vs, 3), 1e-9);
  }
  // The star's target over sizing velocity is 1 / (fmax epw) where the size is the vs target.
  EXPECT_NEAR(elastic.star(0).min_target_over_sizing_velocity * fmax * epw, 1, 1e-6);
}

TEST(TimeStep, SiteKinds) {
  const std::array<double, 3> lo{0, 0, 0}, hi{10, 20, 30};
  EXPECT_EQ(site_kind({0, 20, 30}, lo, hi, true), "box corner");
  EXPECT_EQ(site_kind({0, 5, 30}, lo, hi, true), "box edge");
  EXPECT_EQ(site_kind({3, 5, 30}, lo, hi, true), "box face");
  EXPECT_EQ(site_kind({3, 5, 7}, lo, hi, true), "interface");
  EXPECT_EQ(site_kind({3, 5, 7}, lo, hi, false), "interior");
}

}  // namespace
}  // namespace seistet::quality
