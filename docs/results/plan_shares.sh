# Sourced by the kinematic share scripts (dual_tail_hold.sh, foot_box_delta.sh):
# plan_shares ACLM CONFIG runs `aclm plan --config CONFIG --duration 6` and prints
# "paper_within_pct strict_within_pct strict_median critical_path_median_ms max_tracking_m"
# from its summary ("-" for what it did not print).
plan_shares() {
  out=$("$1" plan --config "$2" --duration 6 2>&1)
  shares=$(echo "$out" | sed -n 's/.*paper dt\*sum|s| \([0-9.]*\) %, sqrt(dt\*sum|s|^2) \([0-9.]*\) % (median \([0-9.e+-]*\)).*/\1 \2 \3/p')
  crit=$(echo "$out" | sed -n 's/.*critical path: median \([0-9.]*\) ms.*/\1/p')
  track=$(echo "$out" | sed -n 's/.*max payload tracking error \([0-9.]*\) m.*/\1/p')
  echo "${shares:-- - -} ${crit:--} ${track:--}"
}
