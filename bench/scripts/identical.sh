#!/usr/bin/env bash
# Runs the same small scenes with two phasma binaries and compares their outputs: every dataset
# and attribute of every snapshot's particles (/PartType0), sinks (/PartType3) and header (h5diff,
# exact: no tolerance), and every .ev file (byte for byte). Used to show that a refactoring leaves
# results bit for bit the same.
#
#   bench/scripts/identical.sh OLD_BINARY NEW_BINARY [WORK_DIR]
#
# Needs h5diff (Debian: hdf5-tools). Prints one line per scene and exits non-zero on a difference.
set -uo pipefail
old=$1
new=$2
work=${3:-$(mktemp -d)}
mkdir -p "$work"
common=(--threads 2 --set output.render_every=0 --set output.movie=false)
# name | scene and overrides (small resolutions, a few snapshots each)
cases=(
  "sod-1d|sod --set time.t_end=0.1 --set output.dump_every=0.05"
  "sod-3d|sod --set setup.dimension=3 --set setup.nx_left=24 --set time.t_end=0.05 --set output.dump_every=0.025"
  "sedov|sedov --set setup.nx=16 --set time.t_end=0.02 --set output.dump_every=0.01"
  "sedov-individual|sedov --set setup.nx=16 --set time.t_end=0.06 --set output.dump_every=0.03 --set time.timestepping=individual"
  "kelvin-helmholtz|kelvin-helmholtz --set setup.n=32 --set time.t_end=0.2 --set output.dump_every=0.1"
  "dustywave-one-fluid|dustywave --set time.t_end=0.1 --set output.dump_every=0.05"
  "dustywave-two-fluid|dustywave --set dust.method=two-fluid --set time.t_end=0.1 --set output.dump_every=0.05"
  "dustywave-3d-two-fluid|dustywave --set setup.dimension=3 --set setup.nx=32 --set dust.method=two-fluid --set time.t_end=0.03 --set output.dump_every=0.015"
  "dustybox-one-fluid|dustybox --set time.t_end=0.1 --set output.dump_every=0.05"
  "dustybox-two-fluid|dustybox --set dust.method=two-fluid --set time.t_end=0.1 --set output.dump_every=0.05"
  "dustyshock|dustyshock --set time.t_end=0.05 --set output.dump_every=0.025"
  "planet-disc|planet-disc --set setup.n=4000 --set time.t_end=4.0 --set output.dump_every=2.0"
  "planet-disc-global|planet-disc --set setup.n=4000 --set time.t_end=0.5 --set output.dump_every=0.25 --set time.timestepping=global"
  "dusty-disc|dusty-disc --set setup.n=4000 --set time.t_end=0.3 --set output.dump_every=0.15"
  "warp|warp --set setup.n=4000 --set time.t_end=20.0 --set output.dump_every=10.0"
  "disc-accreting|disc --set setup.n=4000 --set time.t_end=4.0 --set output.dump_every=2.0"
  "planet-disc-fixed-star|planet-disc --set setup.n=4000 --set setup.star_sink=false --set time.t_end=4.0 --set output.dump_every=2.0"
  "planet-disc-fixed-star-global|planet-disc --set setup.n=4000 --set setup.star_sink=false --set time.t_end=0.5 --set output.dump_every=0.25 --set time.timestepping=global"
  "disc-global|disc --set setup.n=4000 --set time.t_end=1.0 --set output.dump_every=0.5 --set time.timestepping=global"
)
status=0
for c in "${cases[@]}"; do
  name=${c%%|*}
  read -r -a args <<<"${c#*|}"
  for side in old new; do
    bin=$old; [ "$side" = new ] && bin=$new
    rm -rf "$work/$side/$name"
    "$bin" --quiet run "${args[@]}" "${common[@]}" -o "$work/$side/$name" >"$work/$name.$side.log" 2>&1 \
      || { echo "$name: $side run failed (see $work/$name.$side.log)"; status=1; continue 2; }
  done
  diffs=0; files=0
  for f in "$work/old/$name"/*.h5; do
    files=$((files + 1))
    g="$work/new/$name/$(basename "$f")"
    # The particles, the sinks and the header (the groups of the state; /Phasma holds the run's
    # bookkeeping, whose layout may change between versions).
    for obj in /Header /PartType0 /PartType3; do
      h5ls "$f$obj" >/dev/null 2>&1 || continue
      h5diff -q "$f" "$g" "$obj" "$obj" >/dev/null 2>&1 \
        || { echo "  $name: $(basename "$f") $obj differs"; diffs=$((diffs + 1)); }
    done
  done
  for f in "$work/old/$name"/*.ev; do
    files=$((files + 1))
    cmp -s "$f" "$work/new/$name/$(basename "$f")" || { echo "  $name: $(basename "$f") differs"; diffs=$((diffs + 1)); }
  done
  if [ $diffs -eq 0 ]; then echo "$name: identical ($files files)"; else echo "$name: $diffs of $files files differ"; status=1; fi
done
exit $status
