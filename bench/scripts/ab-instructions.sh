#!/usr/bin/env bash
# Instructions executed by whole single-threaded runs of two phasma binaries (valgrind's
# callgrind: exact counts, free of the timing noise of a shared machine). Prints each case's
# counts and their ratio (new/old).
#
#   bench/scripts/ab-instructions.sh OLD_BINARY NEW_BINARY
set -uo pipefail
old=$1
new=$2
work=$(mktemp -d)
off=(--set output.render_every=0 --set output.dump_every=0 --set output.movie=false --threads 1)
cases=(
  "sedov 3D, 5760 particles, global|sedov --set setup.nx=16 --set time.t_end=0.01"
  "sedov 3D, 5760 particles, individual|sedov --set setup.nx=16 --set time.t_end=0.01 --set time.timestepping=individual"
  "sod 3D, 20736 particles|sod --set setup.dimension=3 --set setup.nx_left=32 --set time.t_end=0.01"
  "dustywave 3D one-fluid, 4096 particles|dustywave --set setup.dimension=3 --set setup.nx=32 --set time.t_end=0.01 --set dust.k_drag=[1]"
  "dustywave 3D two-fluid, 8192 particles|dustywave --set setup.dimension=3 --set setup.nx=32 --set time.t_end=0.01 --set dust.k_drag=[1] --set dust.method=two-fluid"
  "planet-disc, 4000 particles, individual|planet-disc --set setup.n=4000 --set time.t_end=1.0"
  "warp, 4000 particles, global|warp --set setup.n=4000 --set time.t_end=2.0 --set time.timestepping=global"
)
count() { # binary, args -> instructions
  local bin=$1; shift
  rm -rf "$work/o"
  valgrind --tool=callgrind --callgrind-out-file="$work/cg" "$bin" --quiet run "$@" "${off[@]}" \
    -o "$work/o" 2>&1 | awk '/Collected/ {print $4}'
}
for c in "${cases[@]}"; do
  label=${c%%|*}
  read -r -a args <<<"${c#*|}"
  a=$(count "$old" "${args[@]}")
  b=$(count "$new" "${args[@]}")
  python3 -c "print(f'| $label | {$a:,} | {$b:,} | {$b / $a:.4f} |')"
done
rm -rf "$work"
