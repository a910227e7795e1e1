// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// The checks every model reader holds a grid to, so that RSF, SEG-Y, NumPy and HDF5 inputs
// are accepted and rejected alike. Each throws InputError("FILE: ...") naming what is wrong.

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "core/grid.h"

namespace seistet::io {

/// Geometry bounds (metres): beyond them a file is corrupt or in other units, and the mesher
/// would overflow or run for hours on what looks like a tiny grid.
constexpr double kMinSpacing = 1e-3;
constexpr double kMaxSpacing = 1e5;
constexpr double kMaxOrigin = 1e8;
constexpr double kMaxExtent = 1e7;
constexpr std::uint64_t kMaxNodes = 4'000'000'000;
/// Velocities of real models in m/s lie well inside these bounds: the fastest rocks in the
/// mantle are below 14000 m/s, and a model whose fastest node is below 20 (slower than any
/// soil) is in km/s. Positive values below 1 are air markers or corrupt data; they would ask
/// for elements far smaller than the grid, on which surface remeshing does not converge.
constexpr float kKilometresPerSecondBound = 20.0f;
constexpr float kMinVelocity = 1.0f;
constexpr float kMaxVelocity = 20000.0f;

[[noreturn]] void fail(const std::string& file, const std::string& message);

/// "%g" of `x`, as the messages print numbers.
std::string format_number(double x);

/// One axis of a grid read from `file`, named `axis` in messages ("x (inline)", "d2", ...):
/// at least 2 nodes (a grid one node thick has nothing three-dimensional to mesh), a finite
/// spacing in [kMinSpacing, kMaxSpacing], spanning at most kMaxExtent, and a finite origin
/// within kMaxOrigin of 0.
void check_axis(const std::string& file, const std::string& axis, std::int64_t nodes,
                double spacing, double origin);

/// At most kMaxNodes nodes in all.
void check_node_count(const std::string& file, std::int64_t nx, std::int64_t ny, std::int64_t nz);

/// How messages name node i of a grid (each format counts its axes its own way).
using NodeName = std::function<std::string(const Grid& grid, std::size_t i)>;

/// "node (ix, iy, iz) = (...)": the mesh's axis names.
std::string xyz_node_name(const Grid& grid, std::size_t i);

/// Velocities must be m/s within the bounds above; NaN and values <= 0 are air: no infinite
/// value, none above kMaxVelocity, not every node air, a fastest node of at least
/// kKilometresPerSecondBound (else km/s), no positive value below kMinVelocity.
void check_velocities(const std::string& file, const Grid& grid,
                      const NodeName& node_name = xyz_node_name);

/// What a property grid holds, for attach_property.
enum class Property { kVs, kDensity };

/// Checks `property` (read from `file` with no velocity checks) against the velocity model
/// `grid` and stores its values as grid.vs or grid.rho. It must have the grid's nodes, spacing
/// and origin. vs: finite, 0 (a fluid) or positive up to kMaxVelocity, below vp, not km/s.
/// Density: finite, in [kMinDensity, kMaxDensity] kg/m^3 at every node that is not air (a
/// largest value below 20 is g/cm^3). Values at air nodes are ignored (set to 0).
void attach_property(const std::string& file, const Grid& property, Property kind, Grid& grid);

/// Stores the integer ids of `labels` (read from `file` with no velocity checks, the ids as
/// values) as grid.material: negative is air (its velocity set to 0). It must have the grid's
/// nodes, spacing and origin; every id an integer; every non-air node a positive velocity.
void attach_labels(const std::string& file, const Grid& labels, Grid& grid,
                   const NodeName& node_name = xyz_node_name);

/// One row of a material table.
struct Material {
  std::int32_t label = 0;
  std::string name;
  float vp = 0, vs = 0, rho = 0;  ///< m/s, m/s (0: a fluid), kg/m^3
};

/// Reads a material table a person writes by hand: CSV, one row per material "label, name, vp,
/// vs, rho"; '#' starts a comment, blank lines and a first row of column names are skipped.
/// Throws InputError naming the file and line for a row that is not five fields, a label that
/// is not an integer >= 0 or comes twice, a name that is empty, or properties outside the
/// bounds of every reader (vp, vs < vp in m/s, density in kg/m^3).
std::vector<Material> read_materials(const std::string& path);

/// The model a label volume and its material table describe: grid.material from `labels` (as
/// attach_labels), and velocity, vs and rho of each node from its material's row. Throws
/// InputError naming the table and the label of a node whose label has no row.
void apply_materials(const std::string& table, const std::vector<Material>& materials,
                     const std::string& labels_file, const Grid& labels, Grid& grid);

constexpr float kMinDensity = 500.0f;    ///< kg/m^3: lighter than any water or rock
constexpr float kMaxDensity = 25000.0f;  ///< kg/m^3: denser than any rock

}  // namespace seistet::io
