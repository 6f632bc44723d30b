#!/usr/bin/env bash
# Interleaved A/B of tilth binaries on one `tilth bench` workload: the binaries alternate
# REPS times, so the machine's drift (±20 % within minutes here) hits each alike. Prints per
# run the particle-steps/s, motion ns per particle-step, the phase seconds and the state
# hash (equal hashes: the change is bit-identical).
#   bash bench/ab.sh REPS "BIN_A BIN_B" BENCH_ARGS...
#   e.g. bash bench/ab.sh 4 "/tmp/tilth-old target/release/tilth" --workload granular --threads 1
# Processes running niced (background studies) are paused meanwhile and resumed on exit.
set -euo pipefail
REPS=$1; BINS=$2; shift 2
PY=python3; $PY -c 'import json' 2>/dev/null || PY=/usr/bin/python3
PAUSED=$(ps -eo pid=,ni= | awk '$2 > 0 {print $1}')
[ -n "$PAUSED" ] && kill -STOP $PAUSED 2>/dev/null || true
trap '[ -n "$PAUSED" ] && kill -CONT $PAUSED 2>/dev/null || true' EXIT
for rep in $(seq 1 "$REPS"); do
  for b in $BINS; do
    "$b" bench "$@" --json | $PY -c "
import json, sys
r = json.loads(sys.stdin.read()); r = r[0] if isinstance(r, list) else r
ph = r['phase_s']
print('%s rate %.3g motion_ns %.1f %s hash %s' % (sys.argv[1], r['particle_steps_per_s'],
      ph['motion'] / r['steps'] / r['particles'] * 1e9,
      ' '.join('%s %.2f' % kv for kv in ph.items()), r.get('state_hash')))" "$b"
  done
done
