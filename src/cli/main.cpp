// SPDX-License-Identifier: AGPL-3.0-or-later
// seistet: tetrahedral meshes for seismic velocity models.
//   [mpirun -n N] seistet mesh MODEL -o PREFIX [--fmax HZ] [--epw N] ...
//                                             MODEL = file.rsf | cube.sgy --dz M | builtin:NAME
//   seistet model NAME -o FILE.rsf|FILE.sgy                  write a built-in model
// Exit codes: 0 success, 2 bad input or options, 3 meshing failed.

#include <fmt/format.h>
#include <sys/auxv.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>

#include "core/errors.h"
#include "io/array_model.h"
#include "io/atomic_file.h"
#include "io/grid_checks.h"
#include "io/mesh_reader.h"
#include "io/rsf.h"
#include "io/segy.h"
#include "merge/merge.h"
#include "models/builtin_models.h"
#include "mpi/mesh_job.h"
#include "mpi/runtime.h"
#include "quality/pictures.h"
#include "quality/quality.h"
#include "quality/time_step.h"
#include "seistet_revision.h"

namespace {

/// Restarts this process once with glibc's malloc asking for transparent huge pages
/// (GLIBC_TUNABLES=glibc.malloc.hugetlb=1, glibc >= 2.35), unless the tunable is already set.
/// The grid-sized arrays (100-200 MB each, allocated and freed stage after stage) otherwise
/// fault in 4 KiB pages: on seed at 8 Hz (2 threads) this made the run 33.9 / 33.0 s instead of
/// 40.2 / 38.2 s, system time 5.1 s instead of 7.4 s. It matters where the kernel's THP mode
/// is "madvise" (as here); under "always" huge pages come anyway, under "never" not at all. The
/// mesh does not depend on it. A marker variable stops a second restart even where glibc drops the
/// tunable (secure-mode processes, which are not restarted at all). Must run before MPI starts;
/// returns if the restart is not possible.
void restart_with_huge_pages(char** argv) {
  constexpr const char* kTunable = "glibc.malloc.hugetlb";
  constexpr const char* kMarker = "SEISTET_RESTARTED_FOR_HUGE_PAGES";
  if (std::getenv(kMarker) || ::getauxval(AT_SECURE) != 0) return;
  const char* current = std::getenv("GLIBC_TUNABLES");
  const bool had_tunables = current != nullptr;
  const std::string tunables = had_tunables ? current : "";
  if (tunables.find(kTunable) != std::string::npos) return;
  const std::string wanted =
      (tunables.empty() ? "" : tunables + ":") + std::string(kTunable) + "=1";
  if (::setenv(kMarker, "1", 1) != 0 || ::setenv("GLIBC_TUNABLES", wanted.c_str(), 1) != 0) return;
  ::execv("/proc/self/exe", argv);
  // The exec failed: carry on as we are.
  if (had_tunables) {
    ::setenv("GLIBC_TUNABLES", tunables.c_str(), 1);
  } else {
    ::unsetenv("GLIBC_TUNABLES");
  }
}

constexpr int kExitBadInput = 2;
constexpr int kExitMeshingFailed = 3;

/// The lower-case extension of the file in `spec` (before any ":/DATASET"), without the dot.
std::string extension_of(const std::string& spec) {
  const std::string file = spec.substr(0, spec.find(':'));
  const std::size_t slash = file.find_last_of('/');
  const std::string name = file.substr(slash == std::string::npos ? 0 : slash + 1);
  const std::size_t dot = name.find_last_of('.');
  std::string extension = dot == std::string::npos ? "" : name.substr(dot + 1);
  for (char& c : extension) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return extension;
}

bool has_segy_extension(const std::string& path) {
  const std::string extension = extension_of(path);
  return extension == "sgy" || extension == "segy";
}

/// The grid options that only some formats need, as given on the command line.
struct GridOptions {
  seistet::io::SegyReadOptions segy;
  seistet::io::ArrayReadOptions array;
  std::vector<CLI::Option*> spacing, segy_only, array_only;  ///< to tell which were given
};

bool any_given(const std::vector<CLI::Option*>& options) {
  return std::any_of(options.begin(), options.end(),
                     [](const CLI::Option* o) { return o->count() > 0; });
}

/// Rejects the grid options that `spec`'s format does not take.
void reject_options(const std::string& spec, const std::string& format, bool spacing,
                    bool segy_only, bool array_only) {
  const auto reject = [&](bool given, const std::string& options, const std::string& formats) {
    if (given) {
      throw seistet::InputError(spec + ": " + options + " apply to " + formats + "; " + format);
    }
  };
  reject(spacing, "--dx, --dy and --dz", "SEG-Y, NumPy and HDF5 models");
  reject(segy_only, "--inline-byte and --crossline-byte", "SEG-Y models");
  reject(array_only, "--ox, --oy, --oz and --axes", "NumPy and HDF5 models");
}

/// The grid in file `spec`, in whichever format it is; velocities checked as such when
/// `velocities`, else read as they are (vs, density).
seistet::Grid read_grid_file(const std::string& spec, const GridOptions& grid_options,
                             bool velocities, std::vector<std::string>& warnings) {
  const bool spacing = any_given(grid_options.spacing);
  const bool segy_only = any_given(grid_options.segy_only);
  const bool array_only = any_given(grid_options.array_only);
  const std::string extension = extension_of(spec);
  if (!seistet::io::hdf5_file_of(spec).empty() || extension == "h5" || extension == "hdf5") {
    reject_options(spec, "this is an HDF5 model", false, segy_only, false);
    seistet::io::ArrayReadOptions options = grid_options.array;
    options.velocities = velocities;
    return seistet::io::read_hdf5_model(spec, options, &warnings);
  }
  if (seistet::io::looks_like_npy(spec) || extension == "npy") {
    reject_options(spec, "this is a NumPy model", false, segy_only, false);
    seistet::io::ArrayReadOptions options = grid_options.array;
    options.velocities = velocities;
    return seistet::io::read_npy(spec, options, &warnings);
  }
  if (has_segy_extension(spec) || seistet::io::looks_like_segy(spec)) {
    reject_options(spec, "this is a SEG-Y model", false, false, array_only);
    seistet::io::SegyReadOptions options = grid_options.segy;
    options.velocities = velocities;
    return seistet::io::read_segy(spec, options, &warnings);
  }
  reject_options(spec, "an RSF header gives d1, d2, d3 and o1, o2, o3", spacing, segy_only,
                 array_only);
  return seistet::io::read_rsf(
      spec, &warnings,
      velocities ? seistet::io::RsfContent::kVelocity : seistet::io::RsfContent::kLabels);
}

/// The model files of a mesh run: velocity (or a built-in model), vs, density, labels.
struct ModelFiles {
  std::string model, vs, rho, labels, materials;
};

seistet::Grid load_model(const ModelFiles& files, const GridOptions& grid_options) {
  const std::string prefix = "builtin:";
  std::vector<std::string> warnings;
  seistet::Grid grid;
  if (!files.materials.empty()) {
    // The model is a label volume; the table gives each label's properties.
    if (!files.vs.empty() || !files.rho.empty() || !files.labels.empty()) {
      throw seistet::InputError(files.materials +
                                ": with --materials, MODEL is the label volume and the table "
                                "gives vp, vs and rho; --vs, --rho and --labels contradict it");
    }
    const seistet::Grid labels = read_grid_file(files.model, grid_options, false, warnings);
    grid = labels;
    seistet::io::apply_materials(files.materials, seistet::io::read_materials(files.materials),
                                 files.model, labels, grid);
  } else if (files.model.rfind(prefix, 0) == 0) {
    reject_options(files.model, "a built-in model has its grid", any_given(grid_options.spacing),
                   any_given(grid_options.segy_only), any_given(grid_options.array_only));
    grid = seistet::models::make_builtin_model(files.model.substr(prefix.size()));
  } else {
    grid = read_grid_file(files.model, grid_options, true, warnings);
  }
  for (const auto& [path, kind] : {std::pair{files.vs, seistet::io::Property::kVs},
                                   std::pair{files.rho, seistet::io::Property::kDensity}}) {
    if (path.empty()) continue;
    seistet::io::attach_property(path, read_grid_file(path, grid_options, false, warnings), kind,
                                 grid);
  }
  if (!files.labels.empty()) {
    seistet::io::attach_labels(files.labels,
                               read_grid_file(files.labels, grid_options, false, warnings), grid);
  }
  for (const auto& w : warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
  return grid;
}

struct MeshCommand {
  seistet::mpi::MeshJob job;
  std::string min_region = "auto";
  std::string min_thickness = "0";
  std::string min_face_thickness = "auto";
  std::string labels;  ///< a label volume on the model's grid (--labels)
  std::string vs, rho;  ///< S velocity and density on the model's grid (--vs, --rho)
  std::string materials;  ///< a material table for a label volume (--materials)
  std::string size_by = "auto";
  std::string blocks = "auto";
  std::string formats = "h5";
  GridOptions grid;
};

/// `text` as a finite number >= 0, else InputError "OPTION must be 'auto' or WHAT (got TEXT)".
double non_negative(const std::string& text, const std::string& option, const std::string& what) {
  try {
    std::size_t used = 0;
    const double v = std::stod(text, &used);
    if (used == text.size() && v >= 0 && std::isfinite(v)) return v;
  } catch (const std::logic_error&) {
  }
  throw seistet::InputError(option + " must be 'auto' or " + what + " (got " + text + ")");
}

/// A length option: 'auto' is -1 (one grid spacing, see SegmentationOptions), else a length
/// >= 0 in m.
double length_or_auto(const std::string& text, const std::string& option) {
  return text == "auto" ? -1 : non_negative(text, option, "a length >= 0 in m");
}

/// The options CLI11 cannot check on its own, turned into the job.
void finish_options(MeshCommand& cmd) {
  auto& options = cmd.job.options;
  if (cmd.min_region != "auto") {
    options.segmentation.min_region_volume =
        non_negative(cmd.min_region, "--min-region", "a volume >= 0 in m^3");
  }
  options.segmentation.min_thickness = length_or_auto(cmd.min_thickness, "--min-thickness");
  options.segmentation.min_face_thickness =
      length_or_auto(cmd.min_face_thickness, "--min-face-thickness");
  if (cmd.blocks != "auto") {
    std::array<int, 3> counts{0, 0, 0};
    char tail = 0;
    if (std::sscanf(cmd.blocks.c_str(), "%d,%d,%d%c", &counts[0], &counts[1], &counts[2], &tail) !=
            3 ||
        counts[0] < 1 || counts[1] < 1 || counts[2] < 1 || counts[0] > 1000 || counts[1] > 1000 ||
        counts[2] > 1000) {
      throw seistet::InputError("--blocks must be 'auto' or NX,NY,NZ with each in 1..1000 (got " +
                                cmd.blocks + ")");
    }
    options.blocks.counts = counts;
  }
  cmd.job.write_h5 = cmd.job.write_vtu = false;
  std::size_t start = 0;
  while (start <= cmd.formats.size()) {
    const std::size_t comma = std::min(cmd.formats.find(',', start), cmd.formats.size());
    const std::string format = cmd.formats.substr(start, comma - start);
    if (format == "h5") {
      cmd.job.write_h5 = true;
    } else if (format == "vtu") {
      cmd.job.write_vtu = true;
    } else if (format == "msh" || format == "msh22") {
      const auto version =
          format == "msh" ? seistet::io::MshVersion::k41 : seistet::io::MshVersion::k22;
      if (cmd.job.write_msh && *cmd.job.write_msh != version) {
        throw seistet::InputError(
            "--format: msh and msh22 both write PREFIX.msh; choose one (got " + cmd.formats + ")");
      }
      cmd.job.write_msh = version;
    } else {
      throw seistet::InputError(
          "--format takes a comma-separated list of h5, vtu, msh (Gmsh 4.1) and msh22 (Gmsh "
          "2.2) (got " +
          cmd.formats + ")");
    }
    start = comma + 1;
  }
}

/// `seistet inspect`: what a mesh file holds and whether it is sound.
struct InspectCommand {
  std::string mesh;
  std::string prefix;   ///< outputs: PREFIX.inspect.json, PREFIX.section.svg, PREFIX.dihedral.svg
  std::string section;  ///< "x=M", "y=M" or "z=M"; default the middle of y
  double fmax = 0, epw = 4;
  bool z_up = false;
};

/// Reads the mesh, prints its quality, PUML checks and time step, writes the report and the two
/// pictures. Returns the exit code: 0 sound, 3 when the checks fail.
int inspect(const InspectCommand& cmd) {
  const seistet::TetMesh mesh = seistet::io::read_mesh(cmd.mesh);
  const std::string prefix =
      !cmd.prefix.empty()
          ? cmd.prefix
          : (std::filesystem::path(cmd.mesh).parent_path() / std::filesystem::path(cmd.mesh).stem())
                .string();
  // fmax and epw for the ideal lattice: given, else from the run's report beside the mesh.
  double fmax = cmd.fmax, epw = cmd.epw;
  // The run's report gives what --fmax does not, and whether an elastic mesh was sized by vs
  // (the default of `seistet mesh`) or by vp.
  bool size_by_vs = true;
  std::ifstream report(std::filesystem::path(cmd.mesh).replace_extension(".report.json"));
  if (report) {
    const auto json = nlohmann::json::parse(report, nullptr, false);
    auto options = json.is_object() ? json.value("options", nlohmann::json::object())
                                    : nlohmann::json::object();
    if (!options.is_object()) options = nlohmann::json::object();
    const auto number = [&](const char* key, double fallback) {
      return options.contains(key) && options[key].is_number() ? options[key].get<double>()
                                                               : fallback;
    };
    if (fmax <= 0) {
      fmax = number("fmax", 0.0);
      epw = number("epw", epw);
    }
    size_by_vs = options.value("size_by", nlohmann::json("vs")) != nlohmann::json("vp");
  }
  nlohmann::json out;
  out["mesh"] = cmd.mesh;
  const seistet::quality::QualityReport quality = seistet::quality::assess(mesh);
  out["quality"] = nlohmann::json::parse(seistet::quality::to_json(quality));
  std::printf("%s", seistet::quality::summary(quality).c_str());
  const seistet::merge::ConformityReport checks = seistet::merge::check_conformity(mesh);
  out["checks"] = nlohmann::json::parse(seistet::to_json(checks));
  std::printf("PUML checks: %s (%s)\n", checks.ok() ? "ok" : "FAILED", checks.describe().c_str());
  if (!mesh.velocity.empty() && fmax > 0) {
    const seistet::quality::TimeStepReport step =
        seistet::quality::measure_time_step(mesh, 0, fmax, epw, size_by_vs);
    out["time_step"] = nlohmann::json::parse(seistet::quality::to_json(step));
    std::printf("%s", seistet::quality::summary(step).c_str());
  } else {
    std::printf("time step: not measured (%s)\n",
                mesh.velocity.empty() ? "the mesh has no velocities"
                                      : "give --fmax, or keep the run's report.json beside it");
  }
  // The section: a vertical one through the middle of y unless asked otherwise.
  int axis = 1;
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (std::size_t i = static_cast<std::size_t>(axis); i < mesh.coords.size(); i += 3) {
    lo = std::min(lo, mesh.coords[i]);
    hi = std::max(hi, mesh.coords[i]);
  }
  double position = 0.5 * (lo + hi);
  if (!cmd.section.empty()) {
    const std::size_t eq = cmd.section.find('=');
    const std::string name = cmd.section.substr(0, eq);
    char* end = nullptr;
    const std::string value = eq == std::string::npos ? "" : cmd.section.substr(eq + 1);
    position = std::strtod(value.c_str(), &end);
    if ((name != "x" && name != "y" && name != "z") || value.empty() || *end != '\0' ||
        !std::isfinite(position)) {
      throw seistet::InputError("--section takes x=M, y=M or z=M (got " + cmd.section + ")");
    }
    axis = name[0] - 'x';
  }
  const std::string section = seistet::quality::section_svg(mesh, axis, position, cmd.z_up);
  if (section.empty()) {
    throw seistet::InputError("--section " + std::string(1, "xyz"[axis]) + "=" +
                              seistet::io::format_number(position) + " cuts no tet of " + cmd.mesh);
  }
  using seistet::io::write_file_atomically;
  write_file_atomically(prefix + ".section.svg", section, "SVG");
  write_file_atomically(prefix + ".dihedral.svg", seistet::quality::dihedral_histogram_svg(mesh),
                        "SVG");
  write_file_atomically(prefix + ".inspect.json", out.dump(1) + "\n", "JSON");
  std::printf("wrote %s.inspect.json, %s.section.svg (%c = %g m), %s.dihedral.svg\n",
              prefix.c_str(), prefix.c_str(), "xyz"[axis], position, prefix.c_str());
  return checks.ok() ? 0 : kExitMeshingFailed;
}

}  // namespace

int main(int argc, char** argv) {
  restart_with_huge_pages(argv);
  seistet::mpi::Environment mpi_environment(&argc, &argv);
  const bool root = seistet::mpi::rank(MPI_COMM_WORLD) == 0;

  CLI::App app{"seistet: conforming, velocity-sized tetrahedral meshes for seismic models"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("seistet ") + SEISTET_VERSION + " (" +
                                        SEISTET_REVISION + ")");

  MeshCommand mesh;
  auto& job = mesh.job;
  auto* mesh_cmd =
      app.add_subcommand("mesh", "Mesh a velocity model (under mpirun: on every rank)");
  mesh_cmd
      ->add_option("model", job.model,
                   "Model: an RSF header (.rsf), a SEG-Y cube (.sgy, .segy, or by its headers; "
                   "needs --dz), a NumPy array (.npy; needs --dx --dy --dz), an HDF5 dataset "
                   "(FILE.h5:/DATASET), or builtin:NAME")
      ->required();
  auto& segy = mesh.grid.segy;
  auto& array = mesh.grid.array;
  mesh.grid.spacing = {
      mesh_cmd->add_option("--dx", segy.dx,
                           "SEG-Y: spacing between inlines, m (default: from the CDP X/Y); "
                           "NumPy, HDF5: spacing along x (default: the 'spacing' attribute)"),
      mesh_cmd->add_option("--dy", segy.dy,
                           "SEG-Y: spacing between crosslines; NumPy, HDF5: along y"),
      mesh_cmd->add_option("--dz", segy.dz,
                           "Depth spacing, m: SEG-Y (which stores a time interval), NumPy, "
                           "HDF5 (default: the 'spacing' attribute)")};
  mesh.grid.segy_only = {mesh_cmd
                             ->add_option("--inline-byte", segy.inline_byte,
                                          "SEG-Y: trace header byte of the inline number")
                             ->capture_default_str(),
                         mesh_cmd
                             ->add_option("--crossline-byte", segy.crossline_byte,
                                          "SEG-Y: trace header byte of the crossline number")
                             ->capture_default_str()};
  mesh.grid.array_only = {
      mesh_cmd->add_option("--ox", array.ox, "NumPy, HDF5: x of the first node, m"),
      mesh_cmd->add_option("--oy", array.oy, "NumPy, HDF5: y of the first node, m"),
      mesh_cmd->add_option("--oz", array.oz, "NumPy, HDF5: depth of the first node, m (z down)"),
      mesh_cmd->add_option("--axes", array.axes,
                           "NumPy, HDF5: the array's axes, first index first (xyz: v[ix][iy][iz], "
                           "the default; zyx: v[iz][iy][ix])")};
  mesh_cmd
      ->add_option("-o,--output", job.prefix,
                   "Output prefix (writes PREFIX.h5 + PREFIX.xdmf and/or PREFIX.vtu, and "
                   "PREFIX.report.json)")
      ->required();
  auto& size = job.options.size;
  mesh_cmd->add_option("--fmax", size.fmax, "Highest frequency, Hz")->capture_default_str();
  mesh_cmd->add_option("--epw", size.epw, "Elements per wavelength")->capture_default_str();
  mesh_cmd->add_option("--hmin", size.hmin, "Smallest target edge length, m")
      ->capture_default_str();
  mesh_cmd->add_option("--hmax", size.hmax, "Largest target edge length, m (default: none)");
  mesh_cmd->add_option("--grading", size.grading, "Bound on the size gradient |grad h|")
      ->capture_default_str();
  mesh_cmd
      ->add_option("--jump", job.options.segmentation.jump,
                   "Relative velocity jump that makes an interface")
      ->capture_default_str();
  mesh_cmd
      ->add_option("--sharp-jump", job.options.segmentation.sharp_jump,
                   "A smaller jump, at least this, is an interface too where it is --sharpness "
                   "times the jumps next to it on its grid line (a step among gradients); 0: off")
      ->capture_default_str();
  mesh_cmd
      ->add_option("--sharpness", job.options.segmentation.sharpness,
                   "How many times the neighbouring jumps a sharp step must be")
      ->capture_default_str();
  mesh_cmd
      ->add_option("--min-region", mesh.min_region,
                   "Regions below this volume (m^3) merge into a neighbour; auto = hmin^3, the "
                   "volume of a cube of the smallest target edge (before the thickness bound)")
      ->capture_default_str();
  mesh_cmd->add_option(
      "--labels", mesh.labels,
      "Material volume on the model's grid (any input format, integer ids, negative = air): "
      "the regions are its materials; velocities still come from MODEL");
  mesh_cmd->add_option("--vs", mesh.vs,
                       "S-wave velocity (m/s, 0 in water) on the model's grid, any input format: "
                       "sizes follow vs where it is positive, vs contrasts are interfaces, every "
                       "output carries vs per tet");
  mesh_cmd->add_option("--rho", mesh.rho,
                       "Density (kg/m^3) on the model's grid, any input format: density contrasts "
                       "are interfaces, every output carries rho per tet");
  mesh_cmd->add_option(
      "--materials", mesh.materials,
      "A material table (CSV rows: label, name, vp, vs, rho) for MODEL given as a label volume "
      "(integer ids, any input format, negative = air): the regions are its materials, with "
      "the table's properties");
  mesh_cmd
      ->add_option("--size-by", mesh.size_by,
                   "The wave the sizes follow: vs (where vs > 0, vp in fluids; the default "
                   "with --vs) or vp")
      ->check(CLI::IsMember({"auto", "vp", "vs"}))
      ->capture_default_str();
  mesh_cmd
      ->add_option("--min-thickness", mesh.min_thickness,
                   "Region parts at most this thick (m) along a grid axis go to the neighbour "
                   "across the nearer interface; auto = one grid spacing along each axis (the "
                   "one-node parts: pinch-out tips, one-node beds), 0 keeps everything; the "
                   "report lists the volume moved")
      ->capture_default_str();
  mesh_cmd
      ->add_option("--min-face-thickness", mesh.min_face_thickness,
                   "The same for parts against the top or bottom face of the grid, in depth: "
                   "auto = one grid spacing (a layer beginning in the last node row), 0 keeps "
                   "them")
      ->capture_default_str();
  mesh_cmd
      ->add_option("--retry-rounds", job.options.retry.rounds,
                   "Where a subdomain's smallest dihedral angle is below --retry-below, halve the "
                   "sizes around its worst tet and make the surfaces and volume again, at most "
                   "this many times (0: never); the report lists the places")
      ->check(CLI::Range(0, 16))
      ->capture_default_str();
  mesh_cmd
      ->add_option("--retry-below", job.options.retry.below_deg,
                   "The angle floor (deg) of --retry-rounds; 0: no retry")
      ->check(CLI::Range(0.0, 90.0))
      ->capture_default_str();
  mesh_cmd
      ->add_option("--blocks", mesh.blocks,
                   "Cut regions into blocks: auto (no block above 1/16 of the expected tets) "
                   "or NX,NY,NZ")
      ->capture_default_str();
  auto* block_fraction =
      mesh_cmd
          ->add_option("--block-fraction", job.options.blocks.max_cost_fraction,
                       "With --blocks auto: largest share of the expected tets one subdomain may "
                       "carry (blocks below 250 k expected tets, or with elements under 2 grid "
                       "spacings, are never cut); ~1/(4 ranks) for "
                       "large jobs")
          ->capture_default_str();
  mesh_cmd
      ->add_option("--format", mesh.formats,
                   "Outputs, comma-separated: h5 (SeisSol PUML + XDMF), vtu, msh (Gmsh 4.1), "
                   "msh22 (Gmsh 2.2); vtu and msh are gathered on rank 0 (small and medium "
                   "meshes)")
      ->capture_default_str();
  mesh_cmd
      ->add_option(
          "--threads", job.options.threads,
          "Threads of rank 0 for the grid passes and the surfaces (alone: also subdomains at once)")
      ->capture_default_str();
  mesh_cmd->add_flag("--z-up", job.z_up,
                     "Mesh files with z up and depth negative (SeisSol, easi), tets positive and "
                     "boundary tags on the same faces; report positions stay z down");
  mesh_cmd->add_flag("--check", job.options.check,
                     "Run every stage's invariant checker (watertight shells, interfaces "
                     "followed; gathers the mesh on rank 0)");

  InspectCommand inspect_cmd;
  auto* inspect_sub = app.add_subcommand(
      "inspect",
      "Report on a mesh file (.h5 PUML, .msh): quality, PUML checks, time step, "
      "and SVG pictures (a cross-section over the velocity, a dihedral histogram)");
  inspect_sub->add_option("mesh", inspect_cmd.mesh, "The mesh: PREFIX.h5 or FILE.msh")->required();
  inspect_sub->add_option("-o,--output", inspect_cmd.prefix,
                          "Output prefix (default: the mesh path without its extension)");
  inspect_sub->add_option("--section", inspect_cmd.section,
                          "The section plane, x=M, y=M or z=M (default: y through the middle)");
  inspect_sub->add_option("--fmax", inspect_cmd.fmax,
                          "For the ideal time step (default: the run's report.json beside it)");
  inspect_sub->add_option("--epw", inspect_cmd.epw, "Elements per wavelength, with --fmax")
      ->capture_default_str();
  inspect_sub->add_flag("--z-up", inspect_cmd.z_up, "The mesh has z up (sections draw it so)");

  std::string model_name, model_out;
  bool list_models = false;
  auto* model_cmd = app.add_subcommand("model", "Write a built-in model as RSF or SEG-Y");
  model_cmd->add_option("name", model_name, "Built-in model name");
  model_cmd->add_option("-o,--output", model_out,
                        "Output: an RSF header path, or a .sgy/.segy path for a SEG-Y cube "
                        "(IEEE floats, CDP X/Y in cm; read it back with --dz)");
  model_cmd->add_flag("--list", list_models, "List the built-in models");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // Every rank parses the same arguments; rank 0 speaks for all.
    const int code = root ? app.exit(e) : e.get_exit_code();
    return code == 0 ? 0 : kExitBadInput;
  }

