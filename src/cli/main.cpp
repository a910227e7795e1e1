// SPDX-License-Identifier: AGPL-3.0-or-later
// seistet: tetrahedral meshes for seismic velocity models.
//   seistet mesh MODEL -o PREFIX [--fmax HZ] [--epw N] ...   MODEL = file.rsf | builtin:NAME
//   seistet model NAME -o FILE.rsf                           write a built-in model
// Exit codes: 0 success, 2 bad input or options, 3 meshing failed.

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <unistd.h>

#include "core/errors.h"
#include "io/rsf.h"
#include "io/vtu.h"
#include "models/builtin_models.h"
#include "mpi/runtime.h"
#include "pipeline/pipeline.h"

namespace {

constexpr int kExitBadInput = 2;
constexpr int kExitMeshingFailed = 3;

seistet::Grid load_model(const std::string& spec) {
  const std::string prefix = "builtin:";
  if (spec.rfind(prefix, 0) == 0) return seistet::models::make_builtin_model(spec.substr(prefix.size()));
  std::vector<std::string> warnings;
  seistet::Grid grid = seistet::io::read_rsf(spec, &warnings);
  for (const auto& w : warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
  return grid;
}

std::string temporary_name(const std::string& path) {
  return path + ".tmp-" + std::to_string(::getpid());
}

void write_text_atomically(const std::string& path, const std::string& text) {
  const std::string tmp = temporary_name(path);
  {
    std::ofstream out(tmp, std::ios::binary);
    out << text;
    if (!out) {
      std::remove(tmp.c_str());
      throw seistet::InputError("cannot write " + path);
    }
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    throw seistet::InputError("cannot write " + path);
  }
}

struct MeshCommand {
  std::string model;
  std::string prefix;
  seistet::MeshOptions options;
  std::string min_region = "auto";
};

int run_mesh(MeshCommand cmd) {
  if (cmd.min_region != "auto") {
    try {
      std::size_t used = 0;
      const double v = std::stod(cmd.min_region, &used);
      if (used != cmd.min_region.size() || !(v >= 0) || !std::isfinite(v)) throw std::invalid_argument("");
      cmd.options.segmentation.min_region_volume = v;
    } catch (const std::logic_error&) {
      throw seistet::InputError("--min-region must be 'auto' or a volume >= 0 in m^3 (got " +
                                cmd.min_region + ")");
    }
  }
  const std::string vtu = cmd.prefix + ".vtu", report = cmd.prefix + ".report.json";

  seistet::StageLog log;
  log.begin("model");
  const seistet::Grid grid = load_model(cmd.model);
  log.end(fmt::format("{} x {} x {} nodes at {} x {} x {} m", grid.nx, grid.ny, grid.nz, grid.dx,
                      grid.dy, grid.dz));
  seistet::MeshResult result = seistet::mesh_model(grid, cmd.options, log);

  log.begin("write");
  const std::filesystem::path prefix(cmd.prefix);
  if (prefix.has_parent_path()) {
    std::error_code error;
    std::filesystem::create_directories(prefix.parent_path(), error);
    if (error) {
      throw seistet::InputError("cannot create directory " + prefix.parent_path().string() + ": " +
                                error.message());
    }
  }
  seistet::io::write_vtu(result.mesh, vtu);  // atomic: temporary name, renamed when complete
  log.end(vtu);
  result.stages = log.records();
  try {
    write_text_atomically(report, seistet::report_json(result, cmd.options, cmd.model) + "\n");
  } catch (...) {
    std::remove(vtu.c_str());  // a mesh without its report is not a complete result
    throw;
  }
  std::printf("%s", seistet::quality::summary(result.quality).c_str());
  std::printf("wrote %s and %s in %.1f s (%.0f tets/s)\n", vtu.c_str(), report.c_str(),
              log.elapsed(), result.mesh.tet_count() / log.elapsed());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  seistet::mpi::Environment mpi_environment(&argc, &argv);
  if (seistet::mpi::size(MPI_COMM_WORLD) > 1) {
    if (seistet::mpi::rank(MPI_COMM_WORLD) == 0) {
      std::fprintf(stderr, "error: this build meshes on one rank; run without mpirun or with -n 1\n");
    }
    return kExitBadInput;
  }

  CLI::App app{"seistet: conforming, velocity-sized tetrahedral meshes for seismic models"};
  app.require_subcommand(1);

  MeshCommand mesh;
  auto* mesh_cmd = app.add_subcommand("mesh", "Mesh a velocity model");
  mesh_cmd->add_option("model", mesh.model, "Model: a .rsf header path or builtin:NAME")->required();
  mesh_cmd->add_option("-o,--output", mesh.prefix, "Output prefix (writes PREFIX.vtu, PREFIX.report.json)")
      ->required();
  auto& size = mesh.options.size;
  mesh_cmd->add_option("--fmax", size.fmax, "Highest frequency, Hz")->capture_default_str();
  mesh_cmd->add_option("--epw", size.epw, "Elements per wavelength")->capture_default_str();
  mesh_cmd->add_option("--hmin", size.hmin, "Smallest target edge length, m")->capture_default_str();
  mesh_cmd->add_option("--hmax", size.hmax, "Largest target edge length, m (default: none)");
  mesh_cmd->add_option("--grading", size.grading, "Bound on the size gradient |grad h|")
      ->capture_default_str();
  mesh_cmd->add_option("--jump", mesh.options.segmentation.jump,
                       "Relative velocity jump that makes an interface")
      ->capture_default_str();
  mesh_cmd->add_option("--min-region", mesh.min_region,
                       "Regions below this volume (m^3) merge into a neighbour; auto = (2 hmin)^3")
      ->capture_default_str();
  mesh_cmd->add_option("--threads", mesh.options.threads, "Worker threads")->capture_default_str();
  mesh_cmd->add_flag("--check", mesh.options.check,
                     "Run every stage's invariant checker (watertight shells, interfaces followed)");

  std::string model_name, model_out;
  bool list_models = false;
  auto* model_cmd = app.add_subcommand("model", "Write a built-in model as RSF");
  model_cmd->add_option("name", model_name, "Built-in model name");
  model_cmd->add_option("-o,--output", model_out, "Output RSF header path");
  model_cmd->add_flag("--list", list_models, "List the built-in models");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : kExitBadInput;
  }

  try {
    if (*mesh_cmd) return run_mesh(mesh);
    if (list_models) {
      for (const auto& m : seistet::models::builtin_models()) {
        std::printf("%-12s %s\n", m.name.c_str(), m.description.c_str());
      }
      return 0;
    }
    if (model_name.empty() || model_out.empty()) {
      throw seistet::InputError("seistet model needs a NAME and -o FILE.rsf (or --list)");
    }
    seistet::io::write_rsf(seistet::models::make_builtin_model(model_name), model_out);
    return 0;
  } catch (const seistet::InputError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return kExitBadInput;
  } catch (const seistet::MeshingError& e) {
    std::fprintf(stderr, "meshing failed: %s\n", e.what());
    return kExitMeshingFailed;
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "meshing failed: out of memory\n");
    return kExitMeshingFailed;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "meshing failed: %s\n", e.what());
    return kExitMeshingFailed;
  }
}
