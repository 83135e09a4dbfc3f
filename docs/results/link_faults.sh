#!/bin/sh
# The default scenario (two-robots-flat-box, 25 s, the estimator in the loop, sensor noise on)
# with the ADMM iterates over the LCM wire format and the simulated network
# (docs/deployment.md "ADMM between computers"): goal error and payload tracking for every
# loss rate × delay range × seed, against the one-process run of the same seed.
#   sh docs/results/link_faults.sh build/release/aclm > docs/results/link_faults.txt
set -eu
ACLM=${1:-build/release/aclm}
SEEDS=${SEEDS:-"1 2"}
LOSSES=${LOSSES:-"0 0.01 0.05 0.2"}
DELAYS=${DELAYS:-"0 0:2 0:5"}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
row() {  # label, then aclm run options
  label=$1
  shift
  "$ACLM" run --clock sim --noise 1 --no-telemetry --log "$tmp/run.csv" "$@" > "$tmp/out.txt" 2>&1 || true
  goal=$(sed -n 's/.*goal error \([0-9.]*\) m, \([0-9.]*\) deg.*/\1 \2/p' "$tmp/out.txt")
  track=$(sed -n 's/.*payload tracking vs plan: max \([0-9.]*\) m, \([0-9.]*\) deg.*/\1 \2/p' "$tmp/out.txt")
  faults=$(grep -c -e '-> fault' -e 'teammate fault' "$tmp/out.txt" || true)
  holds=$(grep -c -e 'carry -> ready (link' "$tmp/out.txt" || true)
  carried=$(grep -c -e 'ready -> carry' "$tmp/out.txt" || true)
  missed=$(sed -n 's/.*: \([0-9]*\) couplings and \([0-9]*\) iterates replaced.*up to \([0-9.]*\) ms.*/\1 \2 \3/p' "$tmp/out.txt")
  [ -n "$missed" ] || missed="- - -"
  echo "$label ${goal:-- -} ${track:-- -} $faults $carried $holds $missed"
}
echo "# seed transport loss delay_ms goal_m goal_deg track_max_m track_max_deg faults carry_entries holds couplings_missed iterates_missed net_ms_max"
for seed in $SEEDS; do
  row "$seed in_process - -" --seed "$seed"
  for loss in $LOSSES; do
    for delay in $DELAYS; do
      row "$seed lcm $loss $delay" --seed "$seed" --link lcm --link-loss "$loss" --link-delay-ms "$delay"
    done
  done
done
