#!/usr/bin/env bash
# The humanoid graph's loop figures (deploy/humanoid_stand.xml: the Simbody
# Atlas, the humanoid ID model, the balance controller and the floating-base
# optimizer, five processes on DDS), measured on this machine:
#   1. lock-step: sim steps per wall-clock second over 10 s of sim time at
#      500 Hz (dt 2 ms), i.e. the graph's real-time factor x 500;
#   2. real time at 500 Hz and at 1 kHz (and, as part rt400, at 400 Hz,
#      the real-time swap test's rate) for RT_DURATION s each: missed
#      cycles, late commands, sensor-to-command latency, pinned and
#      SCHED_RR (see rt_graph).
# Usage: tests/bench/humanoid_loop_bench.sh [build-dir]   (default: build)
# Environment: PARTS (default "lockstep rt500 rt1000"; also rt400), RT_DURATION (60).
# DDS domains 95-98: clear of the test suite's 17-53.
set -euo pipefail
cd "$(dirname "$0")/../.."
bin=${1:-build}/bin
parts=${PARTS:-lockstep rt500 rt1000}
rt_duration=${RT_DURATION:-60}
tmp=$(mktemp -d /tmp/skinwbc_humanoid_loop.XXXXXX)
trap 'rm -rf "$tmp"' EXIT
deploy=$(pwd)/deploy

# humanoid_stand.xml on the wall clock at period $2 s for $3 s: the sim alone
# at the top of CPU 0 (real-time priority 60, SCHED_RR) with the trajectory below it (50);
# the control path on CPU 1: humanoid ID model 55, balance 54, optimizer 53;
# every consumer newest-wins (sync = latest).
rt_graph() {  # out.xml dt duration
  python3 - "$deploy/humanoid_stand.xml" "$1" "$2" "$3" "$deploy" <<'PY'
import sys, xml.etree.ElementTree as ET
src, dst, dt, dur, deploy = sys.argv[1:6]
tree = ET.parse(src)
g = tree.getroot()
def param(c, name, value):
    for p in c.findall("param"):
        if p.get("name") == name:
            p.set("value", str(value)); return
    ET.SubElement(c, "param", name=name, value=str(value))
def get(c, name):
    for p in c.findall("param"):
        if p.get("name") == name: return p.get("value")
place = {"sim": (60, 0), "trajectory": (50, 0), "humanoid_id": (55, 1), "balance": (54, 1), "wbo": (53, 1)}
for c in g.findall("component"):
    n = c.get("name")
    prio, cpu = place[n]
    param(c, "rt_priority", prio); param(c, "cpus", cpu)
    if n == "sim":
        param(c, "mode", "realtime"); param(c, "duration", dur); param(c, "dt", dt)
    if n in ("trajectory", "balance"):
        param(c, "dt", dt)
    if n == "trajectory":
        param(c, "motion_file", deploy + "/" + get(c, "motion_file"))
    if n in ("humanoid_id", "wbo"):
        param(c, "sync", "latest")
tree.write(dst)
PY
}

summary() { grep -E "^sim '.*steps/s" | tail -1; }

lockstep() {
  echo "== lock-step (deploy/humanoid_stand.xml, 5 processes, 500 Hz, 10 s of sim time) =="
  local out
  out=$("$bin/skinwbc_launch" --graph deploy/humanoid_stand.xml --domain 96)
  summary <<<"$out"
  sed -n '/^skinwbc_launch: final status/,$p' <<<"$out"
}

realtime() {  # dt domain title
  echo "== real time at $3 ($rt_duration s, pinned, SCHED_RR) =="
  rt_graph "$tmp/rt.xml" "$1" "$rt_duration"
  local out
  out=$("$bin/skinwbc_launch" --graph "$tmp/rt.xml" --domain "$2")
  summary <<<"$out"
  grep -E "^sim '.*missed cycles:" <<<"$out" | tail -1 || true
  sed -n '/^skinwbc_launch: final status/,$p' <<<"$out"
}

for p in $parts; do
  case $p in
    lockstep) lockstep ;;
    rt500) realtime 0.002 97 "500 Hz" ;;
    rt1000) realtime 0.001 98 "1 kHz" ;;
    rt400) realtime 0.0025 95 "400 Hz" ;;
    *) echo "humanoid_loop_bench: unknown part '$p' (lockstep rt500 rt1000 rt400)" >&2; exit 2 ;;
  esac
  echo
done
