// SPDX-License-Identifier: AGPL-3.0-or-later
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "core/errors.h"
#include "io/rsf.h"
#include "models/builtin_models.h"

namespace seistet::io {
namespace {

namespace fs = std::filesystem;

/// A fresh directory per test, so tests never see each other's files.
std::string test_directory() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const fs::path dir = fs::path(SEISTET_TEST_TMP) /
                       (std::string("rsf_") + info->test_suite_name() + "_" + info->name());
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir.string();
}

void write_file(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  ASSERT_TRUE(out.good()) << path;
}

std::string float_bytes(const std::vector<float>& values, bool big_endian) {
  std::string bytes;
  for (const float value : values) {
    std::uint32_t bits = 0;
    std::memcpy(&bits, &value, 4);
    for (int i = 0; i < 4; ++i) {
      const int shift = big_endian ? 24 - 8 * i : 8 * i;
      bytes += static_cast<char>((bits >> shift) & 0xff);
    }
  }
  return bytes;
}

bool host_is_little_endian() {
  const std::uint32_t one = 1;
  unsigned char first = 0;
  std::memcpy(&first, &one, 1);
  return first == 1;
}

std::string native_bytes(const std::vector<float>& values) {
  return float_bytes(values, !host_is_little_endian());
}

/// 24 distinct velocities for a 2 x 3 x 4 (n1 x n2 x n3) grid.
std::vector<float> ramp(std::size_t count = 24) {
  std::vector<float> values(count);
  for (std::size_t i = 0; i < count; ++i) values[i] = 1500.0f + 10.0f * static_cast<float>(i);
  return values;
}

void expect_same_grid(const Grid& a, const Grid& b) {
  EXPECT_EQ(a.nx, b.nx);
  EXPECT_EQ(a.ny, b.ny);
  EXPECT_EQ(a.nz, b.nz);
  EXPECT_EQ(a.dx, b.dx);
  EXPECT_EQ(a.dy, b.dy);
  EXPECT_EQ(a.dz, b.dz);
  EXPECT_EQ(a.ox, b.ox);
  EXPECT_EQ(a.oy, b.oy);
  EXPECT_EQ(a.oz, b.oz);
  ASSERT_EQ(a.velocity.size(), b.velocity.size());
  for (std::size_t i = 0; i < a.velocity.size(); ++i) {
    if (std::isnan(a.velocity[i])) {
      EXPECT_TRUE(std::isnan(b.velocity[i])) << "node " << i;
    } else {
      EXPECT_EQ(a.velocity[i], b.velocity[i]) << "node " << i;
    }
  }
}

/// Expects `read` to throw InputError whose message contains every one of `needles`.
void expect_input_error(const std::function<void()>& read,
                        const std::vector<std::string>& needles) {
  try {
    read();
    ADD_FAILURE() << "no InputError thrown";
  } catch (const InputError& error) {
    const std::string message = error.what();
    for (const std::string& needle : needles) {
      EXPECT_NE(message.find(needle), std::string::npos)
          << "message \"" << message << "\" lacks \"" << needle << "\"";
    }
  }
}

TEST(Rsf, RoundTripIsExact) {
  const std::string dir = test_directory();
  Grid grid;
  grid.nx = 5;
  grid.ny = 4;
  grid.nz = 3;
  grid.dx = 12.5;
  grid.dy = 0.1;
  grid.dz = 1.0 / 3.0;
  grid.ox = -1234.5678;
  grid.oy = 1e7 / 3;
  grid.oz = -0.0625;
  grid.velocity.resize(grid.node_count());
  for (std::size_t i = 0; i < grid.velocity.size(); ++i) {
    grid.velocity[i] = 1500.0f + 0.1f * static_cast<float>(i * i);
  }
  grid.velocity[0] = std::numeric_limits<float>::quiet_NaN();
  grid.velocity[17] = std::numeric_limits<float>::quiet_NaN();
  grid.velocity[3] = 0.0f;
  grid.velocity[4] = -1.0f;

  const std::string header = dir + "/model.rsf";
  write_rsf(grid, header);
  expect_same_grid(grid, read_rsf(header));
}

TEST(Rsf, WrittenPairCanBeMovedAndLeavesNoTemporaryFiles) {
  const std::string dir = test_directory();
  const Grid grid = models::make_builtin_model("wedge");
  write_rsf(grid, dir + "/wedge.rsf");
  for (const auto& entry : fs::directory_iterator(dir)) {
    EXPECT_EQ(entry.path().filename().string().find(".tmp-"), std::string::npos) << entry.path();
  }
  fs::create_directories(dir + "/moved");
  fs::rename(dir + "/wedge.rsf", dir + "/moved/wedge.rsf");
  fs::rename(dir + "/wedge.rsf@", dir + "/moved/wedge.rsf@");
  expect_same_grid(grid, read_rsf(dir + "/moved/wedge.rsf"));
}

TEST(Rsf, ReadsHandWrittenHeader) {
  const std::string dir = test_directory();
  write_file(dir + "/values.bin", native_bytes(ramp()));
  // A program line with its own key=value pairs, overridden later; quoted values; n3 missing.
  write_file(dir + "/model.rsf",
             "sfspike n1=7 n2=9 d1=3 in=\"/nonexistent\" out=stdout\n"
             "\tn1=2 n2=12 d1=10 d2=20 o1=-5\n"
             "\tlabel1=\"depth below sea level\" esize=4 data_format=\"native_float\"\n"
             "\tin='values.bin' o2=\"100.5\"\n");
  const Grid grid = read_rsf(dir + "/model.rsf");
  EXPECT_EQ(grid.nz, 2);
  EXPECT_EQ(grid.nx, 12);
  EXPECT_EQ(grid.ny, 1);
  EXPECT_EQ(grid.dz, 10);
  EXPECT_EQ(grid.dx, 20);
  EXPECT_EQ(grid.dy, 1);
  EXPECT_EQ(grid.oz, -5);
  EXPECT_EQ(grid.ox, 100.5);
  EXPECT_EQ(grid.oy, 0);
  EXPECT_EQ(grid.velocity, ramp());
}

TEST(Rsf, ReadsAbsoluteDataPath) {
  const std::string dir = test_directory();
  const std::string data = fs::absolute(dir + "/elsewhere.bin").string();
  write_file(data, native_bytes(ramp()));
  fs::create_directories(dir + "/headers");
  write_file(dir + "/headers/model.rsf", "n1=2 n2=3 n3=4 d1=1 d2=1 d3=1 in=\"" + data + "\"\n");
  EXPECT_EQ(read_rsf(dir + "/headers/model.rsf").velocity, ramp());
}

TEST(Rsf, ReadsDataAfterMarkerForStdin) {
  const std::string dir = test_directory();
  write_file(dir + "/model.rsf",
             "n1=2 n2=3 n3=4 d1=1 d2=1 d3=1\nin=\"stdin\"\n\014\014\004" + native_bytes(ramp()));
  const Grid grid = read_rsf(dir + "/model.rsf");
  EXPECT_EQ(grid.velocity, ramp());
}

TEST(Rsf, XdrFloatEqualsNative) {
  const std::string dir = test_directory();
  const std::vector<float> values = {1500.25f, -0.0f, 3000.5f, 1e-3f, 4500.0f, 0.0f};
  write_file(dir + "/native.bin", native_bytes(values));
  write_file(dir + "/xdr.bin", float_bytes(values, true));
  write_file(dir + "/native.rsf", "n1=3 n2=2 d1=5 d2=5 in=native.bin\n");
  write_file(dir + "/xdr.rsf", "n1=3 n2=2 d1=5 d2=5 data_format=\"xdr_float\" in=xdr.bin\n");
  const Grid native = read_rsf(dir + "/native.rsf");
  const Grid xdr = read_rsf(dir + "/xdr.rsf");
  EXPECT_EQ(native.velocity, values);
  expect_same_grid(native, xdr);
}

TEST(Rsf, RejectsMissingFiles) {
  const std::string dir = test_directory();
  expect_input_error([&] { read_rsf(dir + "/absent.rsf"); }, {"absent.rsf", "not found"});
  write_file(dir + "/model.rsf", "n1=2 n2=3 n3=4 d1=1 d2=1 d3=1 in=nodata.bin\n");
  expect_input_error([&] { read_rsf(dir + "/model.rsf"); }, {"model.rsf", "nodata.bin"});
}

TEST(Rsf, RejectsShortData) {
  const std::string dir = test_directory();
  write_file(dir + "/data.bin", native_bytes(ramp(23)));
  write_file(dir + "/model.rsf", "n1=2 n2=3 n3=4 d1=1 d2=1 d3=1 in=data.bin\n");
  expect_input_error([&] { read_rsf(dir + "/model.rsf"); },
                     {"data.bin", "expected 96 bytes", "found 92"});
  write_file(dir + "/stdin.rsf",
             "n1=2 n2=3 n3=4 d1=1 d2=1 d3=1 in=stdin\n\014\014\004" + native_bytes(ramp(20)));
  expect_input_error([&] { read_rsf(dir + "/stdin.rsf"); },
                     {"stdin.rsf", "expected 96 bytes", "found 80"});
  write_file(dir + "/nomarker.rsf", "n1=2 n2=3 n3=4 d1=1 d2=1 d3=1 in=stdin\n");
  expect_input_error([&] { read_rsf(dir + "/nomarker.rsf"); }, {"nomarker.rsf", "marker"});
}

TEST(Rsf, RejectsBadFields) {
  const std::string dir = test_directory();
  write_file(dir + "/data.bin", native_bytes(ramp()));
  struct Case {
    std::string fields;  // replaces the valid "n1=2 n2=3 n3=4 d1=1 d2=1 d3=1"
    std::vector<std::string> needles;
  };
  const std::vector<Case> cases = {
      {"n2=3 n3=4 d1=1 d2=1 d3=1", {"n1"}},
      {"n1=2 n2=abc n3=4 d1=1 d2=1 d3=1", {"n2=abc"}},
      {"n1=2 n2=3.5 n3=4 d1=1 d2=1 d3=1", {"n2=3.5"}},
      {"n1=0 n2=3 n3=4 d1=1 d2=1 d3=1", {"n1=0"}},
      {"n1=2 n2=3 n3=-4 d1=1 d2=1 d3=1", {"n3=-4"}},
      {"n1=2 n2=3 n3=4 n4=2 d1=1 d2=1 d3=1", {"n4=2"}},
      {"n1=99999999999999999999 n2=3 n3=4 d1=1 d2=1 d3=1", {"n1=99999999999999999999"}},
      {"n1=100000 n2=100000 n3=1000 d1=1 d2=1 d3=1", {"n1=100000", "4000000000"}},
      {"n1=9223372036854775807 n2=3 n3=4 d1=1 d2=1 d3=1", {"n1=9223372036854775807"}},
      {"n1=3037000500 n2=3037000500 n3=4 d1=1 d2=1 d3=1", {"n2=3037000500"}},
      {"n1=2 n2=3 n3=4 d1=1 d3=1", {"d2"}},
      {"n1=2 n2=3 n3=4 d1=1 d2=0 d3=1", {"d2=0"}},
      {"n1=2 n2=3 n3=4 d1=1 d2=-20 d3=1", {"d2=-20"}},
      {"n1=2 n2=3 n3=4 d1=nan d2=1 d3=1", {"d1=nan"}},
      {"n1=2 n2=3 n3=4 d1=1 d2=1 d3=inf", {"d3=inf"}},
      {"n1=2 n2=3 n3=4 d1=1 d2=1 d3=10m", {"d3=10m"}},
      {"n1=2 n2=3 n3=4 d1=1 d2=1 d3=1 o2=west", {"o2=west"}},
      {"n1=2 n2=3 n3=4 d1=1 d2=1 d3=1 esize=8", {"esize=8"}},
      {"n1=2 n2=3 n3=4 d1=1 d2=1 d3=1 data_format=ascii_float", {"data_format=ascii_float"}},
      {"n1=2 n2=3 n3=4 d1=1 d2=1 d3=1 data_format=\"native_int\"", {"data_format=native_int"}},
  };
  for (std::size_t i = 0; i < cases.size(); ++i) {
    SCOPED_TRACE(cases[i].fields);
    const std::string header = dir + "/case" + std::to_string(i) + ".rsf";
    write_file(header, cases[i].fields + "\nin=data.bin\n");
    std::vector<std::string> needles = cases[i].needles;
    needles.push_back("case" + std::to_string(i) + ".rsf");
    expect_input_error([&] { read_rsf(header); }, needles);
  }
  write_file(dir + "/noin.rsf", "n1=2 n2=3 n3=4 d1=1 d2=1 d3=1\n");
  expect_input_error([&] { read_rsf(dir + "/noin.rsf"); }, {"noin.rsf", "in"});
}

TEST(Rsf, RejectsAllAirButAcceptsSomeAir) {
  const std::string dir = test_directory();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  write_file(dir + "/air.bin", native_bytes({0.0f, nan, -1.0f, nan}));
  write_file(dir + "/air.rsf", "n1=2 n2=2 d1=1 d2=1 in=air.bin\n");
  expect_input_error([&] { read_rsf(dir + "/air.rsf"); }, {"air.rsf", "air"});
  write_file(dir + "/some.bin", native_bytes({0.0f, nan, 2000.0f, nan}));
  write_file(dir + "/some.rsf", "n1=2 n2=2 d1=1 d2=1 in=some.bin\n");
  const Grid grid = read_rsf(dir + "/some.rsf");
  EXPECT_EQ(grid.velocity[2], 2000.0f);
  EXPECT_TRUE(std::isnan(grid.velocity[3]));
}

TEST(Rsf, WarnsAboutKilometresPerSecond) {
  const std::string dir = test_directory();
  write_file(dir + "/kms.bin", native_bytes({1.5f, 2.0f, 3.5f, 4.5f}));
  write_file(dir + "/kms.rsf", "n1=2 n2=2 d1=0.02 d2=0.02 in=kms.bin\n");
  std::vector<std::string> warnings;
  read_rsf(dir + "/kms.rsf", &warnings);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("multiply by 1000"), std::string::npos) << warnings[0];

  write_file(dir + "/ms.bin", native_bytes({1500.0f, 2000.0f, 3500.0f, 4500.0f}));
  write_file(dir + "/ms.rsf", "n1=2 n2=2 d1=20 d2=20 in=ms.bin\n");
  warnings.clear();
  read_rsf(dir + "/ms.rsf", &warnings);
  EXPECT_TRUE(warnings.empty());
}

TEST(Rsf, WriteFailureIsInputError) {
  const std::string dir = test_directory();
  const Grid grid = models::make_builtin_model("layers");
  expect_input_error([&] { write_rsf(grid, dir + "/no/such/dir/model.rsf"); }, {"model.rsf"});
}

}  // namespace
}  // namespace seistet::io
