// SPDX-License-Identifier: AGPL-3.0-or-later
#include <gtest/gtest.h>

#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <limits>
#include <random>
#include <string>
#include <typeinfo>
#include <vector>

#include "core/bytes.h"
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
  // A program line with its own key=value pairs, overridden later; quoted values (UTF-8 in a
  // label); CRLF line ends; o3 missing.
  write_file(dir + "/model.rsf",
             "sfspike n1=7 n2=9 d1=3 in=\"/nonexistent\" out=stdout\n"
             "\tn1=2 n2=3 n3=4 d1=10 d2=20 d3=30.5 o1=-5\r\n"
             "\tlabel1=\"Tiefe unter NN (m) \xc3\xa4\" esize=4 data_format=\"native_float\"\n"
             "\tin='values.bin' o2=\"100.5\"\n");
  const Grid grid = read_rsf(dir + "/model.rsf");
  EXPECT_EQ(grid.nz, 2);
  EXPECT_EQ(grid.nx, 3);
  EXPECT_EQ(grid.ny, 4);
  EXPECT_EQ(grid.dz, 10);
  EXPECT_EQ(grid.dx, 20);
  EXPECT_EQ(grid.dy, 30.5);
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
  const float nan = std::numeric_limits<float>::quiet_NaN();
  // Mostly air, so that the byte-order test sees few samples.
  const std::vector<float> values = {1500.25f, -0.0f, 3000.5f, 1.25f, 4500.0f, 0.0f,
                                     nan,      nan,   nan,     -1.0f, nan,     nan};
  write_file(dir + "/native.bin", native_bytes(values));
  write_file(dir + "/xdr.bin", float_bytes(values, true));
  write_file(dir + "/native.rsf", "n1=3 n2=2 n3=2 d1=5 d2=5 d3=5 in=native.bin\n");
  write_file(dir + "/xdr.rsf",
             "n1=3 n2=2 n3=2 d1=5 d2=5 d3=5 data_format=\"xdr_float\" in=xdr.bin\n");
  const Grid native = read_rsf(dir + "/native.rsf");
  const Grid xdr = read_rsf(dir + "/xdr.rsf");
  ASSERT_EQ(native.velocity.size(), values.size());
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (std::isnan(values[i])) {
      EXPECT_TRUE(std::isnan(native.velocity[i])) << "node " << i;
    } else {
      EXPECT_EQ(native.velocity[i], values[i]) << "node " << i;
    }
  }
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
      // A grid one node thick along an axis.
      {"n1=1 n2=3 n3=24 d1=1 d2=1 d3=1", {"n1=1", "axis 1 (z)", "one node thick"}},
      {"n1=2 n2=1 n3=12 d1=1 d2=1 d3=1", {"n2=1", "axis 2 (x)", "one node thick"}},
      {"n1=2 n2=12 d1=1 d2=1", {"n3=1", "n3 is missing", "axis 3 (y)", "one node thick"}},
      {"n1=24 d1=1", {"n2=1", "n2 is missing", "axis 2 (x)"}},
      // Spacings, origins and extents beyond the documented bounds, or in km.
      {"n1=2 n2=3 n3=4 d1=1 d2=1e308 d3=1", {"d2=1e308", "spacing outside [0.001, 100000] m"}},
      {"n1=2 n2=3 n3=4 d1=99999999999 d2=1 d3=1", {"d1=99999999999", "spacing outside"}},
      {"n1=2 n2=3 n3=4 d1=1 d2=1 d3=0.0001", {"d3=0.0001", "spacing outside"}},
      {"n1=2 n2=3 n3=4 d1=1 d2=1 d3=1e-320", {"d3=1e-320", "spacing outside"}},
      {"n1=2 n2=3 n3=4 d1=1 d2=1 d3=1e999", {"d3=1e999", "not a finite number"}},
      {"n1=2 n2=3 n3=4 d1=1 d2=1 d3=1 o1=1e9", {"o1=1e9", "origin beyond 1e+08 m"}},
      {"n1=2 n2=3 n3=4 d1=1 d2=1 d3=1 o2=-1e308", {"o2=-1e308", "origin beyond"}},
      {"n1=2 n2=3 n3=4 d1=1 d2=1 d3=1 o3=nan", {"o3=nan", "not a finite number"}},
      {"n1=2 n2=3 n3=4 d1=1 d2=1 d3=1 o3=-inf", {"o3=-inf", "not a finite number"}},
      {"n1=2 n2=3 n3=4 d1=1 d2=1 d3=1 o1=", {"o1=", "not a number"}},
      {"n1=2 n2=200 n3=4 d1=1 d2=100000 d3=1",
       {"n2=200 d2=100000", "(n2-1)*d2 = 1.99e+07 m", "more than 1e+07 m"}},
      {"n1=2 n2=3 n3=4 d1=0.02 d2=0.02 d3=0.02 unit1=km", {"unit1=km", "metres"}},
      {"n1=2 n2=3 n3=4 d1=1 d2=1 d3=1 unit3=\"KM\"", {"unit3=KM", "multiply d3 and o3 by 1000"}},
      // Duplicate keys: the last one wins, here a bad one.
      {"n1=2 n2=3 n3=4 d1=1 d2=1 d3=1 d2=-1", {"d2=-1"}},
      {"n1=2 n2=3 n3=4 d1=1 d2=1 d3=1 esize=4 esize=2", {"esize=2"}},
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
  expect_input_error([&] { read_rsf(dir + "/noin.rsf"); }, {"noin.rsf", "missing field in"});
}

