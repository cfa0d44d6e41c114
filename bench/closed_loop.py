"""Closed-loop run speed and the cost of recording, measured side by side in one run.

Runs the embedded default scenario (`spinal run`, 10 s simulated) with and without its MCAP trace, several times
each, interleaved, and prints simulated seconds per wall second and the recording overhead as ratios: of the wall
clock of the whole process (start-up included, a few ms; noisy on a loaded machine), of the loop thread's CPU time
(the `cpu` line `spinal run` prints; what recording costs the loop, however loaded the machine), and of the whole
process's CPU time (loop, trace writer and all).

On a shared machine `--fifo` runs each `spinal` at SCHED_FIFO priority (root only), ahead of the other jobs, which
comes close to an idle machine for the wall clock; the kernel's real-time throttling (5 % of each second left to
the other jobs) still applies, and weighs more on the recorded run, whose two threads are both real-time.

Usage: python bench/closed_loop.py [--repeat N] [--fifo]   (after `cargo build --release`)
"""

import argparse
import os
import resource
import subprocess
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SPINAL = Path(os.environ.get("SPINAL_BIN", REPO / "target" / "release" / "spinal"))
SIMULATED = 10.0


def children_cpu():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def fifo():
    os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(10))


def timed(args, realtime):
    """Wall time, the loop thread's CPU time (None if not printed) and the process's CPU time, s."""
    cpu0, t0 = children_cpu(), time.perf_counter()
    out = subprocess.run([str(SPINAL), *args], check=True, stdout=subprocess.PIPE, text=True,
                         preexec_fn=fifo if realtime else None).stdout
    wall, cpu = time.perf_counter() - t0, children_cpu() - cpu0
    loop = next((float(l.split()[1]) for l in out.splitlines() if l.startswith("cpu ")), None)
    return wall, loop, cpu


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--fifo", action="store_true", help="run spinal at SCHED_FIFO priority 10 (root)")
    args = ap.parse_args()
    if not SPINAL.is_file():
        raise SystemExit(f"{SPINAL} not found: run `cargo build --release` first")
    with tempfile.TemporaryDirectory() as tmp:
        trace = Path(tmp) / "run.mcap"
        bare, recorded = [], []
        for _ in range(args.repeat):
            bare.append(timed(["run", "--no-trace", "--gait-plot", str(Path(tmp) / "gait.svg")], args.fifo))
            recorded.append(timed(["run", "--out", str(trace), "--gait-plot", str(Path(tmp) / "gait.svg")],
                                  args.fifo))
        size = trace.stat().st_size
    best = lambda runs, i: min(r[i] for r in runs if r[i] is not None) if any(r[i] is not None for r in runs) else None
    b, r = best(bare, 0), best(recorded, 0)
    cpu = os.cpu_count()
    model = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), "?")
    print(f"machine: {model}, {cpu} logical CPUs; load average {os.getloadavg()[0]:.2f}; best of {args.repeat}"
          f"{', SCHED_FIFO' if args.fifo else ''}")
    print(f"without trace: {b:.3f} s wall for {SIMULATED:.0f} s simulated = {SIMULATED / b:.1f}x real time")
    print(f"with trace:    {r:.3f} s wall = {SIMULATED / r:.1f}x real time; trace {size / 1e6:.1f} MB")
    print(f"recording overhead, wall clock:       {100 * (r / b - 1):4.0f} % (ratio {r / b:.3f})")
    lb, lr = best(bare, 1), best(recorded, 1)
    if lb is not None and lr is not None:
        print(f"recording overhead, loop thread CPU:  {100 * (lr / lb - 1):4.0f} % "
              f"({lb:.3f} s -> {lr:.3f} s)")
    pb, pr = best(bare, 2), best(recorded, 2)
    print(f"recording overhead, process CPU:      {100 * (pr / pb - 1):4.0f} % ({pb:.3f} s -> {pr:.3f} s)")


if __name__ == "__main__":
    main()
