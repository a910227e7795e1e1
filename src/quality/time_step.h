// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// The stable time step an explicit wave solver gets from a mesh, against an ideal lattice.
//
// The operator is the mass-lumped P1 discretisation of the acoustic wave equation
// (1 / v^2) p_tt = lap p (constant density): per tet the stiffness K_ij = |V| grad phi_i . grad
// phi_j and a lumped mass |V| / (4 v^2) at each corner. Leapfrog is stable for
// dt < 2 / sqrt(lambda_max(M^-1 K)); lambda_max comes from Lanczos on M^-1/2 K M^-1/2, matrix
// free. The ideal is the same operator on the periodic BCC lattice (the near-regular lattice of
// the medical paper), whose step is a constant times its mean edge over the velocity.
//
// A mesh may be split into parts (MPI ranks): each part holds its own tets, and the first
// `shared` entries of its vertex vectors stand for vertices that other parts hold too;
// `Collective` sums over the parts. The default Collective is a single part.

#include <array>
#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "core/tet_mesh.h"

namespace seistet::quality {

class AcousticOperator {
 public:
  /// `global_ids`: per local vertex, its id in the whole mesh (the start vector depends on it
  /// only, so that every split of the mesh starts alike). The first `shared` local vertices may
  /// be held by other parts too; the others are this part's own.
  AcousticOperator(std::vector<std::uint64_t> global_ids, std::size_t shared);

  /// Adds the tet with local vertices `v` and corners `p` (x, y, z each; any orientation) in a
  /// medium of velocity `velocity` (m/s, > 0), meshed for the target edge `target_size` (m; 0
  /// when unknown) from the wave speed `sizing_velocity` (m/s: vs where an elastic model is
  /// sized by vs; 0 or absent: `velocity`). A flat tet (zero volume) makes the step 0.
  void add_tet(const std::array<std::uint32_t, 4>& v, const std::array<const double*, 4>& p,
               double velocity, double target_size = 0, double sizing_velocity = 0);

  std::size_t vertex_count() const { return global_ids_.size(); }
  std::size_t shared_count() const { return shared_; }
  std::size_t tet_count() const { return tets_.size(); }
  std::uint64_t global_id(std::uint32_t v) const { return global_ids_[v]; }
  std::uint64_t flat_tets() const { return flat_tets_; }
  /// Sum over this part's tets of volume / sizing velocity^3 (for the ideal vertex count).
  double volume_over_sizing_velocity_cubed() const { return volume_over_sizing_v3_; }
  /// Smallest sizing velocity / velocity over this part's tets (1 when sized by the velocity):
  /// the ideal lattice's step is set where it is smallest.
  double min_sizing_over_velocity() const { return min_sizing_over_velocity_; }

  /// The tets of this part around local vertex v: their count, smallest dihedral angle
  /// (degrees, 180 when there is none) and smallest target size over sizing velocity (s; +inf
  /// when none is known), and the vertex's position.
  struct Star {
    std::uint64_t tets = 0;
    double min_dihedral = 180;
    double min_target_over_sizing_velocity = std::numeric_limits<double>::infinity();
    std::array<double, 3> position{0, 0, 0};
  };
  Star star(std::uint32_t v) const;

  /// Lumped mass of this part's tets per local vertex.
  const std::vector<double>& mass() const { return mass_; }
  /// y += diag(K) over this part's tets.
  void add_stiffness_diagonal(std::vector<double>& y) const;

  /// A sparse matrix by rows: row i holds value[row_start[i] .. row_start[i + 1]) in the
  /// columns column[...].
  struct SparseRows {
    std::vector<std::size_t> row_start;
    std::vector<std::uint32_t> column;
    std::vector<double> value;
    /// y = this x, the rows spread over `threads` threads; each row sums in its stored order,
    /// so y does not depend on the thread count.
    void multiply(const std::vector<double>& x, std::vector<double>& y, int threads) const;
  };
  /// K over this part's tets, one row per local vertex, each entry summed in tet order (built on
  /// `threads` threads, the same on any count). Assembled once, a product reads about 15
  /// entries per vertex, where one over the tets reads 10 per tet (about 60 per vertex).
  SparseRows stiffness_rows(int threads) const;