TEST(Rsf, AcceptsTheBoundsThemselves) {
  const std::string dir = test_directory();
  write_file(dir + "/data.bin", native_bytes(ramp()));
  write_file(dir + "/model.rsf",
             "n1=2 n2=3 n3=4 d1=0.001 d2=100000 d3=1 o1=-1e8 o2=1e8 unit1=m in=data.bin\n");
  const Grid grid = read_rsf(dir + "/model.rsf");
  EXPECT_EQ(grid.dz, 1e-3);
  EXPECT_EQ(grid.dx, 1e5);
  EXPECT_EQ(grid.oz, -1e8);
}

TEST(Rsf, RejectsDataFilesThatAreNotFiles) {
  const std::string dir = test_directory();
  fs::create_directories(dir + "/sub");
  write_file(dir + "/dir.rsf", "n1=2 n2=3 n3=4 d1=1 d2=1 d3=1 in=sub\n");
  expect_input_error([&] { read_rsf(dir + "/dir.rsf"); }, {"dir.rsf", "in=sub", "is a directory"});
  write_file(dir + "/empty.rsf", "n1=2 n2=3 n3=4 d1=1 d2=1 d3=1 in=\"\"\n");
  expect_input_error([&] { read_rsf(dir + "/empty.rsf"); }, {"empty.rsf", "is a directory"});
  expect_input_error([&] { read_rsf(dir + "/sub"); }, {"sub", "is a directory"});
  write_file(dir + "/dev.rsf", "n1=2 n2=3 n3=4 d1=1 d2=1 d3=1 in=/dev/null\n");
  expect_input_error([&] { read_rsf(dir + "/dev.rsf"); },
                     {"dev.rsf", "/dev/null", "not a regular file"});
}

