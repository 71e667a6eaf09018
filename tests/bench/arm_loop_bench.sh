#!/usr/bin/env bash
# The arm loop's figures, measured on this machine:
#   1. lock-step: sim steps per wall-clock second over 10 s of sim time
#      (deploy/arm_pd.xml: sim, trajectory source and PD optimizer as
#      separate processes on DDS);
#   2. real-time at 1 kHz for 60 s (deploy/arm_pd_realtime.xml): missed
#      cycles, late commands and the sensor-to-command latency the sim
#      measures from each command's source stamp;
#   3. the same two for the 6-process bottle graph (deploy/arm_pd_bottle.xml:
#      the three above plus the skin reader, the F/T reader and the gating
#      classifier, the sim publishing raw skin and F/T every cycle): lock-step
#      as shipped, and real time at 1 kHz for 60 s from a copy of the graph
#      made real-time the way arm_pd_realtime.xml is (see rt_bottle_graph).
# Each run also prints the launcher's final status (per-component cycles,
# misses, compute p99 and latency p99).
# Usage: tests/bench/arm_loop_bench.sh [build-dir]   (default: build)
# Environment: PARTS (default "arm arm_rt bottle bottle_rt"), RT_DURATION
#   (default 60 s, both real-time runs). DDS domains 90-93: clear of the
#   test suite's 17-47.
set -euo pipefail
cd "$(dirname "$0")/../.."
bin=${1:-build}/bin
parts=${PARTS:-arm arm_rt bottle bottle_rt}
rt_duration=${RT_DURATION:-60}
summary() { grep -E "^sim '.*steps/s" | tail -1; }
status() { sed -n '/^skinwbc_launch: final status/,$p'; }
tmp=$(mktemp -d /tmp/skinwbc_arm_loop.XXXXXX)
trap 'rm -rf "$tmp"' EXIT

# deploy/arm_pd_bottle.xml on the wall clock, placed like arm_pd_realtime.xml:
# the sim alone on CPU 0 (SCHED_FIFO 60); trajectory (50) and optimizer (55,
# newest state wins) on CPU 1; the readers (45) and the gating (40, newest
# sample wins) also on CPU 1, below the control path, which does not use
# them in this graph.
rt_bottle_graph() {
  awk -v dur="$rt_duration" '
    function add(name, value) { printf "    <param name=\"%s\" value=\"%s\"/>\n", name, value }
    FNR == NR { if ($0 ~ /<component name="/) { c = $0; sub(/.*<component name="/, "", c); sub(/".*/, "", c) }
                if ($0 ~ /name="sync"/) has_sync[c] = 1; next }
    /<graph / { sub(/name="arm_pd_bottle"/, "name=\"arm_pd_bottle_realtime\"") }
    /name="mode" value="lockstep"/ { sub(/"lockstep"/, "\"realtime\"") }
    /name="sync" value="lockstep"/ { sub(/"lockstep"/, "\"latest\"") }
    /name="duration"/ { sub(/value="[^"]*"/, "value=\"" dur "\"") }
    { print }
    /<component name="/ {
      c = $0; sub(/.*<component name="/, "", c); sub(/".*/, "", c)
      if (c == "sim") { add("rt_priority", 60); add("cpus", 0) }
      else if (c == "wbo") { add("rt_priority", 55); add("cpus", 1) }
      else if (c == "trajectory") { add("rt_priority", 50); add("cpus", 1) }
      else if (c == "gating") { add("rt_priority", 40); add("cpus", 1); if (!has_sync[c]) add("sync", "latest") }
      else { add("rt_priority", 45); add("cpus", 1) }
    }' deploy/arm_pd_bottle.xml deploy/arm_pd_bottle.xml
}

lockstep_run() {  # key graph domain title
  echo "== lock-step ($4) =="
  local out s
  out=$("$bin/skinwbc_launch" --graph "$2" --domain "$3")
  s=$(summary <<<"$out")
  echo "$s"
  status <<<"$out"
  echo
  sed -E 's/.*\(([0-9]+) steps\/s\).*/\1/' <<<"$s" >"$tmp/lock_$1"
}

realtime_run() {  # key graph domain title
  echo "== real-time 1 kHz ($4, $rt_duration s) =="
  local out rt why
  out=$("$bin/skinwbc_launch" --graph "$2" --domain "$3")
  rt=$(summary <<<"$out")
  why=$(grep -E "^sim '.*missed cycles:" <<<"$out" | tail -1)
  echo "$rt"
  echo "$why"
  status <<<"$out"
  echo
  {
    echo "missed=$(sed -E 's/.* ([0-9]+) missed cycles.*/\1/' <<<"$rt")"
    echo "late=$(sed -E 's/.* ([0-9]+) late,.*/\1/' <<<"$rt")"
    echo "p50=$(sed -E 's/.*latency p50 ([0-9.]+) us.*/\1/' <<<"$rt")"
    echo "p99=$(sed -E 's/.*latency p50 [0-9.]+ us, p99 ([0-9.]+) us.*/\1/' <<<"$rt")"
    echo "max=$(sed -E 's/.*latency p50 [0-9.]+ us, p99 [0-9.]+ us, max ([0-9.]+) us.*/\1/' <<<"$rt")"
    echo "why='$(sed -E 's/.*missed cycles: //' <<<"$why")'"
  } >"$tmp/rt_$1"
}

for p in $parts; do
  case $p in
    arm) lockstep_run arm deploy/arm_pd.xml 90 "deploy/arm_pd.xml, 3 processes, 10 s of sim time" ;;
    arm_rt) realtime_run arm deploy/arm_pd_realtime.xml 91 "deploy/arm_pd_realtime.xml, 3 processes" ;;
    bottle) lockstep_run bottle deploy/arm_pd_bottle.xml 92 "deploy/arm_pd_bottle.xml, 6 processes, 10 s of sim time" ;;
    bottle_rt)
      rt_bottle_graph >"$tmp/arm_pd_bottle_realtime.xml"
      realtime_run bottle "$tmp/arm_pd_bottle_realtime.xml" 93 "arm_pd_bottle.xml made real-time, 6 processes" ;;
    *) echo "arm_loop_bench: unknown part '$p' (arm arm_rt bottle bottle_rt)" >&2; exit 2 ;;
  esac
done

echo "== summary"
for g in arm bottle; do
  name=$([ $g = arm ] && echo "3-process arm graph" || echo "6-process bottle graph")
  if [ -f "$tmp/lock_$g" ]; then
    printf '%-24s %-38s %s\n' "$name" "lock-step loop rate (steps/s):" "$(cat "$tmp/lock_$g")"
    name=""
  fi
  if [ -f "$tmp/rt_$g" ]; then
    # shellcheck disable=SC1090
    . "$tmp/rt_$g"
    printf '%-24s %-38s %s of %s\n' "$name" "real-time 1 kHz missed cycles:" "$missed" "$((rt_duration * 1000))"
    printf '%-24s %-38s %s\n' "" "real-time late commands:" "$late"
    printf '%-24s %-38s p50 %s us, p99 %s us, max %s us\n' "" "real-time sensor-to-command latency:" "$p50" "$p99" "$max"
    printf '%-24s %-38s %s\n' "" "missed cycles, why:" "$why"
  fi
done
