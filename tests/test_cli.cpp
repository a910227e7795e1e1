// SPDX-License-Identifier: AGPL-3.0-or-later
// The command-line program: outputs, exit codes, messages and reproducibility.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "io/rsf.h"
#include "io/segy.h"
#include "models/builtin_models.h"

namespace {

namespace fs = std::filesystem;

struct CliRun {
  int exit_code = -1;  ///< -1 when the program did not exit normally (signal)
  std::string out, err;
};

std::string read_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

/// Working files of the current test start with this path (tests may run in parallel).
fs::path test_path(const std::string& suffix) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  return fs::path(SEISTET_TEST_TMP) / "test_cli" / (std::string(info->name()) + suffix);
}

/// A fresh, empty directory for the current test (and `suffix`).
fs::path fresh_dir(const std::string& suffix = "") {
  const fs::path dir = test_path(suffix);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

/// Runs the CLI with `args`; its stdout and stderr are captured in files outside any output
/// directory of the test.
CliRun run_cli(const std::string& args) {
  setenv("OMPI_ALLOW_RUN_AS_ROOT", "1", 1);
  setenv("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1", 1);
  const fs::path out = test_path(".stdout"), err = test_path(".stderr");
  fs::create_directories(out.parent_path());
  const std::string command =
      std::string(SEISTET_BINARY) + " " + args + " >" + out.string() + " 2>" + err.string();
  const int status = std::system(command.c_str());
  CliRun run;
  if (status != -1 && WIFEXITED(status)) run.exit_code = WEXITSTATUS(status);
  run.out = read_file(out);
  run.err = read_file(err);
  return run;
}

std::vector<std::string> entries(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

TEST(Cli, MeshesABuiltinModelAndWritesMeshAndReport) {
  const fs::path dir = fresh_dir();
  const CliRun run =
      run_cli("mesh builtin:layers --check --format h5,vtu -o " + (dir / "x").string());
  ASSERT_EQ(run.exit_code, 0) << run.err;
  // Only the results, no temporary files.
  EXPECT_EQ(entries(dir), (std::vector<std::string>{"x.h5", "x.report.json", "x.vtu", "x.xdmf"}));
  EXPECT_NE(read_file(dir / "x.vtu").find("<VTKFile type=\"UnstructuredGrid\""), std::string::npos);
  const nlohmann::json report = nlohmann::json::parse(read_file(dir / "x.report.json"));
  EXPECT_GT(report.at("quality").at("tets").get<long>(), 0);
  EXPECT_EQ(report.at("model"), "builtin:layers");
  EXPECT_EQ(report.at("conformity").at("ok"), true);  // reported with --check
  EXPECT_EQ(report.at("interfaces_followed").at("straddling_tets"), 0);
  ASSERT_TRUE(report.at("stages").is_array());
  std::vector<std::string> stages;
  for (const auto& s : report.at("stages")) stages.push_back(s.at("stage").get<std::string>());
  EXPECT_EQ(stages.front(), "model");
  EXPECT_EQ(stages.back(), "write");
  EXPECT_NE(std::find(stages.begin(), stages.end(), "volume"), stages.end());
  EXPECT_NE(run.out.find("wrote"), std::string::npos) << run.out;
}

TEST(Cli, MeshesTheTopographyModel) {
  const fs::path dir = fresh_dir();
  const CliRun run = run_cli("mesh builtin:topo -o " + (dir / "t").string());
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const nlohmann::json report = nlohmann::json::parse(read_file(dir / "t.report.json"));
  EXPECT_GT(report.at("quality").at("tets").get<long>(), 0);
  EXPECT_EQ(report.at("regions").size(), 2u);
}

TEST(Cli, WrittenModelMeshesLikeTheBuiltinAndRunsAreReproducible) {
  const fs::path dir = fresh_dir();
  ASSERT_EQ(run_cli("model layers -o " + (dir / "m.rsf").string()).exit_code, 0);
  ASSERT_TRUE(fs::exists(dir / "m.rsf"));
  const CliRun from_file =
      run_cli("mesh " + (dir / "m.rsf").string() + " --format vtu -o " + (dir / "y").string());
  ASSERT_EQ(from_file.exit_code, 0) << from_file.err;
  const CliRun builtin = run_cli("mesh builtin:layers --format vtu -o " + (dir / "x").string());
  ASSERT_EQ(builtin.exit_code, 0) << builtin.err;
  const CliRun serial =
      run_cli("mesh builtin:layers --format vtu --threads 1 -o " + (dir / "z").string());
  ASSERT_EQ(serial.exit_code, 0) << serial.err;

  const std::string x = read_file(dir / "x.vtu");
  ASSERT_FALSE(x.empty());
  EXPECT_TRUE(read_file(dir / "y.vtu") == x) << "RSF round trip gives a different mesh";
  EXPECT_TRUE(read_file(dir / "z.vtu") == x) << "a second run gives a different mesh";
  const auto tets = [&](const char* name) {
    return nlohmann::json::parse(read_file(dir / name)).at("quality").at("tets").get<long>();
  };
  EXPECT_EQ(tets("y.report.json"), tets("x.report.json"));
}

// A SEG-Y cube of a built-in model meshes to the same mesh as its RSF; a rotated survey is
// meshed in its own frame, placed in the world by the report.
TEST(Cli, SegyCubeMeshesLikeTheRsfOfTheSameModel) {
  const fs::path dir = fresh_dir();
  ASSERT_EQ(run_cli("model topo -o " + (dir / "m.sgy").string()).exit_code, 0);
  ASSERT_EQ(run_cli("model topo -o " + (dir / "m.rsf").string()).exit_code, 0);
  const CliRun segy =
      run_cli("mesh " + (dir / "m.sgy").string() + " --dz 50 -o " + (dir / "s").string());
  ASSERT_EQ(segy.exit_code, 0) << segy.err;
  const CliRun rsf = run_cli("mesh " + (dir / "m.rsf").string() + " -o " + (dir / "r").string());
  ASSERT_EQ(rsf.exit_code, 0) << rsf.err;
  const std::string mesh = read_file(dir / "r.h5");
  ASSERT_FALSE(mesh.empty());
  EXPECT_TRUE(read_file(dir / "s.h5") == mesh) << "the SEG-Y cube gives another mesh";

  seistet::Grid rotated = seistet::models::make_builtin_model("topo");
  rotated.frame = seistet::Grid::Frame{{500000, 7000000}, {0.6, 0.8}, {-0.8, 0.6}};
  seistet::io::write_segy(rotated, (dir / "rotated.sgy").string());
  const CliRun turned =
      run_cli("mesh " + (dir / "rotated.sgy").string() + " --dz 50 -o " + (dir / "t").string());
  ASSERT_EQ(turned.exit_code, 0) << turned.err;
  const nlohmann::json report = nlohmann::json::parse(read_file(dir / "t.report.json"));
  ASSERT_TRUE(report.contains("frame")) << report.dump();
  EXPECT_NEAR(report["frame"]["origin"][0].get<double>(), 500000, 0.01);
  EXPECT_NEAR(report["frame"]["x_axis"][1].get<double>(), 0.8, 1e-4);
  EXPECT_NEAR(report["frame"]["y_axis"][0].get<double>(), -0.8, 1e-4);
  const auto tets = [&](const char* name) {
    return nlohmann::json::parse(read_file(dir / name)).at("quality").at("tets").get<double>();
  };
  EXPECT_NEAR(tets("t.report.json"), tets("r.report.json"), 0.02 * tets("r.report.json"));
}

TEST(Cli, HelpAndVersionExitZero) {
  const CliRun run = run_cli("--help");
  EXPECT_EQ(run.exit_code, 0);
  EXPECT_NE(run.out.find("mesh"), std::string::npos) << run.out;
  const CliRun version = run_cli("--version");
  EXPECT_EQ(version.exit_code, 0);
  EXPECT_EQ(version.out.rfind("seistet 0.", 0), 0u) << version.out;
  EXPECT_NE(version.out.find('('), std::string::npos) << version.out;  // the revision
}

struct BadInput {
  std::string args;     ///< after "mesh"; {in} = the input directory, {out} = the output one
  std::string message;  ///< expected in stderr
};

TEST(Cli, BadInputExitsWithCodeTwoNamingTheProblemAndWritesNothing) {
  const std::vector<BadInput> cases = {
      {"{in}/missing.rsf -o {out}/x", "missing.rsf"},
      {"{in}/bad.rsf -o {out}/x", "n1=abc"},
      {"builtin:layers -o {out}/x --fmax -1", "--fmax"},
      {"builtin:layers -o {out}/x --epw 0", "--epw"},
      {"builtin:layers -o {out}/x --hmin 100 --hmax 50", "--hmin must be <= --hmax"},
      {"builtin:layers -o {out}/x --jump -0.1", "--jump"},
      {"builtin:layers -o {out}/x --sharp-jump -0.01", "--sharp-jump"},
      {"builtin:layers -o {out}/x --sharpness 0.5", "--sharpness"},
      {"builtin:layers -o {out}/x --threads 0", "--threads"},
      {"builtin:nope -o {out}/x", "nope"},
      {"builtin:layers -o {out}/x --bogus", "--bogus"},
      {"builtin:layers -o {out}/x --min-region xyz", "--min-region"},
      {"builtin:layers", "--output"},
      {"{in}/cube.sgy -o {out}/x", "give the depth spacing with --dz"},
      {"{in}/cube.sgy -o {out}/x --dz 50 --dx 50", "--dx and --dy go together"},
      {"{in}/cube.sgy -o {out}/x --dz -5", "--dz"},
      {"{in}/bad.rsf -o {out}/x --dz 50", "apply to SEG-Y, NumPy and HDF5 models"},
      {"{in}/cube.sgy -o {out}/x --dz 50 --axes zyx", "apply to NumPy and HDF5 models"},
      {"builtin:layers -o {out}/x --inline-byte 9", "apply to SEG-Y models"},
      {"builtin:layers -o {out}/x --format msh,msh22", "both write PREFIX.msh"},
      {"builtin:layers -o {out}/x --size-by vs", "--size-by vs needs --vs"},
      {"builtin:layers -o {out}/x --vs {in}/small.rsf", "is not the velocity model's"},
      {"builtin:layers -o {out}/x --vs {in}/fast_vs.rsf", "is not below vp"},
      {"builtin:layers -o {out}/x --rho {in}/gcc.rsf", "looks like g/cm^3"},
      {"{in}/labels.rsf -o {out}/x --materials {in}/short.csv", "label, name, vp, vs, rho"},
      {"{in}/labels.rsf -o {out}/x --materials {in}/partial.csv", "no row for label 1"},
      {"{in}/labels.rsf -o {out}/x --materials {in}/partial.csv --vs {in}/fast_vs.rsf",
       "contradict"},
      {"builtin:layers -o {out}/x --format h5,stl", "--format takes"},
  };
  const fs::path inputs = fresh_dir("_inputs");
  {
    std::ofstream header(inputs / "bad.rsf");
    header << "n1=abc n2=2 n3=2 d1=1 d2=1 d3=1 esize=4 data_format=native_float in=bad.rsf@\n";
    std::ofstream data(inputs / "bad.rsf@", std::ios::binary);
    data << std::string(16, '\0');
  }
  const seistet::Grid layers = seistet::models::make_builtin_model("layers");
  seistet::io::write_segy(layers, (inputs / "cube.sgy").string());
  seistet::Grid property = layers;  // vs = vp everywhere, then a density in g/cm^3
  seistet::io::write_rsf(property, (inputs / "fast_vs.rsf").string());
  for (float& v : property.velocity) v = 2.2f;
  seistet::io::write_rsf(property, (inputs / "gcc.rsf").string());
  for (std::size_t i = 0; i < property.node_count(); ++i)
    property.velocity[i] = layers.velocity[i] < 2000 ? 0.0f : 1.0f;  // labels 0 and 1
  seistet::io::write_rsf(property, (inputs / "labels.rsf").string());
  std::ofstream(inputs / "short.csv") << "0, water, 1500, 0\n";
  std::ofstream(inputs / "partial.csv") << "0, water, 1500, 0, 1000\n";
  property.nx -= 1;
  property.velocity.resize(property.node_count());
  seistet::io::write_rsf(property, (inputs / "small.rsf").string());
  for (std::size_t k = 0; k < cases.size(); ++k) {
    SCOPED_TRACE(cases[k].args);
    const fs::path dir = fresh_dir("_" + std::to_string(k));
    std::string args = "mesh " + cases[k].args;
    for (const auto& [key, path] : {std::pair{"{in}", inputs}, std::pair{"{out}", dir}}) {
      for (std::size_t at; (at = args.find(key)) != std::string::npos;) {
        args.replace(at, std::string(key).size(), path.string());
      }
    }
    const CliRun run = run_cli(args);
    EXPECT_EQ(run.exit_code, 2) << run.err;
    EXPECT_NE(run.err.find(cases[k].message), std::string::npos) << run.err;
    EXPECT_TRUE(entries(dir).empty()) << "left behind: " << entries(dir).front();
  }
}

}  // namespace