TEST(Rsf, WarnsAboutTrailingData) {
  const std::string dir = test_directory();
  write_file(dir + "/data.bin", native_bytes(ramp(25)) + "xyz");
  write_file(dir + "/model.rsf", "n1=2 n2=3 n3=4 d1=1 d2=1 d3=1 in=data.bin\n");
  std::vector<std::string> warnings;
  EXPECT_EQ(read_rsf(dir + "/model.rsf", &warnings).velocity, ramp());
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("model.rsf"), std::string::npos) << warnings[0];
  EXPECT_NE(warnings[0].find("7 trailing bytes after the 24 samples"), std::string::npos)
      << warnings[0];
  EXPECT_EQ(read_rsf(dir + "/model.rsf").velocity, ramp());  // no warning channel: still read

  write_file(dir + "/stdin.rsf",
             "n1=2 n2=3 n3=4 d1=1 d2=1 d3=1 in=stdin\n\014\014\004" + native_bytes(ramp(26)));
  warnings.clear();
  EXPECT_EQ(read_rsf(dir + "/stdin.rsf", &warnings).velocity, ramp());
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("8 trailing bytes"), std::string::npos) << warnings[0];

  write_file(dir + "/exact.rsf", "n1=2 n2=3 n3=4 d1=1 d2=1 d3=1 in=exact.bin\n");
  write_file(dir + "/exact.bin", native_bytes(ramp()));
  warnings.clear();
  read_rsf(dir + "/exact.rsf", &warnings);
  EXPECT_TRUE(warnings.empty());
}

TEST(Rsf, ChecksTheDataSizeBeforeAllocating) {
  const std::string dir = test_directory();
  write_file(dir + "/data.bin", native_bytes(ramp()));
  // 3.9e9 nodes (15.6 GB) declared over 96 bytes: an error, not an allocation failure.
  write_file(dir + "/model.rsf", "n1=1000 n2=1000 n3=3900 d1=1 d2=1 d3=1 in=data.bin\n");
  expect_input_error([&] { read_rsf(dir + "/model.rsf"); },
                     {"model.rsf", "too short", "expected 15600000000 bytes", "found 96"});
}

TEST(Rsf, RejectsBinaryBytesInTheHeader) {
  const std::string dir = test_directory();
  write_file(dir + "/data.bin", native_bytes(ramp()));
  const std::string valid = "n1=2 n2=3 n3=4 d1=1 d2=1 d3=1 in=data.bin\n";
  struct Case {
    std::size_t offset;
    char byte;
    std::string hex;
  };
  // NUL, another control byte, DEL, a lone form feed (the first byte of the data marker) and
  // EOT (its last), each inside the text and at its end.
  const std::vector<Case> cases = {{5, '\0', "0x00"},    {0, '\x01', "0x01"},  {12, '\x7f', "0x7f"},
                                   {20, '\014', "0x0c"}, {41, '\004', "0x04"}, {42, '\0', "0x00"}};
  for (std::size_t i = 0; i < cases.size(); ++i) {
    std::string text = valid;
    text.insert(cases[i].offset, 1, cases[i].byte);
    SCOPED_TRACE(cases[i].hex + " at " + std::to_string(cases[i].offset));
    const std::string header = dir + "/case" + std::to_string(i) + ".rsf";
    write_file(header, text);
    expect_input_error([&] { read_rsf(header); },
                       {"case" + std::to_string(i) + ".rsf", "binary byte " + cases[i].hex,
                        "byte offset " + std::to_string(cases[i].offset) + " "});
  }
  // The data file given as the header.
  expect_input_error([&] { read_rsf(dir + "/data.bin"); },
                     {"data.bin", "binary byte 0x00 at byte offset 0", "is this the data file?"});
  // A binary byte before the data marker of in=stdin is still in the text.
  write_file(dir + "/stdin.rsf",
             "n1=2 n2=3 n3=4 d1=1 d2=1 d3=1 in=stdin\n\x02\014\014\004" + native_bytes(ramp()));
  expect_input_error([&] { read_rsf(dir + "/stdin.rsf"); },
                     {"stdin.rsf", "binary byte 0x02 at byte offset 39"});
}

