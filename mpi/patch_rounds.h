// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// Surface remeshing over the ranks: each round of patch tasks goes to whichever rank is free.

#include <mpi.h>

#include "interfaces/surface_remesh.h"

namespace seistet::mpi {

/// Root: a runner for remesh_complex that hands each round's patches to `threads` threads of the
/// root and to the other ranks of `comm` (largest first, to whichever is free, a patch of a later
/// round preferably to the rank that ran it before and holds its snapshot) and collects the
/// results on the root. Meanwhile every other rank must be in serve_patch_rounds. The runner
/// serves one remesh_complex call; it holds `comm` by value and is used on the root's main thread
/// only.
interfaces::PatchRunner patch_runner(MPI_Comm comm, int root, int threads);

/// Root: lets the other ranks leave serve_patch_rounds. Call it once the surfaces are done, or
/// have failed, before anything else involves the other ranks.
void end_patch_rounds(MPI_Comm comm, int root);

/// Every rank but the root: remeshes the patches the root hands out, round after round, until
/// end_patch_rounds. A failing patch ends the job (see schedule).
void serve_patch_rounds(MPI_Comm comm, int root);

}  // namespace seistet::mpi