 private:
  std::vector<std::uint64_t> global_ids_;
  std::size_t shared_;
  std::vector<std::array<std::uint32_t, 4>> tets_;
  std::vector<std::array<double, 10>> stiffness_;   ///< upper triangle of each 4 x 4, by rows
  std::vector<float> target_over_sizing_velocity_;  ///< per tet, s (+inf: unknown)
  std::vector<double> mass_;
  std::vector<std::array<double, 3>> position_;
  std::uint64_t flat_tets_ = 0;
  double volume_over_sizing_v3_ = 0;
  double min_sizing_over_velocity_ = 1;
};

/// How the parts of a split mesh combine; the default is one part, alone.
struct Collective {
  /// Sums entries [0, count) of `values` over the parts, in place (every part calls it).
  std::function<void(double* values, std::size_t count)> sum_shared;
  /// Whether this part counts the shared entries in inner products (exactly one part does).
  bool counts_shared = true;
  /// Sums `count` scalars over the parts, in place.
  std::function<void(double* values, std::size_t count)> sum;
  /// Takes the largest of `count` scalars over the parts, in place.
  std::function<void(double* values, std::size_t count)> max;
};

struct StableStep {
  double lambda_max = 0;  ///< of M^-1 K, 1/s^2 (+inf with a flat tet)
  double dt = 0;          ///< 2 / sqrt(lambda_max), s
  int iterations = 0;     ///< Lanczos steps
  bool converged = false;
  /// This part's vertex of largest amplitude in the fastest mode (mass-weighted), and that
  /// amplitude (the part holding the largest one over all parts holds the mode's centre).
  std::uint32_t mode_vertex = 0;
  double mode_amplitude = -1;
};

/// How stable_step iterates.
struct StableStepOptions {
  /// It stops when the largest Ritz value changed by less than this (relative) over 10 steps,
  /// its residual bound is below 1e-3 of it and it is at least max_i A_ii,
  double tolerance = 1e-7;
  /// or after this many steps (then `converged` is false).
  int max_iterations = 400;
  /// Threads for the products (the result does not depend on their count).
  int threads = 1;
};

/// Largest eigenvalue of M^-1 K by Lanczos, without reorthogonalisation, then its Ritz vector by
/// a second identical pass. A Ritz value never exceeds lambda_max, so dt errs long by about half
/// the relative error of lambda_max. Collective over the parts; every part gets the same
/// lambda_max and dt (to rounding: sums over parts may add in another order).
StableStep stable_step(const AcousticOperator& op, const Collective& collective = {},
                       const StableStepOptions& options = {});

/// The periodic BCC lattice of n^3 cubes of side a: cube corners (vertices 0 .. n^3-1) and cube
/// centres (n^3 .. 2n^3-1), 12 congruent tets per cube, each with its corners unwrapped so that
/// it is geometrically whole (4 edges a sqrt(3)/2 and 2 edges a).
struct PeriodicLattice {
  std::size_t vertex_count = 0;
  std::vector<std::array<std::uint32_t, 4>> tets;
  std::vector<std::array<std::array<double, 3>, 4>> corners;
};
PeriodicLattice periodic_bcc_lattice(int n, double a);

/// Mean edge of the BCC lattice tet over the cube side a: (2 + 2 sqrt(3)) / 6.
double bcc_mean_edge_per_side();
/// dt v / h of the operator on the BCC lattice of mean edge h (measured once, then cached).
double bcc_step_per_edge();
/// Vertices per unit volume of the BCC lattice of mean edge h: 2 per cube.
double bcc_vertices_per_volume(double h);

/// What the solver gets from a mesh, against the ideal: the BCC lattice sized by the unclamped
/// wavelength target h = s / (fmax epw) (s the sizing velocity: v, or vs where an elastic model
/// is sized by vs), whose step is bcc_step_per_edge() s / (v fmax epw) at the smallest s / v,
/// and whose vertex count is the integral of bcc_vertices_per_volume(h).
struct TimeStepReport {
  double dt_stable = 0, dt_ideal = 0;
  double dt_ratio = 0;  ///< dt_stable / dt_ideal
  /// Smallest sizing velocity / velocity (below 1 where an elastic mesh is sized by vs): the
  /// ideal's step is bcc_step_per_edge() times it over (fmax epw).
  double min_sizing_over_velocity = 1;
  std::uint64_t vertices = 0;
  double ideal_vertices = 0;
  double vertex_ratio = 0;  ///< vertices / ideal_vertices
  /// Solver work (unknowns over step) over the ideal's: vertex_ratio / dt_ratio.
  double work_ratio = 0;
  int iterations = 0;
  bool converged = false;
  /// Where the fastest mode has its largest amplitude: the vertex (global id, model
  /// coordinates), what it lies on, and the tets around it.
  std::uint64_t mode_vertex = 0;
  std::array<double, 3> mode_position{0, 0, 0};
  std::string mode_site;  ///< "box corner", "box edge", "box face", "interface" or "interior"
  std::uint64_t mode_tets = 0;
  double mode_min_dihedral = 0;  ///< degrees, smallest of those tets
  /// Smallest target size of those tets over the unclamped wavelength target s / (fmax epw):
  /// below 1 where the size field (grading, thickness bound, hmin) asked for smaller elements,
  /// so that the step is set by sizes rather than shapes. +inf when no target is known.
  double mode_target_ratio = std::numeric_limits<double>::infinity();
  double seconds = 0;
};

/// The ideal and the ratios of `report` (dt_stable, vertices and the mode filled in), for tets
/// whose volume / sizing velocity^3 sums to `volume_over_sizing_velocity_cubed`, the smallest
/// sizing velocity / velocity being `min_sizing_over_velocity` (1 when sized by the velocity).
void compare_to_ideal(TimeStepReport& report, double volume_over_sizing_velocity_cubed,
                      double min_sizing_over_velocity, double fmax, double epw);

/// "box corner", "box edge" or "box face" when `p` lies on 3, 2 or 1 faces of the box [lo, hi]
/// (to 1e-9 of its size), else "interface" when `on_surface`, else "interior".
std::string site_kind(const std::array<double, 3>& p, const std::array<double, 3>& lo,
                      const std::array<double, 3>& hi, bool on_surface);

/// The whole report of a mesh held in one process (positions in its local coordinates, site
/// "interface" for vertices below `surface_vertices`, the box being the mesh's bounding box).
/// Needs per-tet velocity; `size_by_vs`: the mesh was sized by its per-tet vs where vs > 0.
TimeStepReport measure_time_step(const TetMesh& mesh, std::size_t surface_vertices, double fmax,
                                 double epw, bool size_by_vs = false);

/// JSON object text and one summary line (model coordinates come from the caller).
std::string to_json(const TimeStepReport& report);
std::string summary(const TimeStepReport& report);

}  // namespace seistet::quality
