#!/bin/sh
# Alternating before/after timing on a shared, noisy machine (docs/planning.md "Run 5"):
# runs `aclm bench sqp --repeats 300` of every binary given, in turn, ROUNDS times (default 6),
# then prints, per row, the median over the rounds of each binary's median [µs], with the
# load average at the start and the end.
# usage: [ROUNDS=6] [ROWS='regex'] docs/results/bench_alternating.sh NAME=BINARY ...
set -e
rounds=${ROUNDS:-6}; rows=${ROWS:-'^payload_r[2348]_(sqp_iteration|linearization|riccati|line_search)$|^robot_linearization$'}
out=$(mktemp -d)
echo "load at start: $(cut -d' ' -f1-3 /proc/loadavg)"
r=1
while [ "$r" -le "$rounds" ]; do
  for nb in "$@"; do
    name=${nb%%=*}; bin=${nb#*=}
    "$bin" bench sqp --repeats 300 --json "$out/$name.$r.json" > /dev/null
  done
  r=$((r + 1))
done
echo "load at end: $(cut -d' ' -f1-3 /proc/loadavg)"
python3 - "$out" "$rows" "$@" <<'PY'
import json, re, statistics, sys
out, rows, names = sys.argv[1], re.compile(sys.argv[2]), [a.split("=", 1)[0] for a in sys.argv[3:]]
import glob
med = {}
order = []
for n in names:
    for f in sorted(glob.glob(f"{out}/{n}.*.json")):
        for r in json.load(open(f))["results"]:
            if not rows.search(r["name"]):
                continue
            if r["name"] not in order:
                order.append(r["name"])
            med.setdefault((r["name"], n), []).append(r["median"])
            if r.get("allocations", 0) != 0:
                print(f"ALLOCATIONS {r['name']} {n}: {r['allocations']}")
print("| row | " + " | ".join(names) + " |")
print("| --- |" + " --- |" * len(names))
for row in order:
    print(f"| `{row}` | " + " | ".join(f"{statistics.median(med[(row, n)]):.0f}" for n in names) + " |")
PY
