#!/bin/sh
# The duals' tail (docs/distributed-mpc.md "The duals' tail"): for every (robots, terrain) of
# the scalability study and every `[mpc] dual_tail_hold` in HOLDS, the share of solves after
# 0.5 s within eps under each residual metric, on the kinematic simulator (aclm plan, 6 s, the
# scenario's 2 ADMM x 1 SQP), stopping on each `[mpc] stopping_metric` in METRICS. The shares
# are deterministic (--clock sim); the critical-path times depend on the machine's load.
#   sh docs/results/dual_tail_hold.sh build/release/aclm > docs/results/dual_tail_hold.txt
set -eu
. "$(dirname "$0")/plan_shares.sh"
ACLM=${1:-build/release/aclm}
HOLDS=${HOLDS:-"0 5 8 20"}
METRICS=${METRICS:-"paper both"}
SCENARIOS=${SCENARIOS:-"two-robots-flat-box three-robots-flat-table four-robots-flat-stretcher two-robots-gap-slope-box three-robots-gap-slope-table four-robots-gap-slope-stretcher"}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
echo "# scenario stopping_metric dual_tail_hold paper_within_pct strict_within_pct strict_median critical_path_median_ms max_tracking_m"
for s in $SCENARIOS; do
  "$ACLM" run --scenario "$s" --print-config > "$tmp/base.toml"
  for metric in $METRICS; do
  for h in $HOLDS; do
    sed -e "s/^dual_tail_hold = .*/dual_tail_hold = $h/" -e "s/^stopping_metric = .*/stopping_metric = \"$metric\"/" \
      "$tmp/base.toml" > "$tmp/$s.toml"
    echo "$s $metric $h $(plan_shares "$ACLM" "$tmp/$s.toml")"
  done
  done
done
