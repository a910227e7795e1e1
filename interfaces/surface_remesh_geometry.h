// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// Private to the surface remesher: the CGAL kernel types and the angle measure that both the
// patch remesher (patch_remesher.cpp) and the rounds' statistics (surface_remesh.cpp) use. Apart
// from surface_remesh_internal.h because this kernel header alone costs seconds per file to
// compile.

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>

namespace seistet::interfaces::detail {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = Kernel::Point_3;
using Vector = Kernel::Vector_3;

/// Cosine of the smallest angle of triangle (a, b, c), the one opposite the shortest edge; 1
/// for a degenerate triangle. Remeshing decisions compare these (a larger cosine is a smaller
/// angle): an acos per candidate cost 15 % of the surface stage.
double min_angle_cos(const Point& a, const Point& b, const Point& c);

}  // namespace seistet::interfaces::detail
