// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// Velocity models stored as bare 3-D arrays: NumPy .npy files and HDF5 datasets.

#include <array>
#include <string>
#include <vector>

#include "core/grid.h"

namespace seistet::io {

/// How a 3-D array becomes a grid. An array carries no geometry (a .npy file none at all, an
/// HDF5 dataset what its attributes say), so these supply or override it.
struct ArrayReadOptions {
  /// The array's axes, first index first: "xyz" is v[ix][iy][iz] (C order: z varies fastest),
  /// "zyx" v[iz][iy][ix]. Empty: the HDF5 attribute `axes`, else "xyz".
  std::string axes;
  /// Spacing along x, y, z (m); 0 takes it from the HDF5 attribute `spacing` (x, y, z).
  double dx = 0, dy = 0, dz = 0;
  /// Origin (m, z down) along each axis whose `origin_given` is set; else the HDF5 attribute
  /// `origin`, else 0.
  double ox = 0, oy = 0, oz = 0;
  std::array<bool, 3> origin_given{false, false, false};
  /// Check the samples as velocities in m/s (check_velocities); off to read other arrays.
  bool velocities = true;
};

/// Reads a NumPy .npy file (format versions 1-3): a 3-D array of float32/float64 or integers
/// of 1-8 bytes, either byte order, C or Fortran order. Spacing must be given (dx, dy, dz).
/// Throws InputError naming the file and the field for: a missing or short file, a header that
/// is not .npy's, another dtype, not 3 dimensions, an axis of one node, a missing spacing, data
/// shorter than the shape, the bounds of grid_checks.h. Trailing bytes give a warning.
Grid read_npy(const std::string& path, const ArrayReadOptions& options,
              std::vector<std::string>* warnings = nullptr);

/// True when the file starts with the .npy magic bytes.
bool looks_like_npy(const std::string& path);

/// Reads dataset `spec` = "FILE.h5:/path/to/dataset" of an HDF5 file ("FILE.h5" alone: its one
/// 3-D dataset at the root): a numeric 3-D array; attributes on the dataset `spacing` and
/// `origin` (3 numbers each, x y z order, m) and `axes` (a string as ArrayReadOptions::axes)
/// give the geometry unless the options do. Throws InputError naming the file, dataset or
/// attribute for: a file that is not HDF5, a missing dataset (the 3-D ones are listed), not 3
/// dimensions, a non-numeric type, attributes of the wrong size, the checks of read_npy.
Grid read_hdf5_model(const std::string& spec, const ArrayReadOptions& options,
                     std::vector<std::string>* warnings = nullptr);

/// The file part of an HDF5 model spec, when that file starts with the HDF5 signature, else "".
std::string hdf5_file_of(const std::string& spec);

}  // namespace seistet::io