TEST(Rsf, RejectsTheWrongByteOrder) {
  if (!host_is_little_endian()) GTEST_SKIP() << "the messages below name little-endian hosts";
  const std::string dir = test_directory();
  write_file(dir + "/little.bin", float_bytes(ramp(), false));
  write_file(dir + "/big.bin", float_bytes(ramp(), true));
  const std::string grid = "n1=2 n2=3 n3=4 d1=1 d2=1 d3=1 ";
  write_file(dir + "/xdr.rsf", grid + "data_format=xdr_float in=little.bin\n");
  expect_input_error(
      [&] { read_rsf(dir + "/xdr.rsf"); },
      {"xdr.rsf", "data_format=xdr_float (big-endian)", "the samples look little-endian",
       "0 of 24 have a magnitude in [0.001, 1e+07] read as big-endian",
       "24 of 24 read as little-endian", "set data_format=native_float"});
  write_file(dir + "/native.rsf", grid + "data_format=native_float in=big.bin\n");
  expect_input_error([&] { read_rsf(dir + "/native.rsf"); },
                     {"native.rsf", "data_format=native_float (little-endian)",
                      "the samples look big-endian", "set data_format=xdr_float"});
  write_file(dir + "/default.rsf", grid + "in=big.bin\n");
  expect_input_error([&] { read_rsf(dir + "/default.rsf"); },
                     {"default.rsf", "no data_format, so native_float (little-endian)",
                      "the samples look big-endian"});
  // The right order with a few odd samples among plausible ones is read, and then judged by
  // the velocity bounds.
  std::vector<float> odd = ramp();
  odd[3] = -1e-30f;
  odd[4] = -1e30f;
  write_file(dir + "/odd.bin", float_bytes(odd, true));
  write_file(dir + "/odd.rsf", grid + "data_format=xdr_float in=odd.bin\n");
  EXPECT_EQ(read_rsf(dir + "/odd.rsf").velocity, odd);
}

TEST(Rsf, RejectsImplausibleVelocities) {
  const std::string dir = test_directory();
  const std::string grid = "n1=2 n2=3 n3=4 d1=1 d2=1 d3=1 in=data.bin\n";
  write_file(dir + "/model.rsf", grid);
  const auto read_with = [&](std::size_t node, float velocity) {
    std::vector<float> values = ramp();
    values[node] = velocity;
    write_file(dir + "/data.bin", native_bytes(values));
    return read_rsf(dir + "/model.rsf");
  };
  // Node 23 is the last one, (i1,i2,i3) = (1,2,3); node 7 is (1,0,1).
  expect_input_error(
      [&] { read_with(23, 1e9f); },
      {"model.rsf", "implausible velocity 1e+09 m/s at node (i1,i2,i3) = (1,2,3)", "20000 m/s"});
  expect_input_error([&] { read_with(7, 20001.0f); },
                     {"implausible velocity 20001 m/s at node (i1,i2,i3) = (1,0,1)"});
  const float inf = std::numeric_limits<float>::infinity();
  expect_input_error([&] { read_with(7, inf); }, {"infinite velocity inf at node", "(1,0,1)"});
  expect_input_error([&] { read_with(0, -inf); }, {"infinite velocity -inf", "(0,0,0)"});
  expect_input_error(
      [&] { read_with(7, 1e-38f); },
      {"implausible velocity 1e-38 m/s at node (i1,i2,i3) = (1,0,1)", "below 1 m/s"});
  expect_input_error([&] { read_with(23, 0.5f); }, {"implausible velocity 0.5 m/s", "(1,2,3)"});
  EXPECT_EQ(read_with(7, 20000.0f).velocity[7], 20000.0f);
  EXPECT_EQ(read_with(7, 1.0f).velocity[7], 1.0f);
  EXPECT_EQ(read_with(7, -1e9f).velocity[7], -1e9f);  // negative: air
}

