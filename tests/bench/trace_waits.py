#!/usr/bin/env python3
"""Who held a real-time thread off its CPU: read an ftrace text trace and
list every wake-up of a real-time thread that found a lower-priority task
on its CPU, with how long it waited for that task to leave.

On a PREEMPT_NONE kernel (this VM: dmesg says "Dynamic Preempt: none") a
task in kernel mode keeps its CPU until it blocks, returns to user space
or reaches a cond_resched(), whatever woke meanwhile. A wait here is that
time: the kernel work of a normal-priority task (ours or the machine's),
or a kernel worker's work item. The hypervisor's own stalls do not show:
the guest's trace has no events while its vCPU does not run.

Record the trace with tests/bench/trace_run.sh, which enables the events
this reads (sched_switch, sched_wakeup, sched_process_exec and the
workqueue's execute_start/end), runs a command, and calls this on the
result; or read a trace kept with its --keep:

    tests/bench/trace_waits.py TRACE [--over-us 300]

docs/PERFORMANCE.md, "What holds a loop off its CPU", has what it found.
"""

import argparse
import collections
import re
import sys

LINE = re.compile(r"^\s*(.+?)-(\d+)\s+\[(\d+)\]\s+\S+\s+([\d.]+): (\w+): (.*)$")
WAKEUP = re.compile(r"comm=(.+?) pid=(\d+) prio=(\d+) target_cpu=(\d+)")
SWITCH = re.compile(r"prev_comm=(.+?) prev_pid=(\d+) prev_prio=(\d+) prev_state=(\S+) ==> "
                    r"next_comm=(.+?) next_pid=(\d+) next_prio=(\d+)")
# ftrace's prio: 0-98 real-time (99 - the SCHED_FIFO/RR priority), 100-139 normal.
REALTIME = 99


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("trace", help="ftrace text output (cat /sys/kernel/tracing/trace)")
    ap.add_argument("--over-us", type=float, default=300.0, help="list the waits and work items longer than this")
    args = ap.parse_args()

    current = {}   # cpu -> (task "comm-pid", prio)
    pending = {}   # cpu -> the first waiting wake-up: (ts, comm, pid, prio, holder)
    work = {}      # cpu -> (ts, function) of the work item running there
    waits = collections.defaultdict(list)  # holder -> [us]
    with open(args.trace, errors="replace") as f:
        for line in f:
            m = LINE.match(line)
            if not m:
                continue
            comm, _pid, cpu, ts, event, rest = m.groups()
            cpu, ts = int(cpu), float(ts)
            if event == "sched_process_exec":
                print("%.6f cpu%d exec %s" % (ts, cpu, rest.split()[0].removeprefix("filename=")))
            elif event == "workqueue_execute_start":
                work[cpu] = (ts, rest.rsplit("function ", 1)[-1])
            elif event == "workqueue_execute_end":
                began = work.pop(cpu, None)
                if began and (ts - began[0]) * 1e6 > args.over_us:
                    print("%.6f cpu%d work item %s ran %.0f us in %s" % (began[0], cpu, began[1],
                                                                         (ts - began[0]) * 1e6, comm))
            elif event == "sched_wakeup":
                w = WAKEUP.search(rest)
                if not w:
                    continue
                prio, target = int(w.group(3)), int(w.group(4))
                holder = current.get(target)
                if prio < REALTIME and holder and holder[1] > prio and target not in pending:
                    pending[target] = (ts, w.group(1), int(w.group(2)), prio, holder)
            elif event == "sched_switch":
                s = SWITCH.search(rest)
                if not s:
                    continue
                current[cpu] = ("%s-%s" % (s.group(5), s.group(6)), int(s.group(7)))
                woke = pending.pop(cpu, None)
                if woke:
                    us = (ts - woke[0]) * 1e6
                    waits[woke[4][0]].append(us)
                    if us > args.over_us:
                        print("%.6f cpu%d %s-%d (RT %d) waited %.0f us behind %s (prio %d)" %
                              (woke[0], cpu, woke[1], woke[2], REALTIME - woke[3], us, woke[4][0], woke[4][1]))
    print("--- waits per holder, longest first: count, median, longest (us)")
    for holder, us in sorted(waits.items(), key=lambda kv: -max(kv[1]))[:25]:
        us.sort()
        print("%-32s %6d %6.0f %6.0f" % (holder, len(us), us[len(us) // 2], us[-1]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
