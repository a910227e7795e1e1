// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// Built-in synthetic velocity models.

#include <string>
#include <vector>

#include "core/grid.h"

namespace seistet::models {

struct ModelInfo {
  std::string name;
  std::string description;
};

std::vector<ModelInfo> builtin_models();

/// Builds the named model. Throws InputError for an unknown name (listing the known ones).
Grid make_builtin_model(const std::string& name);

}  // namespace seistet::models
