// SPDX-License-Identifier: AGPL-3.0-or-later
// SEG-Y cubes: written from grids and read back (IEEE and IBM floats, inline- and
// crossline-sorted, rotated surveys), segyio's own test files, and broken files.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <vector>

#include "core/errors.h"
#include "io/segy.h"

namespace seistet::io {
namespace {

namespace fs = std::filesystem;

constexpr long kTrace0 = 3600;
constexpr long kTraceHeader = 240;

std::string test_directory() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const fs::path dir = fs::path(SEISTET_TEST_TMP) / (std::string("segy_") + info->name());
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir.string();
}

/// 6 inlines x 5 crosslines x 7 samples with a distinct, plausible velocity at every node.
Grid small_cube() {
  Grid g;
  g.nx = 6;
  g.ny = 5;
  g.nz = 7;
  g.dx = 12.5;
  g.dy = 25;
  g.dz = 10;
  g.ox = 400000;
  g.oy = 6500000;
  g.velocity.resize(g.node_count());
  for (std::size_t i = 0; i < g.velocity.size(); ++i) {
    const auto [ix, iy, iz] = g.node_of(i);
    g.velocity[i] = static_cast<float>(1500 + 100 * iz + 7.25 * ix + 0.5 * iy);
  }
  return g;
}

void expect_same_geometry(const Grid& a, const Grid& b) {
  EXPECT_EQ(a.nx, b.nx);
  EXPECT_EQ(a.ny, b.ny);
  EXPECT_EQ(a.nz, b.nz);
  EXPECT_NEAR(a.dx, b.dx, 1e-9 * b.dx);
  EXPECT_NEAR(a.dy, b.dy, 1e-9 * b.dy);
  EXPECT_DOUBLE_EQ(a.dz, b.dz);
  EXPECT_NEAR(a.ox, b.ox, 1e-6);
  EXPECT_NEAR(a.oy, b.oy, 1e-6);
  EXPECT_DOUBLE_EQ(a.oz, b.oz);
}

SegyReadOptions with_dz(double dz) {
  SegyReadOptions o;
  o.dz = dz;
  return o;
}

/// Overwrites bytes of a file in place, big-endian as SEG-Y stores them.
void patch(const std::string& path, long offset, std::uint32_t value, int bytes) {
  std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
  f.seekp(offset);
  for (int i = bytes - 1; i >= 0; --i) f.put(static_cast<char>((value >> (8 * i)) & 0xff));
  ASSERT_TRUE(f.good()) << path;
}

/// The InputError message of `read`, or "" when it does not throw one.
std::string error_of(const std::string& path, const SegyReadOptions& options) {
  try {
    read_segy(path, options);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(Segy, IeeeRoundTripIsExact) {
  const std::string path = test_directory() + "/cube.sgy";
  const Grid grid = small_cube();
  write_segy(grid, path);
  EXPECT_TRUE(looks_like_segy(path));
  EXPECT_EQ(fs::file_size(path), static_cast<std::uintmax_t>(
                                     kTrace0 + grid.nx * grid.ny * (kTraceHeader + 4 * grid.nz)));
  const Grid back = read_segy(path, with_dz(10));
  expect_same_geometry(back, grid);
  EXPECT_FALSE(back.frame);
  EXPECT_EQ(back.velocity, grid.velocity);
  EXPECT_FALSE(fs::exists(path + ".tmp-" + std::to_string(::getpid())));
}

TEST(Segy, GivenBinSizesKeepTheCdpPlacement) {
  const std::string path = test_directory() + "/cube.sgy";
  write_segy(small_cube(), path);
  SegyReadOptions options = with_dz(10);
  options.dx = options.dy = 5;
  std::vector<std::string> warnings;
  const Grid g = read_segy(path, options, &warnings);
  EXPECT_EQ(g.dx, 5);
  EXPECT_EQ(g.dy, 5);
  EXPECT_NEAR(g.ox, 400000, 1e-6);
  EXPECT_NEAR(g.oy, 6500000, 1e-6);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("not from the CDP X/Y (12.5, 25 m)"), std::string::npos)
      << warnings[0];
}

TEST(Segy, IbmFloatsCrosslineSortedReadTheSame) {
  const std::string path = test_directory() + "/cube.sgy";
  const Grid grid = small_cube();
  SegyWriteOptions options;
  options.ibm_float = true;
  options.crossline_sorted = true;
  write_segy(grid, path, options);
  const Grid back = read_segy(path, with_dz(10));
  expect_same_geometry(back, grid);
  ASSERT_EQ(back.velocity.size(), grid.velocity.size());
  for (std::size_t i = 0; i < grid.velocity.size(); ++i) {
    // IBM floats hold 24 bits of hexadecimal mantissa: at worst 2^-20 relative.
    EXPECT_NEAR(back.velocity[i], grid.velocity[i], 1e-6 * grid.velocity[i]) << i;
  }
}

TEST(Segy, RotatedSurveyIsMeshedInItsOwnFrame) {
  const std::string path = test_directory() + "/rotated.sgy";
  Grid grid = small_cube();
  const double angle = 30 * M_PI / 180;
  grid.frame = Grid::Frame{
      {grid.ox, grid.oy}, {std::cos(angle), std::sin(angle)}, {-std::sin(angle), std::cos(angle)}};
  write_segy(grid, path);
  const Grid back = read_segy(path, with_dz(10));
  ASSERT_TRUE(back.frame);
  EXPECT_EQ(back.ox, 0);
  EXPECT_EQ(back.oy, 0);
  // CDP X/Y are stored to the centimetre.
  EXPECT_NEAR(back.dx, grid.dx, 0.01);
  EXPECT_NEAR(back.dy, grid.dy, 0.01);
  for (int k = 0; k < 2; ++k) {
    EXPECT_NEAR(back.frame->origin[k], grid.frame->origin[k], 0.01);
    EXPECT_NEAR(back.frame->x_axis[k], grid.frame->x_axis[k], 1e-3);
    EXPECT_NEAR(back.frame->y_axis[k], grid.frame->y_axis[k], 1e-3);
  }
  EXPECT_EQ(back.velocity, grid.velocity);
}

// segyio's small.sgy (../shared/data/SOURCES.md): 5 inlines 1-5 x 5 crosslines 20-24 x 50
// samples, value il + xl/100 + sample/1e5, CDP X/Y all zero.
TEST(Segy, SegyioSmallHasTheGeometryItsSourceGives) {
  const std::string path = std::string(SEISTET_SHARED_DATA) + "/segyio-small.sgy";
  EXPECT_TRUE(looks_like_segy(path));
  SegyReadOptions options = with_dz(4);
  options.velocities = false;
  EXPECT_NE(error_of(path, options).find("give the bin sizes with --dx and --dy"),
            std::string::npos)
      << error_of(path, options);
  options.dx = options.dy = 25;
  const Grid g = read_segy(path, options);
  EXPECT_EQ(g.nx, 5);
  EXPECT_EQ(g.ny, 5);
  EXPECT_EQ(g.nz, 50);
  EXPECT_EQ(g.dx, 25);
  for (std::size_t i = 0; i < g.velocity.size(); ++i) {
    const auto [ix, iy, iz] = g.node_of(i);
    EXPECT_NEAR(g.velocity[i], (1 + ix) + (20 + iy) / 100.0 + iz / 1e5, 1e-6) << i;
  }
  // As a velocity model its values are km/s-like: rejected, saying why.
  options.velocities = true;
  EXPECT_NE(error_of(path, options).find("km/s"), std::string::npos);
}

// normal-small.sgy: the same cube with CDP X = 10 (il - 1), Y = 10 (xl - 20): 10 m bins.
TEST(Segy, SegyioNormalSmallTakesItsBinsFromTheCdpCoordinates) {
  const std::string path = std::string(SEISTET_SHARED_DATA) + "/segyio-normal-small.sgy";
  SegyReadOptions options = with_dz(4);
  options.velocities = false;
  const Grid g = read_segy(path, options);
  EXPECT_EQ(g.nx, 5);
  EXPECT_EQ(g.ny, 5);
  EXPECT_EQ(g.nz, 50);
  EXPECT_DOUBLE_EQ(g.dx, 10);
  EXPECT_DOUBLE_EQ(g.dy, 10);
  EXPECT_EQ(g.ox, 0);
  EXPECT_EQ(g.oy, 0);
  EXPECT_FALSE(g.frame);
  EXPECT_NEAR(g.velocity[g.index(2, 3, 4)], 3 + 0.23 + 4e-5, 1e-6);
}

TEST(Segy, BrokenFilesAreRejectedNamingTheCause) {
  const std::string dir = test_directory();
  const Grid grid = small_cube();
  const std::string good = dir + "/good.sgy";
  write_segy(grid, good);
  const long trace_bytes = kTraceHeader + 4 * grid.nz;
  const auto variant = [&](const std::string& name) {
    const std::string path = dir + "/" + name + ".sgy";
    fs::copy_file(good, path, fs::copy_options::overwrite_existing);
    return path;
  };
  const auto expect_error = [&](const std::string& path, const std::string& words,
                                const SegyReadOptions& options = with_dz(10)) {
    const std::string message = error_of(path, options);
    EXPECT_NE(message.find(path), std::string::npos) << message;
    EXPECT_NE(message.find(words), std::string::npos)
        << "expected '" << words << "' in: " << message;
  };
  expect_error(dir + "/missing.sgy", "no such file");
  {
    const std::string path = dir + "/short.sgy";
    std::ofstream(path) << "C 1 not much";
    expect_error(path, "shorter than its 3600 bytes");
  }
  std::string path = variant("truncated");
  fs::resize_file(path, fs::file_size(path) - 10);
  expect_error(path, "whole number of traces");
  path = variant("missing_trace");
  fs::resize_file(path, fs::file_size(path) - trace_bytes);
  expect_error(path, "not one trace per inline and crossline");
  path = variant("integers");
  patch(path, 3224, 2, 2);
  expect_error(path, "4-byte integers");
  path = variant("little_endian");
  patch(path, 3224, 0x0500, 2);
  expect_error(path, "little-endian");
  path = variant("junk_format");
  patch(path, 3224, 0x4242, 2);
  expect_error(path, "not SEG-Y");
  path = variant("one_sample");
  patch(path, 3220, 1, 2);
  expect_error(path, "one node thick");
  path = variant("duplicate");
  patch(path, kTrace0 + trace_bytes + 188, 1, 4);  // trace 1 is inline 1 as trace 0
  patch(path, kTrace0 + trace_bytes + 192, 1, 4);
  expect_error(path, "are both inline 1, crossline 1");
  path = variant("off_grid");
  patch(path, kTrace0 + 7 * trace_bytes + 180, 1, 4);  // CDP X of trace 7: 1 cm from 0
  expect_error(path, "off the regular grid");
  expect_error(good, "--dz", SegyReadOptions{});
  SegyReadOptions only_dx = with_dz(10);
  only_dx.dx = 5;
  expect_error(good, "--dx and --dy go together", only_dx);
  SegyReadOptions bad_byte = with_dz(10);
  bad_byte.inline_byte = 190;
  expect_error(good, "byte 190", bad_byte);
  path = variant("fast");
  patch(path, kTrace0 + kTraceHeader + 8, 0x4B189680, 4);  // 1e7 m/s at trace 0, sample 2
  expect_error(path, "implausible velocity");
  path = variant("all_air");
  {
    Grid air = grid;
    std::fill(air.velocity.begin(), air.velocity.end(), std::nanf(""));
    write_segy(air, path);
  }
  expect_error(path, "every node is air");
}

// Mutated cubes (bytes of the binary header, of trace headers and of samples overwritten,
// files cut or grown) are read or rejected with an InputError naming the file: never another
// exception, a crash or a hang.
TEST(Segy, FuzzedCubesAreReadOrRejectedWithInputError) {
  const std::string dir = test_directory();
  const std::string good = dir + "/good.sgy";
  write_segy(small_cube(), good);
  std::ifstream in(good, std::ios::binary);
  const std::string bytes{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  std::mt19937 random(20261221);
  int accepted = 0, rejected = 0;
  const std::string path = dir + "/fuzzed.sgy";
  for (int round = 0; round < 400; ++round) {
    std::string mutated = bytes;
    // A few overwritten bytes, then in one round of four the file cut or grown.
    for (int k = 1 + static_cast<int>(random() % 3); k > 0; --k) {
      switch (random() % 3) {
        case 0:  // the binary header's fields
          mutated[3200 + random() % 400] = static_cast<char>(random());
          break;
        case 1: {  // a trace header
          const std::size_t trace = random() % 30;
          mutated[kTrace0 + trace * (kTraceHeader + 28) + random() % kTraceHeader] =
              static_cast<char>(random());
          break;
        }
        default:  // anywhere
          mutated[random() % mutated.size()] = static_cast<char>(random());
      }
    }
    if (random() % 4 == 0) {
      mutated.resize(random() % 2 ? random() % mutated.size() : mutated.size() + random() % 600);
    }
    std::ofstream(path, std::ios::binary | std::ios::trunc) << mutated;
    try {
      const Grid grid = read_segy(path, with_dz(10));
      EXPECT_EQ(grid.velocity.size(), grid.node_count());
      ++accepted;
    } catch (const InputError& error) {
      EXPECT_NE(std::string(error.what()).find(path), std::string::npos) << error.what();
      ++rejected;
    } catch (const std::exception& error) {
      ADD_FAILURE() << "round " << round << ": " << error.what();
    }
  }
  EXPECT_GT(accepted, 20);
  EXPECT_GT(rejected, 100);
}

TEST(Segy, FilesThatAreNotSegyDoNotLookLikeIt) {
  const std::string dir = test_directory();
  const std::string rsf = dir + "/model.rsf";
  std::ofstream(rsf) << "n1=10 n2=10 n3=10\nd1=1 d2=1 d3=1\nin=model.rsf@\n";
  EXPECT_FALSE(looks_like_segy(rsf));
  EXPECT_FALSE(looks_like_segy(dir + "/missing.sgy"));
}

}  // namespace
}  // namespace seistet::io
