"""Summarise py-spy raw samples of the graph's processes (benchmarks/profile_graph.sh).

    python benchmarks/profile_table.py OUT_DIR RUN_LOG

Each ``OUT_DIR/<executable>.txt`` holds py-spy's raw output (one ``stack count``
line per distinct stack, 100 samples per second, idle threads left out) for 10 s
of wall time. The ticks in that window are 10 s x the run's real-time factor /
0.05 s (the runner's stop line gives the factor). A sample counts as

* publish: a ``Publisher.publish`` frame (message conversion, CDR
  serialisation and the DDS write);
* our code: a frame of this project's packages below the entry chain
  (``<module>``, ``main``, ``run_node(s)``, the runner's spin loop);
* executor and rclpy: the rest (waiting for and taking messages, deserialising,
  dispatching; the events executor's C++ shows as its ``spin_once`` frame).
"""
from __future__ import annotations

import re
import sys
from collections import Counter
from pathlib import Path

RATE = 100.0           # py-spy samples per second
WINDOW = 10.0          # s of wall time sampled
PERIOD = 0.05          # s of simulated time per tick
_FRAME = re.compile(r"^(?P<function>[^ ]+) \((?P<file>[^:)]+)")
_ENTRY = {"<module>", "main", "run_node", "run_nodes", "run", "_watch", "Watcher.spin", "_wait_for"}


def classify(path: Path) -> tuple[int, Counter]:
    counts: Counter = Counter()
    total = 0
    for line in path.read_text().splitlines():
        stack, _, n = line.rpartition(" ")
        if not stack:
            continue
        total += int(n)
        frames = [m.groupdict() for f in stack.split(";") if (m := _FRAME.match(f))]
        if any(f["function"] == "Publisher.publish" for f in frames):
            counts["publish"] += int(n)
        elif any("usm_" in f["file"] and f["function"] not in _ENTRY for f in frames):
            counts["ours"] += int(n)
        else:
            counts["executor"] += int(n)
    return total, counts


def main(argv: list[str]) -> int:
    out, log = Path(argv[1]), Path(argv[2]).read_text()
    stop = re.search(r"duration ([0-9.]+) s reached \(wall ([0-9.]+) s\)", log)
    if stop is None:
        print("profile_table: the run did not reach its duration", file=sys.stderr)
        return 1
    released = re.search(r"simulator released \(wall ([0-9.]+) s\)", log)
    rtf = float(stop.group(1)) / (float(stop.group(2)) - float(released.group(1)))
    ticks = WINDOW * rtf / PERIOD
    print(f"real-time factor while sampled {rtf:.2f}; {ticks:.0f} ticks in the {WINDOW:g} s window")
    print("| process | CPU per tick [ms] | executor and rclpy | publish | our code |")
    print("|---|---|---|---|---|")
    overall = 0.0
    for path in sorted(out.glob("usm_*.txt")):
        total, c = classify(path)
        if not total:
            continue
        ms = 1e3 * total / RATE / ticks
        overall += ms
        print(f"| {path.stem} | {ms:.2f} | {100 * c['executor'] / total:.0f} % | "
              f"{100 * c['publish'] / total:.0f} % | {100 * c['ours'] / total:.0f} % |")
    print(f"| all | {overall:.2f} | | | |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
