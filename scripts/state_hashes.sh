#!/usr/bin/env bash
# The state_hash of every shipped scenario and bench workload, one line each, so that a
# change that must not alter physics (a restructure, an optimisation) can be checked:
#   scripts/state_hashes.sh [--quick] > hashes.txt   and diff against an earlier list.
# Scenarios that run for hours (the full-scale Chapter 3 bins) are stopped at a short
# simulated time (--stop-at) and, since a stopped run writes no summary, identified by the
# checksum of their history.csv (every sample of energy, contacts, bonds and wall forces);
# the rest run to the end. --quick runs the short ones only.
set -euo pipefail
cd "$(dirname "$0")/.."
tilth=$(realpath "${TILTH:-target/release/tilth}")
threads=${THREADS:-2}
quick=0; [ "${1:-}" = "--quick" ] && quick=1
out=$(mktemp -d)
hash_of() { grep -o '"state_hash": *"[0-9a-f]*"' "$1/summary.json" | grep -o '[0-9a-f]\{16\}'; }
run() { # name scenario [stop-at]
  local name=$1 sc=$2 stop=${3:-}
  local args=(run "$PWD/$sc" --out "$out/$name" --threads "$threads" --quiet) cwd=$PWD
  # a stopped run starts in its own folder, so no saved bin (bins/) moves its start
  [ -n "$stop" ] && { args+=(--stop-at "$stop"); cwd=$(mktemp -d -p "$out"); }
  (cd "$cwd" && "$tilth" "${args[@]}") >/dev/null 2>"$out/$name.err" || { echo "$name FAILED: $(tail -1 "$out/$name.err")"; return; }
  if [ -n "$stop" ]; then
    echo "$name (stop-at $stop s) history-md5 $(md5sum < "$out/$name/history.csv" | cut -c1-16)"
  else
    echo "$name $(hash_of "$out/$name")"
  fi
}
run blade_block scenarios/blade_block.toml
run tiny_drop studies/tiny/drop.toml
run quickstart_0.05s scenarios/quickstart.toml 0.05
if [ $quick = 0 ]; then
  run quickstart scenarios/quickstart.toml
  for s in L125 L75 L200; do run ch3_scaled_$s scenarios/ch3/scaled_$s.toml; done
  for s in full_L125 full_L75 full_L200 disc_no_residue; do run ch3_$s scenarios/ch3/$s.toml 0.0004; done
fi
for w in granular bonded disc; do
  [ $quick = 1 ] && [ $w != granular ] && continue
  echo "bench_$w $("$tilth" bench --workload $w --threads "$threads" --json | grep -o '"state_hash": *"[0-9a-f]*"' | grep -o '[0-9a-f]\{16\}')"
done
rm -rf "$out"
