// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// Pictures of a mesh a person would rather look at than read, as SVG.

#include <string>

#include "core/tet_mesh.h"

namespace seistet::quality {

/// An SVG cross-section of `mesh` by the plane where coordinate `axis` (0 x, 1 y, 2 z; model
/// coordinates, origin added) equals `position`: every tet the plane cuts as its cut polygon,
/// filled by the tet's velocity on a colour scale from the slowest to the fastest (grey without
/// velocities), with the mesh edges drawn over it and a scale bar; z runs down the page in
/// vertical sections (depth), unless `z_up`. Empty when the plane cuts no tet.
std::string section_svg(const TetMesh& mesh, int axis, double position, bool z_up = false);

/// An SVG histogram of the tets' smallest dihedral angles (1-degree bins from 0 to 90, log
/// counts), with the 5 and 10 degree marks and the smallest angle written on it.
std::string dihedral_histogram_svg(const TetMesh& mesh);

}  // namespace seistet::quality