  if (*mesh_cmd) {
    try {
      if (mesh.blocks != "auto" && block_fraction->count() > 0) {
        throw seistet::InputError("--block-fraction applies to --blocks auto only (got --blocks " +
                                  mesh.blocks + ")");
      }
      finish_options(mesh);
      for (const double* spacing : {&segy.dx, &segy.dy, &segy.dz}) {
        if (!(*spacing >= 0) || !std::isfinite(*spacing)) {
          throw seistet::InputError("--dx, --dy and --dz take a spacing > 0 in m (got " +
                                    seistet::io::format_number(*spacing) + ")");
        }
      }
      if (mesh.size_by == "vs" && mesh.vs.empty()) {
        throw seistet::InputError("--size-by vs needs --vs");
      }
      job.options.size.size_by_vs = mesh.size_by != "vp";
      array.dx = segy.dx;
      array.dy = segy.dy;
      array.dz = segy.dz;
      for (int k = 0; k < 3; ++k) array.origin_given[k] = mesh.grid.array_only[k]->count() > 0;
    } catch (const seistet::InputError& e) {
      if (root) std::fprintf(stderr, "error: %s\n", e.what());
      return kExitBadInput;
    }
    return seistet::mpi::run_mesh_job(MPI_COMM_WORLD, job, [&] {
      return load_model({job.model, mesh.vs, mesh.rho, mesh.labels, mesh.materials}, mesh.grid);
    });
  }
  if (!root) return 0;  // inspecting a mesh and writing a model are rank 0's jobs
  try {
    if (*inspect_sub) return inspect(inspect_cmd);
    if (list_models) {
      for (const auto& m : seistet::models::builtin_models()) {
        std::printf("%-12s %s\n", m.name.c_str(), m.description.c_str());
      }
      return 0;
    }
    if (model_name.empty() || model_out.empty()) {
      throw seistet::InputError("seistet model needs a NAME and -o FILE.rsf (or --list)");
    }
    const seistet::Grid grid = seistet::models::make_builtin_model(model_name);
    if (has_segy_extension(model_out)) {
      seistet::io::write_segy(grid, model_out);
    } else {
      seistet::io::write_rsf(grid, model_out);
    }
    return 0;
  } catch (const seistet::InputError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return kExitMeshingFailed;
  }
}
