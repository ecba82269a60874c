#!/usr/bin/env bash
# The user's geometry loop, timed: change one value of a spec (L1 of the `long`
# configuration, 2.954 m, by a tenth of a millimetre), run `cargo build --release`, and
# print the seconds from the edit to a runnable `target/release/knuckle`; then put the
# value back and build again (the second time printed as well). docs/performance.md,
# "Build", quotes it. Needs a finished build first; do not run it while another build of
# knuckle runs (Symbolica, README licence note).
set -euo pipefail
cd "$(dirname "$0")/.."
spec=kinematics-spec/knuckle_boom.toml
grep -q '^L1 = 2.954$' "$spec" || { echo "error: $spec: no line 'L1 = 2.954' to change" >&2; exit 2; }
cargo build --release --quiet
restore() { sed -i 's/^L1 = 2.9541$/L1 = 2.954/' "$spec"; }
trap restore EXIT
for value in 2.9541 2.954; do
    sed -i "0,/^L1 = 2.954[1]*$/s//L1 = $value/" "$spec"
    start=$(date +%s.%N)
    cargo build --release --quiet
    target/release/knuckle kinematics --help >/dev/null
    end=$(date +%s.%N)
    printf 'L1 = %s: %.1f s from the edit to a runnable knuckle\n' "$value" "$(echo "$end - $start" | bc)"
done
