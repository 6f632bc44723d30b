#!/usr/bin/env bash
# tilth against LAMMPS (and LIGGGHTS where installed) on the `granular` workload, side by
# side in one sitting: the codes alternate REPS times, so the machine's drift (10–30 % over
# an hour here) hits both alike. Each run prints a RESULT line; the end prints the medians
# and the ratio tilth / LAMMPS.
#   bash bench/compare.sh [REPS=3] [NP=1]
# NP > 1 runs the peers with mpirun -np NP and tilth with --threads NP.
# Needs: target/release/tilth (cargo build --release), and once per machine
#   apt-get install -y --no-install-recommends lammps liggghts python3-numpy
set -euo pipefail
REPS=${1:-3}; NP=${2:-1}
HERE=$(cd "$(dirname "$0")" && pwd); ROOT=$(cd "$HERE/.." && pwd)
G=$HERE/granular; W=${W:-$(mktemp -d)}
TILTH=${TILTH:-$ROOT/target/release/tilth}
command -v lmp >/dev/null || { echo "lmp not found: apt-get install -y --no-install-recommends lammps" >&2; exit 1; }
[ -x "$TILTH" ] || { echo "$TILTH not found: cargo build --release -p tilth-cli" >&2; exit 1; }
export OMP_NUM_THREADS=1
# the summaries need numpy: the first python3 that has it (a pyenv one may not)
PY=python3; $PY -c 'import numpy' 2>/dev/null || PY=/usr/bin/python3
$PY "$G/xyz2data.py" "$G/settled.xyz" "$W/settled.data" >/dev/null
launch() { if [ "$NP" = 1 ]; then "$@"; else mpirun --allow-run-as-root --bind-to none -np "$NP" "$@"; fi; }
echo "# $(date -u '+%Y-%m-%d %H:%M UTC'), $(nproc --all) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), np/threads $NP"
: > "$W/results"
for rep in $(seq 1 "$REPS"); do
  rm -f "$W"/lmp_timed.*.dump
  launch lmp -in "$G/in.lmp_bench" -var data "$W/settled.data" -var dumps "$W/lmp_timed" -log "$W/lmp.log" >/dev/null
  $PY "$G/summarize.py" "$W/lmp.log" "$W/lmp_timed" "LAMMPS(np=$NP)" | tee -a "$W/results"
  if command -v liggghts >/dev/null; then
    rm -f "$W"/lig_timed.*.dump
    launch liggghts -in "$G/in.lig_bench" -var data "$W/settled.data" -var dumps "$W/lig_timed" -log "$W/lig.log" >/dev/null
    $PY "$G/summarize.py" "$W/lig.log" "$W/lig_timed" "LIGGGHTS(np=$NP)" | tee -a "$W/results"
  fi
  "$TILTH" bench --workload granular --threads "$NP" --json > "$W/tilth.json"
  $PY - "$W/tilth.json" "$NP" <<'PY' | tee -a "$W/results"
import json, sys
r = json.load(open(sys.argv[1]))
r = r[0] if isinstance(r, list) else r
ph = r["phase_s"]; tot = sum(ph.values()) or 1
print("tilth(threads=%s) RESULT spheres %d steps %d wall_s %.3f particle_steps_per_s %.4g mean_pairs %.1f mean_wall %.1f "
      "ns_per_contact_step %.2f motion_ns_per_particle_step %.1f phases %s" % (sys.argv[2], r["particles"], r["steps"], r["wall_s"],
      r["particle_steps_per_s"], r["sphere_pairs_in_contact"], r["wall_contacts"],
      r["wall_s"] / r["steps"] / (r["sphere_pairs_in_contact"] + r["wall_contacts"]) * 1e9,
      ph["motion"] / r["steps"] / r["particles"] * 1e9,
      " / ".join("%s %.0f%%" % (k, 100 * v / tot) for k, v in ph.items())))
PY
done
$PY - "$W/results" <<'PY'
import re, statistics, sys
rate = {}
for line in open(sys.argv[1]):
    m = re.match(r"(\S+) RESULT .*particle_steps_per_s (\S+)", line)
    if m:
        rate.setdefault(m.group(1).split("(")[0], []).append(float(m.group(2)))
med = {k: statistics.median(v) for k, v in rate.items()}
for k, v in med.items():
    print("median %-9s %.3g particle-steps/s over %d runs (%s)" % (k, v, len(rate[k]), ", ".join("%.3g" % x for x in rate[k])))
if "tilth" in med and "LAMMPS" in med:
    print("ratio tilth / LAMMPS = %.2f" % (med["tilth"] / med["LAMMPS"]))
PY
