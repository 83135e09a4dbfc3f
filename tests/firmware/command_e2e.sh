#!/bin/sh
# Authenticated commands end to end (docs/reliability.md): `aclm run` (sim HAL) with a team
# key in its scenario; `aclm command` sends a signed stand (accepted), the same request
# signed with another key (refused: the MAC), and a stop with no key at all (accepted).
# Usage: command_e2e.sh ACLM CONFIG_DIR WORK_DIR
set -u
aclm=$1
config=$2
work=$3
rm -rf "$work"
mkdir -p "$work"
fail() {
  echo "FAIL: $*"
  [ -f "$work/run.out" ] && sed 's/^/  run: /' "$work/run.out"
  [ -n "${run_pid:-}" ] && kill "$run_pid" 2>/dev/null
  exit 1
}
"$aclm" command keygen "$work/team.key" || fail "keygen"
"$aclm" command keygen "$work/other.key" || fail "keygen"
url="udpm://239.255.76.69:$((7600 + $$ % 150))?ttl=0"
{
  cat "$config/scenarios/two-robots-flat-box.toml"
  printf '\n[commands]\nkey_file = "%s"\n' "$work/team.key"
} > "$work/scenario.toml"

"$aclm" run --config "$work/scenario.toml" --config-dir "$config" --planner reference --no-auto \
  --no-outputs --duration 600 --lcm-url "$url" > "$work/run.out" 2>&1 &
run_pid=$!
i=0
until grep -q "aclm: scenario" "$work/run.out"; do
  i=$((i + 1))
  [ $i -gt 600 ] && fail "the run did not start within 60 s"
  kill -0 "$run_pid" 2>/dev/null || fail "the run ended early"
  sleep 0.1
done

common="--config $work/scenario.toml --config-dir $config --lcm-url $url --sender e2e --seq-file $work/e2e.seq --wait 10"
# shellcheck disable=SC2086
"$aclm" command stand $common > "$work/stand.out" 2>&1 || fail "signed stand: $(cat "$work/stand.out")"
grep -q "accepted" "$work/stand.out" || fail "signed stand not accepted: $(cat "$work/stand.out")"
# shellcheck disable=SC2086
if "$aclm" command stand $common --key "$work/other.key" > "$work/wrong.out" 2>&1; then
  fail "a stand signed with another key was accepted: $(cat "$work/wrong.out")"
fi
grep -q "MAC does not verify" "$work/wrong.out" || fail "wrong key: $(cat "$work/wrong.out")"
"$aclm" command stop --lcm-url "$url" --wait 10 > "$work/stop.out" 2>&1 || fail "unsigned stop: $(cat "$work/stop.out")"
grep -q "accepted" "$work/stop.out" || fail "stop not accepted: $(cat "$work/stop.out")"
i=0
until grep -q "operator stop" "$work/run.out"; do
  i=$((i + 1))
  [ $i -gt 300 ] && fail "the run did not act on the stop within 30 s"
  sleep 0.1
done
kill "$run_pid"
wait "$run_pid"
echo "PASS: signed stand accepted, wrong key refused, keyless stop accepted and acted on"
cat "$work/stand.out" "$work/wrong.out" "$work/stop.out"
