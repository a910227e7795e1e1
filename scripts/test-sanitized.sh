#!/usr/bin/env bash
# Builds everything with AddressSanitizer and UndefinedBehaviorSanitizer (build-sanitize/) and
# runs the whole test suite under them: the unit tests, the reader fuzz cases, the MPI runs and
# the random-geology property test. Any report fails the run.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/install-deps.sh
cmake -S . -B build-sanitize -DCMAKE_BUILD_TYPE=Release -DSEISTET_BUILD_TESTS=ON \
  -DSEISTET_SANITIZE=ON
cmake --build build-sanitize -j "$(nproc)"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
# Leak detection off: OpenMPI keeps its allocations to the end by design.
export ASAN_OPTIONS=detect_leaks=0:abort_on_error=1
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
# gempy2's retries multiply a sanitized real-model run past its timeout; the random-geology and
# MPI tests run the retries under the sanitizers.
export SEISTET_REAL_MODELS_ARGS="--retry-rounds 0"
ctest --test-dir build-sanitize --output-on-failure -j 2