TEST(Rsf, LabelsMakeAirAndMustMatchTheGrid) {
  const std::string dir = test_directory();
  write_file(dir + "/model.rsf", "n1=2 n2=3 n3=4 d1=1 d2=1 d3=1 in=data.bin\n");
  write_file(dir + "/data.bin", native_bytes(ramp()));
  const auto read_with_labels = [&](const std::string& header, std::vector<float> labels) {
    write_file(dir + "/labels.rsf", header);
    write_file(dir + "/labels.bin", native_bytes(labels));
    Grid grid = read_rsf(dir + "/model.rsf");
    read_labels(dir + "/labels.rsf", grid);
    return grid;
  };
  const std::string same = "n1=2 n2=3 n3=4 d1=1 d2=1 d3=1 in=labels.bin\n";
  std::vector<float> labels(24, 1.0f);
  labels[5] = -1;  // air whatever the velocity
  labels[6] = 0;   // label 0 is a material, not air
  const Grid grid = read_with_labels(same, labels);
  ASSERT_EQ(grid.material.size(), 24u);
  EXPECT_EQ(grid.material[5], -1);
  EXPECT_TRUE(Grid::is_air(grid.velocity[5]));
  EXPECT_EQ(grid.material[6], 0);
  EXPECT_FALSE(Grid::is_air(grid.velocity[6]));

  expect_input_error(
      [&] {
        read_with_labels("n1=2 n2=3 n3=5 d1=1 d2=1 d3=1 in=labels.bin\n",
                         std::vector<float>(30, 1.0f));
      },
      {"labels.rsf", "n3=5", "n3=4"});
  expect_input_error(
      [&] { read_with_labels("n1=2 n2=3 n3=4 d1=1 d2=2 d3=1 in=labels.bin\n", labels); },
      {"labels.rsf", "d2/o2"});
  std::vector<float> fractional = labels;
  fractional[7] = 2.5f;
  expect_input_error([&] { read_with_labels(same, fractional); },
                     {"label 2.5 at node (i1,i2,i3) = (1,0,1)", "not an integer"});
  // A material where the model has air.
  std::vector<float> velocities = ramp();
  velocities[7] = 0;
  write_file(dir + "/data.bin", native_bytes(velocities));
  expect_input_error([&] { read_with_labels(same, labels); },
                     {"material 1 at node (i1,i2,i3) = (1,0,1)", "no positive velocity"});
}

TEST(Rsf, RejectsKilometresPerSecond) {
  const std::string dir = test_directory();
  std::vector<float> values = ramp();
  for (float& v : values) v /= 1000;  // 1.5 .. 1.73
  values[5] = std::numeric_limits<float>::quiet_NaN();
  values[6] = -1.0f;
  write_file(dir + "/kms.bin", native_bytes(values));
  write_file(dir + "/kms.rsf", "n1=2 n2=3 n3=4 d1=20 d2=20 d3=20 in=kms.bin\n");
  expect_input_error([&] { read_rsf(dir + "/kms.rsf"); },
                     {"kms.rsf", "maximum velocity 1.73", "km/s", "multiply the data by 1000"});
  values[9] = 19.9f;
  write_file(dir + "/kms.bin", native_bytes(values));
  expect_input_error([&] { read_rsf(dir + "/kms.rsf"); }, {"maximum velocity 19.9", "km/s"});
  values[9] = 20.0f;  // the bound itself is m/s
  write_file(dir + "/kms.bin", native_bytes(values));
  EXPECT_EQ(read_rsf(dir + "/kms.rsf").velocity[9], 20.0f);
}

/// Values a fuzzed header field is set to: out of range, negative, fractional, not numbers,
/// empty, or paths that are no data file.
const std::vector<std::string> kOddValues = {"0",          "-1",
                                             "1",          "2.5",
                                             "1e308",      "-1e308",
                                             "1e-320",     "99999999999",
                                             "nan",        "inf",
                                             "-inf",       "abc",
                                             "",           "0x10",
                                             "4294967296", "9223372036854775807",
                                             "-0",         "1e5",
                                             "20000",      "\"unterminated",
                                             "stdin",      "/",
                                             "..",         "/dev/zero",
                                             "xdr_float",  "native_float",
                                             "km",         "3900"};

