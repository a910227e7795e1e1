// SPDX-License-Identifier: AGPL-3.0-or-later
#include "mpi/mesh_job.h"

#include <fmt/format.h>
#include <sched.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <new>

#include "core/bytes.h"
#include "core/errors.h"
#include "io/easi.h"
#include "io/vtu.h"
#include "mpi/patch_rounds.h"
#include "mpi/puml_writer.h"
#include "mpi/runtime.h"
#include "mpi/scheduler.h"
#include "mpi/time_step.h"

namespace seistet::mpi {
namespace {

constexpr int kRoot = 0;
constexpr int kExitBadInput = 2;

/// Runs `step`, turning its exception into an exit code and a message.
template <typename Step>
int attempt(Step step, std::string& message) {
  try {
    step();
    return 0;
  } catch (const InputError& e) {
    message = std::string("error: ") + e.what();
    return kExitBadInput;
  } catch (const MeshingError& e) {
    message = std::string("meshing failed: ") + e.what();
  } catch (const std::bad_alloc&) {
    message = "meshing failed: out of memory";
  } catch (const std::exception& e) {
    message = std::string("meshing failed: ") + e.what();
  }
  return kExitMeshingFailed;
}

/// Collective: the worst exit code of the ranks, and rank 0 prints the first message it knows
/// (its own, or the lowest failing rank's).
int agree(MPI_Comm comm, int code, const std::string& message) {
  const int worst = agree_on_exit_code(comm, code);
  if (worst == 0) return 0;
  ByteWriter w;
  w.put_string(code != 0 ? message : std::string());
  const auto messages = gather(comm, kRoot, w.take(), "error messages");
  if (rank(comm) == kRoot) {
    for (std::size_t r = 0; r < messages.size(); ++r) {
      ByteReader reader(messages[r]);
      const std::string text = reader.get_string();
      if (text.empty()) continue;
      std::fprintf(stderr, "%s%s\n", r == 0 ? "" : fmt::format("rank {}: ", r).c_str(),
                   text.c_str());
      break;
    }
  }
  return worst;
}

void write_text(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  out.close();
  if (!out) throw InputError("cannot write " + path);
}

/// mpirun binds each rank to one core by default, which leaves rank 0's surface threads sharing it.
void warn_if_bound_below(int threads) {
  cpu_set_t cpus;
  CPU_ZERO(&cpus);
  if (sched_getaffinity(0, sizeof cpus, &cpus) != 0) return;
  const int usable = CPU_COUNT(&cpus);
  if (usable < threads) {
    std::fprintf(stderr,
                 "warning: rank 0 is bound to %d core(s) but --threads is %d; run mpirun with "
                 "--bind-to none (or give rank 0 more cores) for a faster surface stage\n",
                 usable, threads);
  }
}

/// Where each subdomain's rows go in the global arrays (canonical order), and the totals.
struct Placement {
  std::vector<std::uint64_t> first_vertex, first_tet;
  std::uint64_t vertices = 0, tets = 0;
};

}  // namespace

int run_mesh_job(MPI_Comm comm, const MeshJob& job, const std::function<Grid()>& load) {
  const int me = rank(comm), ranks = size(comm);
  const bool root = me == kRoot;
  StageLog log(!root);
  const std::string h5 = job.prefix + ".h5", xdmf = job.prefix + ".xdmf", vtu = job.prefix + ".vtu",
                    msh = job.prefix + ".msh", report = job.prefix + ".report.json",
                    material = job.prefix + ".material.yaml";
  const std::string suffix = ".tmp-" + std::to_string(::getpid());

  // ---- rank 0: model and surfaces (the others remesh patches), then the outcome for all;
  // again with lowered sizes where the volume left a tet below the floor (RetryOptions).
  Grid grid;
  PreparedModel model;
  std::string message;
  int code = 0;
  RetryPlan retry(job.options.retry);
  subdomain::IsolatedMeshers meshers(job.options.volume);  // kept for every round
  std::vector<subdomain::SubdomainResult> results;
  MeshResult result;
  std::vector<SubdomainSummary> subdomains;
  std::vector<quality::QualityReport> reports;
  std::vector<std::uint8_t> placement_bytes;
  // The best round so far (RetryPlan::last_is_best), on every rank its own results: the run
  // ends on it.
  struct Round {
    PreparedModel model;
    std::vector<subdomain::SubdomainResult> results;
    MeshResult result;
    std::vector<SubdomainSummary> subdomains;
    std::vector<quality::QualityReport> reports;
    std::vector<std::uint8_t> placement_bytes;
  } kept;
  std::string tmp;
  std::array<double, 3> origin{};
  ElasticData elastic;
  for (bool first = true;; first = false) {
    if (root) {
      if (first) warn_if_bound_below(job.options.threads);
      // The other ranks take patches of the surface remeshing meanwhile.
      const interfaces::PatchRunner patch_rounds =
          ranks > 1 ? patch_runner(comm, kRoot, job.options.threads) : interfaces::PatchRunner{};
      code = attempt(
          [&] {
            if (first) {
              log.begin("model");
              grid = load();
              log.end(fmt::format("{} x {} x {} nodes at {} x {} x {} m", grid.nx, grid.ny, grid.nz,
                                  grid.dx, grid.dy, grid.dz));
            }
            model = prepare_subdomains(grid, job.options, log, patch_rounds, retry.spots());
            // For the tests: rank 0 failing after the patch rounds, while the others wait.
            inject_failure_if_asked("SEISTET_INJECT_SURFACE_FAILURE", 0, kRoot);
          },
          message);
      end_patch_rounds(comm, kRoot);
    } else {
      serve_patch_rounds(comm, kRoot);
    }
    ByteWriter outcome;
    outcome.put(code);
    outcome.put_string(message);
    outcome.put_string(suffix);
    outcome.put(std::array<double, 3>{grid.ox, grid.oy, grid.oz});
    outcome.put<std::uint8_t>(!grid.vs.empty());  // the per-tet properties the files hold
    outcome.put<std::uint8_t>(!grid.rho.empty());
    const std::vector<std::uint8_t> outcome_bytes = broadcast(comm, kRoot, outcome.take());
    ByteReader shared(outcome_bytes);
    code = shared.get<int>();
    if (code != 0) {
      if (root) std::fprintf(stderr, "%s\n", message.c_str());
      return code;
    }
    shared.get_string();
    tmp = shared.get_string();  // rank 0's temporary suffix, used by all
    origin = shared.get<std::array<double, 3>>();
    elastic.vs = shared.get<std::uint8_t>() != 0;
    elastic.rho = shared.get<std::uint8_t>() != 0;

    // ---- volume: every rank, largest subdomains first.
    log.begin("volume");
    results.clear();
    std::mutex results_mutex;
    const auto store_result = [&](subdomain::SubdomainResult result) {
      std::lock_guard<std::mutex> lock(results_mutex);
      results.push_back(std::move(result));
    };
    TaskHandlers tasks;
    tasks.encode = [&](std::size_t s) { return subdomain::encode(make_task(grid, model, s)); };
    tasks.run_local = [&](std::size_t s) {
      inject_failure_if_asked("SEISTET_INJECT_FAILURE", s, me);
      store_result(meshers.run(make_task(grid, model, s)));
    };
    tasks.run_encoded = [&](const std::vector<std::uint8_t>& task) {
      inject_failure_if_asked("SEISTET_INJECT_FAILURE", subdomain::encoded_task_header(task).first,
                              me);
      store_result(meshers.run_encoded(task));
    };
    tasks.name = [](std::size_t s) { return "subdomain " + std::to_string(s); };
    tasks.name_encoded = [](const std::vector<std::uint8_t>& task) {
      try {
        return "subdomain " + std::to_string(subdomain::encoded_task_header(task).first);
      } catch (const std::exception&) {
        return std::string("a damaged subdomain task");
      }
    };
    code = attempt(
        [&] {
          schedule(comm, kRoot, model.order, tasks,
                   // Alone, rank 0 meshes on every thread it has; with other ranks it keeps one
                   // core for them.
                   ranks == 1 ? job.options.threads : 1);
        },
        message);
    std::sort(results.begin(), results.end(),
              [](const auto& a, const auto& b) { return a.id < b.id; });
    if (code != 0) {  // alone; with other ranks a task failure has aborted the job already
      if (ranks > 1) abort_all(comm, message, code);  // anything else: do not leave them waiting
      std::fprintf(stderr, "%s\n", message.c_str());
      return code;
    }
    // Per subdomain, for the numbering and the report: counts, seconds and the quality summary.
    ByteWriter summaries;
    for (const auto& r : results) {
      summaries.put(r.id);
      summaries.put<std::uint64_t>(r.interior_count());
      summaries.put<std::uint64_t>(r.tet_count());
      summaries.put(r.seconds);
      summaries.put_vector(subdomain::encode(r.quality));
    }
    const auto all_summaries = gather(comm, kRoot, summaries.take(), "subdomain summaries");

    // ---- merge: global numbering by exclusive scan in canonical order, placed on rank 0.
    result = MeshResult{};
    subdomains.clear();
    reports.clear();
    bool again = false;
    if (root) {
      const std::size_t n = model.inputs.size();
      std::vector<std::uint64_t> interior(n), tets(n);
      subdomains.resize(n);
      reports.resize(n);
      result.ranks.resize(ranks);
      for (int r = 0; r < ranks; ++r) {
        ByteReader reader(all_summaries[r]);
        result.ranks[r].rank = r;
        while (!reader.at_end()) {
          const auto id = reader.get<std::uint32_t>();
          SubdomainSummary& s = subdomains.at(id);
          s.id = id;
          s.region = model.blocks.region[id];
          s.rank = r;
          s.expected_tets = model.expected_tets[id];
          s.interior_vertices = interior[id] = reader.get<std::uint64_t>();
          s.tets = tets[id] = reader.get<std::uint64_t>();
          s.seconds = reader.get<double>();
          reports[id] = subdomain::decode_quality(reader.get_vector<std::uint8_t>());
          s.volume = reports[id].volume;
          ++result.ranks[r].subdomains;
          result.ranks[r].tets += s.tets;
          result.ranks[r].seconds += s.seconds;
        }
      }
      ByteWriter w;
      w.put_vector(merge::interior_offsets(model.sized.vertex_count(), interior));
      w.put_vector(merge::interior_offsets(0, tets));
      std::uint64_t total_interior = 0, total_tets = 0;
      for (std::size_t s = 0; s < n; ++s) total_interior += interior[s], total_tets += tets[s];
      w.put(model.sized.vertex_count() + total_interior);
      w.put(total_tets);
      placement_bytes = w.take();
      again = retry.next(model, reports);
      log.end(fmt::format("{} tets in {} subdomains on {} ranks{}", total_tets, n, ranks,
                          retry.note()));
      for (const auto& r : result.ranks) {
        std::string ids;
        for (const auto& s : subdomains) {
          if (s.rank == r.rank) ids += (ids.empty() ? "" : " ") + std::to_string(s.id);
        }
        std::fprintf(stderr, "  rank %d: %d subdomains (%s), %llu tets, %.1f s meshing\n", r.rank,
                     r.subdomains, ids.c_str(), static_cast<unsigned long long>(r.tets), r.seconds);
      }
    }
    // Every rank learns whether this round is kept and whether the stages run again; only
    // rank 0 makes surfaces.
    ByteWriter decision;
    decision.put<std::uint8_t>(root && retry.last_is_best());
    decision.put<std::uint8_t>(again);
    const std::vector<std::uint8_t> decision_bytes = broadcast(comm, kRoot, decision.take());
    ByteReader decided(decision_bytes);
    if (decided.get<std::uint8_t>() != 0) {
      kept = {std::move(model),      std::move(results), std::move(result),
              std::move(subdomains), std::move(reports), std::move(placement_bytes)};
    }
    if (decided.get<std::uint8_t>() == 0) break;
  }
  model = std::move(kept.model);
  results = std::move(kept.results);
  result = std::move(kept.result);
  subdomains = std::move(kept.subdomains);
  reports = std::move(kept.reports);
  placement_bytes = std::move(kept.placement_bytes);
  // SeisSol's material file goes with its mesh, where the model gives the density it needs.
  const bool write_material = job.write_h5 && elastic.rho;
  placement_bytes = broadcast(comm, kRoot, std::move(placement_bytes));
  ByteReader placed(placement_bytes);
  Placement place;
  place.first_vertex = placed.get_vector<std::uint64_t>();
  place.first_tet = placed.get_vector<std::uint64_t>();
  place.vertices = placed.get<std::uint64_t>();
  place.tets = placed.get<std::uint64_t>();

  // ---- time step: the solver's stable step, matvecs over each rank's own tets.
  if (root) log.begin("time step");
  ByteWriter surface;
  if (root) {
    surface.put_vector(model.sized.points);
    surface.put(grid.extent());
  }
  const std::vector<std::uint8_t> surface_bytes = broadcast(comm, kRoot, surface.take());
  ByteReader surface_reader(surface_bytes);
  const std::vector<double> surface_points = surface_reader.get_vector<double>();
  MeshLayout layout;
  layout.surface_points = &surface_points;
  layout.first_vertex = &place.first_vertex;
  layout.vertices = place.vertices;
  layout.box_hi = surface_reader.get<std::array<double, 3>>();
  code = attempt(
      [&] {
        result.time_step =
            measure_time_step(comm, results, layout, job.options.size.fmax, job.options.size.epw,
                              job.options.size.size_by_vs, ranks == 1 ? job.options.threads : 1);
      },
      message);
  code = agree(comm, code, message);
  if (code != 0) return code;
  for (int k = 0; k < 3; ++k) result.time_step.mode_position[k] += origin[k];
  if (root) {
    log.end(fmt::format("dt {:.4g} s, {:.3f} of the ideal lattice's", result.time_step.dt_stable,
                        result.time_step.dt_ratio));
    result.time_step.seconds = log.records().back().seconds;
    log.begin("merge");
  }

  // Rows of /geometry are in model coordinates.
  const auto model_coordinates = [&](std::vector<double> local) {
    for (std::size_t i = 0; i < local.size(); ++i) local[i] += origin[i % 3];
    if (job.z_up) flip_z(local);
    return local;
  };
  std::vector<TetPiece> tet_pieces;
  std::vector<VertexPiece> vertex_pieces;
  if (root) vertex_pieces.push_back({0, model_coordinates(model.sized.points)});
  for (const auto& r : results) {
    TetPiece piece;
    piece.first_tet = place.first_tet[r.id];
    piece.connect.reserve(r.tets.size());
    for (const std::uint32_t v : r.tets) {
      piece.connect.push_back(merge::global_vertex(r, place.first_vertex[r.id], v));
    }
    piece.group.assign(r.tet_count(), r.region);
    piece.boundary = r.boundary;
    if (job.z_up) reorient_after_flip(piece.connect, piece.boundary);
    piece.velocity = r.velocity;
    piece.vs = r.vs;
    piece.rho = r.rho;
    tet_pieces.push_back(std::move(piece));
    vertex_pieces.push_back({place.first_vertex[r.id], model_coordinates(r.interior_points)});
  }

  // The whole mesh (for VTU, MSH and --check only) is gathered on rank 0.
  const bool gather_mesh = job.write_vtu || job.write_msh || job.options.check;
  std::vector<std::vector<std::uint8_t>> all_results;
  if (gather_mesh) {
    ByteWriter mine;
    mine.put<std::uint64_t>(results.size());
    for (const auto& r : results) mine.put_vector(subdomain::encode(r));
    all_results =
        gather(comm, kRoot, mine.take(),
               "the whole mesh for --format vtu / msh / --check (meant for small meshes)");
  }
  if (root) {
    code = attempt(
        [&] {
          summarise(grid, model, subdomains, reports, place.vertices, result);
          if (gather_mesh) {
            std::vector<subdomain::SubdomainResult> every(model.inputs.size());
            for (const auto& bytes : all_results) {
              ByteReader reader(bytes);
              for (auto k = reader.get<std::uint64_t>(); k > 0; --k) {
                auto r = subdomain::decode_result(reader.get_vector<std::uint8_t>());
                const auto id = r.id;
                every.at(id) = std::move(r);
              }
            }
            result.mesh = merge::merge_subdomains(model.sized.points, every);
            result.mesh.origin = origin;
            if (job.options.check) check_mesh(grid, model, result);
            if (job.z_up) to_z_up(result.mesh);
          }
          log.end(fmt::format("{} vertices{}", place.vertices,
                              job.options.check ? ", conformity checked" : ""));
          log.begin("write");
          const std::filesystem::path prefix(job.prefix);
          if (prefix.has_parent_path()) {
            std::error_code error;
            std::filesystem::create_directories(prefix.parent_path(), error);
            if (error) {
              throw InputError("cannot create directory " + prefix.parent_path().string() + ": " +
                               error.message());
            }
          }
        },
        message);
  }
  code = agree(comm, code, message);
  if (code != 0) return code;

  // ---- write: the HDF5 file collectively, the rest on rank 0, all under temporary names.
  if (job.write_h5) {
    code = attempt(
        [&] {
          write_puml(comm, h5 + tmp, place.tets, place.vertices, tet_pieces, vertex_pieces,
                     elastic);
        },
        message);
  }
  tet_pieces.clear();
  vertex_pieces.clear();
  if (root && code == 0) {
    code = attempt(
        [&] {
          if (job.write_h5) {
            write_text(xdmf + tmp, puml_xdmf(std::filesystem::path(h5).filename().string(),
                                             place.tets, place.vertices, elastic));
            if (write_material) write_text(material + tmp, io::easi_material(easi_groups(result)));
          }
          if (job.write_vtu) io::write_vtu(result.mesh, vtu + tmp);
          if (job.write_msh) {
            io::write_msh(result.mesh, msh + tmp, *job.write_msh, region_names(result));
          }
        },
        message);
  }
  code = agree(comm, code, message);
  // Peak memory per rank, for the report.
  ByteWriter rss;
  rss.put(peak_rss_mb());
  const auto all_rss = gather(comm, kRoot, rss.take(), "peak memory figures");
  if (root && code == 0) {
    for (int r = 0; r < ranks; ++r)
      result.ranks[r].peak_rss_mb = ByteReader(all_rss[r]).get<double>();
    log.end(job.write_h5 ? h5 : job.write_vtu ? vtu : msh);
    result.stages = log.records();
    code = attempt(
        [&] {
          result.z_up = job.z_up;
          write_text(report + tmp, report_json(result, job.options, job.model) + "\n");
          std::vector<std::string> finals;
          if (job.write_h5) finals.insert(finals.end(), {h5, xdmf});
          if (write_material) finals.push_back(material);
          if (job.write_vtu) finals.push_back(vtu);
          if (job.write_msh) finals.push_back(msh);
          finals.push_back(report);     // last: a report means the mesh files are complete
          std::remove(report.c_str());  // an old report must not vouch for new mesh files
          for (const auto& f : finals) {
            if (std::rename((f + tmp).c_str(), f.c_str()) != 0) {
              throw InputError("cannot rename " + f + tmp + " to " + f + ": " +
                               std::strerror(errno));
            }
          }
        },
        message);
    if (code == 0) {
      std::printf("%s%s", quality::summary(result.quality).c_str(),
                  quality::summary(result.time_step).c_str());
      std::printf("wrote %s%s%s%s in %.1f s (%.0f tets/s) on %d rank%s\n",
                  job.write_h5
                      ? (h5 + ", " + xdmf + ", " + (write_material ? material + ", " : "")).c_str()
                      : "",
                  job.write_vtu ? (vtu + ", ").c_str() : "",
                  job.write_msh ? (msh + ", ").c_str() : "", report.c_str(), log.elapsed(),
                  result.quality.tets / log.elapsed(), ranks, ranks == 1 ? "" : "s");
    }
  }
  code = agree(comm, code, message);
  if (code != 0 && root) {
    for (const auto& f : {h5, xdmf, vtu, msh, material, report}) std::remove((f + tmp).c_str());
  }
  return code;
}

}  // namespace seistet::mpi
