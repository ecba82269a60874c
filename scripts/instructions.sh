#!/usr/bin/env bash
# Instructions each built-in scenario executes in `knuckle_core::scenario::run::run`, as
# `cargo bench --bench mechanics -- scenario/` runs it (the model built first; the
# integration and the observations, no files), counted by valgrind's callgrind. This
# shared machine's speed drifts by a quarter within minutes; the instruction count of a
# run does not, so A/B comparisons of the code use it (docs/performance.md).
#
#   scripts/instructions.sh [SCENARIO ...]    default: every built-in run with the wire
#
# Needs valgrind (Debian: `apt-get install valgrind`). Builds the example in release
# mode first (with the features of KNUCKLE_FEATURES, if set, in CARGO_TARGET_DIR if set);
# do not run it while another build of knuckle runs (Symbolica, README licence note).
set -euo pipefail
cd "$(dirname "$0")/.."
command -v valgrind >/dev/null || { echo "error: valgrind not found (Debian: apt-get install valgrind)" >&2; exit 2; }
cargo build --release --example run_scenario ${KNUCKLE_FEATURES:+--features "$KNUCKLE_FEATURES"}
bin="${CARGO_TARGET_DIR:-target}/release/examples/run_scenario"
runs=("$@")
[ ${#runs[@]} -gt 0 ] || mapfile -t runs < <("$bin" --wire-runs)
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
printf '%-20s %18s\n' scenario instructions
for s in "${runs[@]}"; do
    valgrind --tool=callgrind --callgrind-out-file="$out/$s.out" \
        --toggle-collect='knuckle_core::scenario::run::run' \
        "$bin" "$s" >"$out/$s.log" 2>&1 ||
        { grep -v '^==' "$out/$s.log" >&2; exit 2; }
    total=$(sed -n 's/^\(summary\|totals\): //p' "$out/$s.out" | head -n 1)
    [ -n "$total" ] || { echo "error: $s: no instruction total in callgrind's output" >&2; exit 2; }
    printf '%-20s %18s\n' "$s" "$total"
done
