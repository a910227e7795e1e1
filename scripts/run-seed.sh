#!/usr/bin/env bash
# Installs what is missing, builds (Release) and meshes the built-in seed model at 5 Hz.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DSEISTET_BUILD_TESTS=OFF >/dev/null
cmake --build build -j "$(nproc)" --target seistet
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
# One rank per core: every rank takes surface patches and subdomains; rank 0 alone runs the grid
# passes (on --threads threads, default 2).
mpirun --oversubscribe --bind-to none -n "$(nproc)" ./build/src/cli/seistet mesh builtin:seed \
  -o out/seed --fmax 5 --epw 4 --format h5,vtu "$@"
