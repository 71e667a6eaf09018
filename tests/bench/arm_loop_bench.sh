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
#      made real-time the way arm_pd_realtime.xml is (see rt_bottle_graph);
#   4. (part calandra_rt, not in the default PARTS) the full nine-process
#      graph of Table II (deploy/arm_calandra.xml: sim with the bottle,
#      trajectory, both readers, gating, GP expert, ID model, optimizer in
#      pd_id_cm) in real time at 1 kHz, pinned and SCHED_RR (see
#      rt_calandra_graph). Its contact model is trained first by
#      `skinwbc_experiment calandra --tables 2 --reps 1` (about 2 min), whose
#      PD+ID+CM graph is then made real-time.
# Each run also prints the launcher's final status (per-component cycles,
# misses, compute p99 and latency p99).
# Usage: tests/bench/arm_loop_bench.sh [build-dir]   (default: build)
# Environment: PARTS (default "arm arm_rt bottle bottle_rt"; add calandra_rt), RT_DURATION
#   (default 60 s, every real-time run). DDS domains 90-95: clear of the
#   test suite's 17-49.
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
# the sim alone on CPU 0 (real-time priority 60, SCHED_RR); trajectory (50) and optimizer (55,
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

# Table II's PD+ID+CM graph (written by the experiment) on the wall clock:
# every component `sync=latest`; the experiment's own in-process readers
# (of control_terms, ft, experts) taken out of the matching counts. Placed
# with the sim, which must tick on time, alone at the top of CPU 0 (60) and
# the sensor side below it there (skin and F/T readers 45, gating 44); the
# control path on CPU 1: optimizer 55, ID model 54, expert 53, trajectory 50.
rt_calandra_graph() {  # in.xml out.xml
  python3 - "$1" "$2" "$rt_duration" <<'PY'
import sys, xml.etree.ElementTree as ET
src, dst, dur = sys.argv[1:4]
tree = ET.parse(src)
g = tree.getroot()
g.set("name", "arm_calandra_realtime")
place = {"sim": (60, 0), "skin_reader": (45, 0), "ft_reader": (45, 0), "gating": (44, 0),
         "wbo": (55, 1), "id_model": (54, 1), "trajectory": (50, 1)}
def param(c, name, value):
    for p in c.findall("param"):
        if p.get("name") == name:
            p.set("value", str(value)); return
    ET.SubElement(c, "param", name=name, value=str(value))
def get(c, name):
    for p in c.findall("param"):
        if p.get("name") == name: return p.get("value")
    return None
for c in g.findall("component"):
    n = c.get("name")
    prio, cpu = place.get(n, (53, 1))  # experts
    param(c, "rt_priority", prio); param(c, "cpus", cpu)
    if n == "sim":
        param(c, "mode", "realtime"); param(c, "duration", dur)
    elif n != "trajectory" and n != "skin_reader" and n != "ft_reader":
        param(c, "sync", "latest")
    if n == "wbo": param(c, "expect_terms_readers", 0)
    if n in ("gating", "ft_reader"): param(c, "expect_readers", int(get(c, "expect_readers")) - 1)
tree.write(dst)
PY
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
    calandra_rt)
      echo "== training the bottle's contact model (skinwbc_experiment calandra --tables 2 --reps 1) =="
      "$bin/skinwbc_experiment" calandra --tables 2 --reps 1 --domain 94 --out "$tmp/calandra" \
        | grep -E "GP on|Table|PD\+ID" || true
      rt_calandra_graph "$tmp/calandra/graphs/table2_pd_id_cm_rep01.xml" "$tmp/arm_calandra_realtime.xml"
      realtime_run calandra "$tmp/arm_calandra_realtime.xml" 95 "Table II's PD+ID+CM graph made real-time, 9 processes" ;;
    *) echo "arm_loop_bench: unknown part '$p' (arm arm_rt bottle bottle_rt calandra_rt)" >&2; exit 2 ;;
  esac
done

echo "== summary"
for g in arm bottle calandra; do
  case $g in
    arm) name="3-process arm graph" ;;
    bottle) name="6-process bottle graph" ;;
    calandra) name="9-process Table II graph" ;;
  esac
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
