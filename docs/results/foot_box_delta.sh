#!/bin/sh
# The foot box's delta on perceptive ground (docs/distributed-mpc.md "The foot box on
# perceptive ground"): for every perceptive scenario and every `[barrier.foot_box] delta` in
# DELTAS, the share of solves after 0.5 s within eps under each residual metric, on the
# kinematic simulator (aclm plan, 6 s, the scenario's own settings otherwise). The shares are
# deterministic (--clock sim); the critical-path times depend on the machine's load.
#   sh docs/results/foot_box_delta.sh build/release/aclm > docs/results/foot_box_delta.txt
set -eu
. "$(dirname "$0")/plan_shares.sh"
ACLM=${1:-build/release/aclm}
DELTAS=${DELTAS:-"0.001 0.1"}
SCENARIOS=${SCENARIOS:-"two-robots-gap-slope-box three-robots-gap-slope-table four-robots-gap-slope-stretcher two-robots-gap-box two-robots-slope-box four-robots-steps-stretcher two-robots-annular-circle-box"}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
echo "# scenario foot_box_delta paper_within_pct strict_within_pct strict_median critical_path_median_ms max_tracking_m"
for s in $SCENARIOS; do
  "$ACLM" run --scenario "$s" --print-config > "$tmp/base.toml"
  for d in $DELTAS; do
    sed -e "/^\[barrier.foot_box\]/,/^$/s/^delta = .*/delta = $d/" "$tmp/base.toml" > "$tmp/$s.toml"
    echo "$s $d $(plan_shares "$ACLM" "$tmp/$s.toml")"
  done
done
