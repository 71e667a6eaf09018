#!/usr/bin/env bash
# The arm loop's figures, measured on this machine:
#   1. lock-step: sim steps per wall-clock second over 10 s of sim time
#      (deploy/arm_pd.xml: sim, trajectory source and PD optimizer as
#      separate processes on DDS);
#   2. real-time at 1 kHz for 60 s (deploy/arm_pd_realtime.xml): missed
#      cycles, late commands and the sensor-to-command latency the sim
#      measures from each command's source stamp.
# Usage: tests/bench/arm_loop_bench.sh [build-dir]   (default: build)
set -euo pipefail
cd "$(dirname "$0")/../.."
bin=${1:-build}/bin
summary() { grep -E "^sim '.*steps/s" | tail -1; }

echo "== lock-step (deploy/arm_pd.xml, 10 s of sim time) =="
lock=$("$bin/skinwbc_launch" --graph deploy/arm_pd.xml --domain 120 | summary)
echo "$lock"
echo
echo "== real-time 1 kHz (deploy/arm_pd_realtime.xml, 60 s) =="
rt_out=$("$bin/skinwbc_launch" --graph deploy/arm_pd_realtime.xml --domain 121)
rt=$(summary <<<"$rt_out")
why=$(grep -E "^sim '.*missed cycles:" <<<"$rt_out" | tail -1)
echo "$rt"
echo "$why"
echo
rate=$(sed -E 's/.*\(([0-9]+) steps\/s\).*/\1/' <<<"$lock")
missed=$(sed -E 's/.* ([0-9]+) missed cycles.*/\1/' <<<"$rt")
late=$(sed -E 's/.* ([0-9]+) late,.*/\1/' <<<"$rt")
p50=$(sed -E 's/.*latency p50 ([0-9.]+) us.*/\1/' <<<"$rt")
p99=$(sed -E 's/.*p99 ([0-9.]+) us.*/\1/' <<<"$rt")
max=$(sed -E 's/.*max ([0-9.]+) us.*/\1/' <<<"$rt")
printf '%-44s %s\n' "lock-step loop rate (steps/s):" "$rate"
printf '%-44s %s of 60000\n' "real-time 1 kHz missed cycles:" "$missed"
printf '%-44s %s\n' "real-time late commands:" "$late"
printf '%-44s p50 %s us, p99 %s us, max %s us\n' "real-time sensor-to-command latency:" "$p50" "$p99" "$max"
printf '%-44s %s\n' "real-time tick wake-up lateness:" "$(sed -E 's/.*lateness //' <<<"$why")"
