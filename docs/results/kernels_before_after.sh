#!/bin/sh
# Before/after check of a kernel change (docs/planning.md "Kernels"): builds
# kernels_before_after.cc against the planning headers of two git revisions and compares the
# standard subproblems' iterates after 5 SQP iterations (robot, payload R = 2 and R = 4).
# usage: [MARCH=x86-64-v2] docs/results/kernels_before_after.sh <before-rev> <after-rev>   (from the repo root)
set -e
before=$1; after=$2; out=$(mktemp -d); march=${MARCH:-x86-64-v3}  # MARCH=x86-64-v2 for the portable build
for rev in "$before" "$after"; do
  mkdir -p "$out/$rev" && git archive "$rev" planning hal/base | tar -x -C "$out/$rev"
  src="$out/$rev"
  g++ -std=c++20 -O3 -DNDEBUG -march="$march" -I"$src/planning/include" -I"$src/hal/base/include" \
      -isystem /usr/include/eigen3 docs/results/kernels_before_after.cc \
      "$src"/planning/src/gait.cc "$src"/planning/src/reference.cc "$src"/planning/src/robot_model.cc \
      "$src"/planning/src/robot_ocp.cc "$src"/planning/src/terrain.cc \
      "$src"/hal/base/src/periodic_timer.cc "$src"/hal/base/src/check.cc -o "$out/$rev/dump"
  "$out/$rev/dump" "$out/$rev.txt"
done
python3 - "$out/$before.txt" "$out/$after.txt" <<'PY'
import collections, sys
def load(p):
    d = collections.defaultdict(list)
    for line in open(p):
        t, k, v = line.split()
        d[(t, k)].append(float(v))
    return d
a, b = load(sys.argv[1]), load(sys.argv[2])
for key in a:
    diff = max(abs(p - q) for p, q in zip(a[key], b[key]))
    scale = max(abs(p) for p in a[key])
    print(f"{key[0]:9s} {key[1]}: {len(a[key])} values, max |diff| {diff:.3e}, relative {diff / scale:.3e}")
PY