std::string random_bytes(std::mt19937& random, std::size_t count) {
  std::string bytes(count, '\0');
  for (char& c : bytes) c = static_cast<char>(random() & 0xff);
  return bytes;
}

/// One random change to a header or its data.
void mutate(std::string& header, std::string& data, std::mt19937& random) {
  const auto below = [&](std::size_t n) { return n == 0 ? 0 : random() % n; };
  const float odd_velocities[] = {1e9f,
                                  -std::numeric_limits<float>::infinity(),
                                  std::numeric_limits<float>::quiet_NaN(),
                                  0.0f,
                                  1e-38f,
                                  5.0f,
                                  20000.0f,
                                  20001.0f};
  switch (random() % 11) {
    case 0:  // overwrite a header byte
      if (!header.empty()) header[below(header.size())] = static_cast<char>(random() & 0xff);
      break;
    case 1:  // insert any byte
      header.insert(below(header.size() + 1), 1, static_cast<char>(random() & 0xff));
      break;
    case 2:  // insert a byte that shifts the syntax
      header.insert(below(header.size() + 1), 1, " =\"'-.e0123456789\n"[below(18)]);
      break;
    case 3:  // delete a header byte
      if (!header.empty()) header.erase(below(header.size()), 1);
      break;
    case 4: {  // set a field's value to an odd one
      std::vector<std::size_t> equals;
      for (std::size_t i = 0; i < header.size(); ++i) {
        if (header[i] == '=') equals.push_back(i + 1);
      }
      if (equals.empty()) break;
      const std::size_t start = equals[below(equals.size())];
      std::size_t end = start;
      while (end < header.size() && !std::isspace(static_cast<unsigned char>(header[end]))) ++end;
      header.replace(start, end - start, kOddValues[below(kOddValues.size())]);
      break;
    }
    case 5: {  // a later duplicate of a key, which wins
      static const char* const keys[] = {"n1", "n2", "n3", "n4",    "d1",          "d2", "d3",
                                         "o1", "o2", "o3", "esize", "data_format", "in", "unit2"};
      header += std::string(" ") + keys[below(std::size(keys))] + "=" +
                kOddValues[below(kOddValues.size())] + "\n";
      break;
    }
    case 6:  // truncate the data
      data.resize(below(data.size() + 1));
      break;
    case 7:  // extend the data
      data += random_bytes(random, 1 + below(64));
      break;
    case 8:  // overwrite data bytes
      for (std::size_t k = 1 + below(8); k > 0 && !data.empty(); --k) {
        data[below(data.size())] = static_cast<char>(random() & 0xff);
      }
      break;
    case 9: {  // an odd velocity at one node
      if (data.size() < 4) break;
      const std::string bytes = native_bytes({odd_velocities[below(std::size(odd_velocities))]});
      data.replace(4 * below(data.size() / 4), 4, bytes);
      break;
    }
    default:  // the other byte order
      for (std::size_t i = 0; i + 4 <= data.size(); i += 4) {
        std::swap(data[i], data[i + 3]);
        std::swap(data[i + 1], data[i + 2]);
      }
      break;
  }
}

std::string printable(const std::string& bytes) {
  std::string text;
  for (const char c : bytes) {
    const auto u = static_cast<unsigned char>(c);
    if (u >= 0x20 && u < 0x7f) {
      text += c;
    } else {
      char escaped[8];
      std::snprintf(escaped, sizeof escaped, "\\x%02x", u);
      text += escaped;
    }
  }
  return text;
}

