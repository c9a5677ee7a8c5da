#!/usr/bin/env bash
# A/B timing of two phasma binaries, alternating them run by run on the same cases, so that the
# machine's drift hits both alike. Prints each case's times and the medians' ratio (new/old).
#
#   bench/scripts/ab.sh OLD_BINARY NEW_BINARY [PAIRS]
#
# Cases: `bench solver` on the 3D Sod tube and the Sedov blast (median step, ns per particle
# step), and whole runs with outputs off whose summary.json gives ns per particle update: one-
# and two-fluid dust on the 3D dusty wave, the planet-disc with individual timesteps.
set -uo pipefail
old=$1
new=$2
pairs=${3:-5}
work=$(mktemp -d)
off=(--set output.render_every=0 --set output.dump_every=0 --set output.movie=false --threads 2)
cases=(
  "sod3d-256 (bench solver, 2 threads)|solver sod3d-256"
  "sedov3d-1e5 (bench solver, 2 threads)|solver sedov3d-1e5"
  "dustywave 3D one-fluid, 9216 particles|run dustywave --set setup.dimension=3 --set setup.nx=64 --set time.t_end=0.02 --set dust.k_drag=[1]"
  "dustywave 3D two-fluid, 18432 particles|run dustywave --set setup.dimension=3 --set setup.nx=64 --set time.t_end=0.02 --set dust.k_drag=[1] --set dust.method=two-fluid"
  "planet-disc 20000, individual, one orbit|run planet-disc --set setup.n=20000 --set time.t_end=6.2832"
  "warp 20000, global step, t = 10|run warp --set setup.n=20000 --set time.t_end=10 --set time.timestepping=global"
)
measure() { # binary, case spec -> ns per particle (step or update)
  local bin=$1 kind=$2; shift 2
  if [ "$kind" = solver ]; then
    "$bin" bench solver --case "$1" --threads 2 2>/dev/null | awk '/^RESULT/ {print $3}'
  else
    rm -rf "$work/out"
    "$bin" --quiet run "$@" "${off[@]}" -o "$work/out" >/dev/null 2>&1
    python3 -c "import json; print(json.load(open('$work/out/summary.json'))['ns_per_particle_update'])"
  fi
}
for c in "${cases[@]}"; do
  label=${c%%|*}
  read -r -a spec <<<"${c#*|}"
  a=(); b=()
  for ((k = 0; k < pairs; k++)); do
    a+=("$(measure "$old" "${spec[@]}")")
    b+=("$(measure "$new" "${spec[@]}")")
  done
  python3 - "$label" "${a[*]}" "${b[*]}" <<'PY'
import statistics, sys
label, a, b = sys.argv[1], [float(x) for x in sys.argv[2].split()], [float(x) for x in sys.argv[3].split()]
ma, mb = statistics.median(a), statistics.median(b)
f = lambda v: ", ".join(f"{x:.0f}" for x in v)
print(f"| {label} | {f(a)} | **{ma:.0f}** | {f(b)} | **{mb:.0f}** | {mb / ma:.3f} |")
PY
done
rm -rf "$work"
