#!/bin/bash
# SPDX-License-Identifier: AGPL-3.0-or-later
# Example Slurm job: mesh a velocity model with seistet on 4 nodes x 32 ranks.
# Submit with: sbatch docs/slurm/seistet-seed.sbatch MODEL.rsf OUTPUT_PREFIX
#
# Rank 0 reads the model, builds and meshes the interfaces (a few threads help there), then every
# rank meshes subdomains; the ranks write OUTPUT_PREFIX.h5 together (MPI-IO), so put the output
# on the parallel file system. The mesh does not depend on the number of ranks.
#SBATCH --job-name=seistet
#SBATCH --nodes=4
#SBATCH --ntasks-per-node=32
#SBATCH --cpus-per-task=1
#SBATCH --mem=0                 # rank 0 holds the whole velocity grid and the surface complex
#SBATCH --time=01:00:00
#SBATCH --output=seistet-%j.log

set -euo pipefail
MODEL=${1:?usage: sbatch seistet-seed.sbatch MODEL.rsf OUTPUT_PREFIX}
PREFIX=${2:?usage: sbatch seistet-seed.sbatch MODEL.rsf OUTPUT_PREFIX}
SEISTET=${SEISTET:-$HOME/seistet/build/src/cli/seistet}

# About 4 blocks per rank keeps every rank busy to the end (largest subdomains go first).
RANKS=$((SLURM_NNODES * SLURM_NTASKS_PER_NODE))
FRACTION=$(python3 -c "print(1 / (4 * $RANKS))")

srun --cpu-bind=cores "$SEISTET" mesh "$MODEL" -o "$PREFIX" \
  --fmax 10 --epw 4 --block-fraction "$FRACTION" --threads 1 --format h5

# PREFIX.report.json holds per-stage times, per-rank subdomains / tets / seconds / peak memory.