/// Every mutation of a valid pair is either read or rejected with InputError: no crash, no
/// other exception, no allocation of what a corrupt header claims.
TEST(Rsf, FuzzedInputIsReadOrRejectedWithInputError) {
  const std::string dir = test_directory();
  const std::string fields =
      "seistet fuzz\n\tn1=2 n2=3 n3=4 d1=10 d2=10.5 d3=10 o1=0 o2=-50 o3=1e3 unit1=m\n"
      "\tesize=4 data_format=native_float label1=\"depth z\"\n";
  std::mt19937 random(20240917);
  int accepted = 0, rejected = 0;
  for (int round = 0; round < 600; ++round) {
    // Every fourth round has its data in the header file, after the marker.
    const bool in_header = round % 4 == 3;
    std::string header = fields + (in_header ? "\tin=stdin\n" : "\tin=data.bin\n");
    std::string data = native_bytes(ramp());
    for (int k = 1 + static_cast<int>(random() % 3); k > 0; --k) mutate(header, data, random);
    const std::string path = dir + "/model.rsf";
    if (in_header) {
      write_file(path, header + "\014\014\004" + data);
    } else {
      write_file(path, header);
      write_file(dir + "/data.bin", data);
    }
    std::vector<std::string> warnings;
    try {
      const Grid grid = read_rsf(path, &warnings);
      EXPECT_EQ(grid.velocity.size(), grid.node_count());
      ++accepted;
    } catch (const InputError& error) {
      EXPECT_NE(std::string(error.what()).find(path), std::string::npos) << error.what();
      ++rejected;
    } catch (const std::exception& error) {
      ADD_FAILURE() << "round " << round << ": " << typeid(error).name() << ": " << error.what()
                    << "\nheader: " << printable(header) << "\ndata: " << printable(data);
    }
  }
  // Most mutations are caught, but not all inputs become errors.
  EXPECT_GT(accepted, 50);
  EXPECT_GT(rejected, 300);
}

TEST(Bytes, EmptyVectorsRoundTrip) {
  ByteWriter writer;
  writer.put_vector(std::vector<double>{});
  writer.put_string("");
  writer.put_vector(std::vector<int>{1, 2});
  writer.put_vector(std::vector<char>{});
  const std::vector<std::uint8_t> bytes = writer.take();
  ByteReader reader(bytes);
  EXPECT_TRUE(reader.get_vector<double>().empty());
  EXPECT_EQ(reader.get_string(), "");
  EXPECT_EQ(reader.get_vector<int>(), (std::vector<int>{1, 2}));
  EXPECT_TRUE(reader.get_vector<char>().empty());
  EXPECT_TRUE(reader.at_end());
  // An empty buffer (data() may be null) is truncated, not undefined behaviour.
  const std::vector<std::uint8_t> none;
  ByteReader empty(none);
  EXPECT_THROW(empty.get_vector<int>(), std::runtime_error);
}

TEST(Rsf, RejectsAllAirButAcceptsSomeAir) {
  const std::string dir = test_directory();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  write_file(dir + "/air.bin", native_bytes({0.0f, nan, -1.0f, nan, nan, nan, -1e9f, 0.0f}));
  write_file(dir + "/air.rsf", "n1=2 n2=2 n3=2 d1=1 d2=1 d3=1 in=air.bin\n");
  expect_input_error([&] { read_rsf(dir + "/air.rsf"); }, {"air.rsf", "air"});
  write_file(dir + "/some.bin", native_bytes({0.0f, nan, 2000.0f, nan, nan, nan, -1e9f, 0.0f}));
  write_file(dir + "/some.rsf", "n1=2 n2=2 n3=2 d1=1 d2=1 d3=1 in=some.bin\n");
  const Grid grid = read_rsf(dir + "/some.rsf");
  EXPECT_EQ(grid.velocity[2], 2000.0f);
  EXPECT_TRUE(std::isnan(grid.velocity[3]));
}

TEST(Rsf, WriteFailureIsInputError) {
  const std::string dir = test_directory();
  const Grid grid = models::make_builtin_model("layers");
  expect_input_error([&] { write_rsf(grid, dir + "/no/such/dir/model.rsf"); }, {"model.rsf"});
}

}  // namespace
}  // namespace seistet::io
