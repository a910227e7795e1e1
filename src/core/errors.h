// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// Typed errors. Libraries throw these; only the CLI turns them into exit codes.

#include <stdexcept>
#include <string>

namespace seistet {

/// Bad input file, field or option value (CLI exit code 2).
struct InputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// A meshing stage failed on valid input (CLI exit code 3).
struct MeshingError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

}  // namespace seistet
