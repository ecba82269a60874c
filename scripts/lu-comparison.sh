#!/usr/bin/env bash
# The Newton iterations' LU compared end to end on the seven runs on the wire
# (docs/performance.md, "The Newton iterations' LU"): instructions per run
# (scripts/instructions.sh) with knuckle's own LU (the knuckle-sparse-lu crate) and with
# each of diffsol's: NalgebraLU and FaerLU on dense matrices, FaerSparseLU and
# SuiteSparse's KLU on sparse ones (with diffsol's coloured difference Jacobian).
#
#   scripts/lu-comparison.sh [LU ...]    default: own nalgebra faer faer-sparse klu
#
# Builds knuckle with the `lu-comparison` feature in target/lu-comparison (a full build
# of its own, about a quarter of an hour on two cores, so that the main target keeps its
# build). Needs valgrind and, for KLU, Debian's libsuitesparse-dev, libclang-dev and
# cmake. Do not run it while another build of knuckle runs (Symbolica, README licence note).
set -euo pipefail
cd "$(dirname "$0")/.."
lus=("$@")
[ ${#lus[@]} -gt 0 ] || lus=(own nalgebra faer faer-sparse klu)
export CARGO_TARGET_DIR="$PWD/target/lu-comparison" KNUCKLE_FEATURES=lu-comparison
export SUITESPARSE_LIBRARY_DIR="${SUITESPARSE_LIBRARY_DIR:-/usr/lib/x86_64-linux-gnu}"
export SUITESPARSE_INCLUDE_DIR="${SUITESPARSE_INCLUDE_DIR:-/usr/include/suitesparse}"
for lu in "${lus[@]}"; do
    echo "== KNUCKLE_LU=$lu"
    KNUCKLE_LU="$lu" scripts/instructions.sh
done
