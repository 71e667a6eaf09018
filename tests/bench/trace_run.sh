#!/bin/bash
# Runs a command under ftrace and lists what held each real-time thread off
# its CPU (tests/bench/trace_waits.py; docs/PERFORMANCE.md, "What holds a
# loop off its CPU"). As root.
#
#   tests/bench/trace_run.sh [--keep FILE] [--over-us N] -- COMMAND [ARGS...]
#
# e.g. tests/bench/trace_run.sh -- build/bin/swap_test --gtest_filter='*BalancePolePlacementToLqrInRealTime'
#
# The trace is written to FILE (default: a temporary file, removed after),
# the command's own output goes to stderr, the listing to stdout. The
# tracer's events and buffer size are put back as they were, also when the
# command fails or is interrupted.
set -euo pipefail

keep="" over_us=300
while [[ $# -gt 0 ]]; do
  case "$1" in
    --keep) keep="${2:?--keep needs a file}"; shift 2 ;;
    --over-us) over_us="${2:?--over-us needs a number}"; shift 2 ;;
    --) shift; break ;;
    *) echo "trace_run.sh: unknown option '$1' (expected --keep FILE, --over-us N, then -- COMMAND)" >&2; exit 2 ;;
  esac
done
if [[ $# -eq 0 ]]; then
  echo "trace_run.sh: no command given (usage: trace_run.sh [--keep FILE] [--over-us N] -- COMMAND [ARGS...])" >&2
  exit 2
fi
if [[ $(id -u) -ne 0 ]]; then
  echo "trace_run.sh: ftrace needs root" >&2
  exit 2
fi

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
tracing=/sys/kernel/tracing
if [[ ! -e $tracing/trace ]]; then
  mount -t tracefs nodev "$tracing" || { echo "trace_run.sh: cannot mount tracefs on $tracing" >&2; exit 2; }
fi

saved_events="$(cat "$tracing/set_event")"
saved_kb="$(cat "$tracing/buffer_size_kb" | sed 's/ .*//')"
saved_on="$(cat "$tracing/tracing_on")"
out="${keep:-$(mktemp /tmp/trace_run.XXXXXX)}"
restore() {
  echo 0 > "$tracing/tracing_on"
  echo > "$tracing/set_event"
  while IFS= read -r e; do [[ -n $e ]] && echo "$e" >> "$tracing/set_event"; done <<< "$saved_events"
  echo > "$tracing/trace"
  echo "$saved_kb" > "$tracing/buffer_size_kb"
  echo "$saved_on" > "$tracing/tracing_on"
  [[ -z $keep ]] && rm -f "$out"
  return 0
}
trap restore EXIT

echo 0 > "$tracing/tracing_on"
echo > "$tracing/trace"
echo 300000 > "$tracing/buffer_size_kb"  # KiB per CPU: a 22 s humanoid swap_test pass lost no event in it
echo > "$tracing/set_event"
for e in sched:sched_switch sched:sched_wakeup sched:sched_process_exec \
         workqueue:workqueue_execute_start workqueue:workqueue_execute_end; do
  echo "$e" >> "$tracing/set_event"
done
echo 1 > "$tracing/tracing_on"
rc=0
"$@" >&2 || rc=$?
echo 0 > "$tracing/tracing_on"
cat "$tracing/trace" > "$out"
for stats in "$tracing"/per_cpu/cpu*/stats; do
  lost=$(awk '/^overrun:/ {print $2}' "$stats")
  [[ ${lost:-0} -gt 0 ]] && echo "trace_run.sh: $(basename "$(dirname "$stats")") lost $lost events (buffer full); the listing misses them" >&2
done
python3 "$here/trace_waits.py" "$out" --over-us "$over_us"
[[ -n $keep ]] && echo "trace kept in $out" >&2
exit "$rc"
