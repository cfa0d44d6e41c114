"""The Zenoh deployment's speed beside the transport's own floor, measured side by side in one run.

Lock-step: `spinal launch` of the default scenario (plant, vestibular, cpg, reflex and recorder as five
processes on loopback, 10 s simulated = 10000 periods); the plant logs its cycles per second. Beside it, the
`ping_pong` example: two zenoh sessions on loopback with the nodes' publishers and a put/subscribe round trip of a
sensor-message payload. A lock-step period has four messages on its critical path (sensors, attitude, cpg
output, commands), two round trips' worth, so the loop can reach at most about half the ping-pong rate. The two
are run in turns, `--repeat` times, best of each.

Real time: `spinal launch --mode realtime` of the same scenario; the plant reports its deadline misses and the
sensor-to-command latency (publishing a period's sensors to receiving that period's commands), p50 and p99.

Usage: python3 bench/zenoh_loop.py [--repeat N]
(after `cargo build --release -p spinal` and `cargo build --release -p spinal-zenoh --example ping_pong`)
"""

import argparse
import os
import re
import subprocess
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
TARGET = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target")) / "release"
SPINAL = TARGET / "spinal"
PING_PONG = TARGET / "examples" / "ping_pong"


def ping_pong(port):
    out = subprocess.run([str(PING_PONG), "--port", str(port)], check=True, capture_output=True, text=True).stdout
    line = next(l for l in out.splitlines() if l.startswith("ping-pong:"))
    return float(re.search(r"([\d.]+) round trips/s", line).group(1)), line


def launch(tmp, port, *extra):
    """The plant's log lines of one `spinal launch` of the default scenario."""
    run = subprocess.run(
        [str(SPINAL), "launch", "--port", str(port), "--out", str(Path(tmp) / "launch.mcap"), *extra],
        check=True, capture_output=True, text=True)
    return [l for l in run.stderr.splitlines() if l.startswith("[plant] plant: ")]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    for exe in (SPINAL, PING_PONG):
        if not exe.is_file():
            raise SystemExit(f"{exe} not found: build first (see the usage line of {__file__})")
    model = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), "?")
    print(f"machine: {model}, {os.cpu_count()} logical CPUs, load average {os.getloadavg()[0]:.1f}; "
          f"best of {args.repeat}")
    trips, cycles = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(args.repeat):
            rate, line = ping_pong(7460)
            trips.append(rate)
            print(line)
            wall = next(l for l in launch(tmp, 7470) if "cycles/s" in l)
            cycles.append(float(re.search(r"\(([\d.]+) cycles/s\)", wall).group(1)))
            print(f"lock-step: {wall}")
        realtime = launch(tmp, 7480, "--mode", "realtime")
    rt = next(l for l in realtime if "deadline misses" in l)
    t, c = max(trips), max(cycles)
    print(f"ping-pong {t:.0f} round trips/s; lock-step loop {c:.0f} cycles/s = {c / t:.2f} of the ping-pong "
          f"(two round trips a period would be 0.50)")
    print(rt.removeprefix("[plant] plant: "))


if __name__ == "__main__":
    main()
