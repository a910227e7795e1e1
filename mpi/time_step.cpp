// SPDX-License-Identifier: AGPL-3.0-or-later
#include "mpi/time_step.h"

#include <algorithm>
#include <limits>
#include <optional>
#include <string>

#include "core/errors.h"
#include "mpi/runtime.h"

namespace seistet::mpi {

namespace {

// This rank's operator: every surface vertex, then the interiors of its subdomains.
quality::AcousticOperator local_operator(const std::vector<subdomain::SubdomainResult>& results,
                                         const MeshLayout& layout, bool size_by_vs) {
  const std::vector<double>& surface = *layout.surface_points;
  const std::size_t shared = surface.size() / 3;
  std::vector<std::uint64_t> ids(shared);
  for (std::size_t i = 0; i < shared; ++i) ids[i] = i;
  std::vector<std::size_t> first_local;
  for (const auto& r : results) {
    first_local.push_back(ids.size());
    for (std::size_t k = 0; k < r.interior_count(); ++k)
      ids.push_back(layout.first_vertex->at(r.id) + k);
  }
  if (ids.size() > std::numeric_limits<std::uint32_t>::max())
    throw MeshingError("time step: too many vertices on one rank");
  quality::AcousticOperator op(std::move(ids), shared);
  for (std::size_t s = 0; s < results.size(); ++s) {
    const auto& r = results[s];
    const std::size_t nb = r.boundary_ids.size();
    for (std::size_t t = 0; t < r.tet_count(); ++t) {
      std::array<std::uint32_t, 4> v;
      std::array<const double*, 4> p;
      for (int c = 0; c < 4; ++c) {
        const std::uint32_t local = r.tets[4 * t + c];
        if (local < nb) {
          v[c] = static_cast<std::uint32_t>(r.boundary_ids[local]);
          p[c] = &surface.at(3 * static_cast<std::size_t>(v[c]));
        } else {
          v[c] = static_cast<std::uint32_t>(first_local[s] + (local - nb));
          p[c] = &r.interior_points.at(3 * static_cast<std::size_t>(local - nb));
        }
      }
      const double vs = size_by_vs && !r.vs.empty() ? r.vs.at(t) : 0.0;
      op.add_tet(v, p, r.velocity.at(t), r.target_size.at(t), vs > 0 ? vs : 0.0);
    }
  }
  return op;
}

}  // namespace

quality::TimeStepReport measure_time_step(MPI_Comm comm,
                                          const std::vector<subdomain::SubdomainResult>& results,
                                          const MeshLayout& layout, double fmax, double epw,
                                          bool size_by_vs, int threads) {
  const std::vector<double>& surface = *layout.surface_points;
  const std::size_t shared = surface.size() / 3;
  // Built by every rank before any collective: a rank that fails here must not leave the others
  // waiting in the Lanczos sums, so all agree first and then all throw.
  std::optional<quality::AcousticOperator> built;
  std::string error;
  try {
    built.emplace(local_operator(results, layout, size_by_vs));
  } catch (const std::exception& e) {
    error = e.what();
  }
  if (agree_on_exit_code(comm, error.empty() ? 0 : 1) != 0) {
    throw MeshingError("time step: " +
                       (error.empty() ? std::string("failed on another rank") : error));
  }
  const quality::AcousticOperator& op = *built;

  quality::Collective collective;
  collective.counts_shared = rank(comm) == 0;
  collective.sum = [comm](double* values, std::size_t count) {
    MPI_Allreduce(MPI_IN_PLACE, values, static_cast<int>(count), MPI_DOUBLE, MPI_SUM, comm);
  };
  collective.sum_shared = collective.sum;
  collective.max = [comm](double* values, std::size_t count) {
    MPI_Allreduce(MPI_IN_PLACE, values, static_cast<int>(count), MPI_DOUBLE, MPI_MAX, comm);
  };
  quality::StableStepOptions options;
  options.threads = threads;
  const quality::StableStep step = quality::stable_step(op, collective, options);

  quality::TimeStepReport report;
  report.dt_stable = step.dt;
  report.iterations = step.iterations;
  report.converged = step.converged;
  report.vertices = layout.vertices;
  // The mode's centre: the largest amplitude over the ranks (a surface vertex has the same one on
  // every rank; MPI_MAXLOC then names the lowest rank).
  struct {
    double amplitude;
    int rank;
  } mine{step.mode_amplitude, rank(comm)}, best{};
  MPI_Allreduce(&mine, &best, 1, MPI_DOUBLE_INT, MPI_MAXLOC, comm);
  std::uint64_t vertex = best.rank == rank(comm) ? op.global_id(step.mode_vertex) : 0;
  MPI_Bcast(&vertex, 1, MPI_UINT64_T, best.rank, comm);
  // Its tets over all ranks (a surface vertex has tets on several, and the same local index on
  // each; an interior vertex is only on the rank that named it): their count, minus the smallest
  // dihedral, minus the smallest target / velocity, and its position (added by one rank).
  double star[6] = {0, -180, -std::numeric_limits<double>::max(), 0, 0, 0};
  const bool on_surface = vertex < shared;
  if (on_surface || best.rank == rank(comm)) {
    const auto local = on_surface ? static_cast<std::uint32_t>(vertex) : step.mode_vertex;
    const quality::AcousticOperator::Star s = op.star(local);
    star[0] = static_cast<double>(s.tets);
    star[1] = -s.min_dihedral;
    star[2] = -std::min(s.min_target_over_sizing_velocity, std::numeric_limits<double>::max());
    if (!on_surface || rank(comm) == 0) {
      for (int k = 0; k < 3; ++k)
        star[3 + k] = on_surface ? surface[3 * vertex + k] : s.position[k];
    }
  }
  MPI_Allreduce(MPI_IN_PLACE, star, 1, MPI_DOUBLE, MPI_SUM, comm);
  MPI_Allreduce(MPI_IN_PLACE, star + 1, 2, MPI_DOUBLE, MPI_MAX, comm);
  MPI_Allreduce(MPI_IN_PLACE, star + 3, 3, MPI_DOUBLE, MPI_SUM, comm);
  report.mode_vertex = vertex;
  report.mode_tets = static_cast<std::uint64_t>(star[0]);
  report.mode_min_dihedral = -star[1];
  if (-star[2] < std::numeric_limits<double>::max())
    report.mode_target_ratio = -star[2] * fmax * epw;
  report.mode_position = {star[3], star[4], star[5]};
  report.mode_site =
      quality::site_kind(report.mode_position, layout.box_lo, layout.box_hi, on_surface);
  double volume_over_v3 = op.volume_over_sizing_velocity_cubed();
  collective.sum(&volume_over_v3, 1);
  double min_sizing_ratio = op.min_sizing_over_velocity();
  MPI_Allreduce(MPI_IN_PLACE, &min_sizing_ratio, 1, MPI_DOUBLE, MPI_MIN, comm);
  quality::compare_to_ideal(report, volume_over_v3, min_sizing_ratio, fmax, epw);
  return report;
}

}  // namespace seistet::mpi
