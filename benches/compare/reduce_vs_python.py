"""``rmp-cli reduce`` against the Python pipelines a user would write instead,
each timed as a whole process on the same log, in interleaved rounds so that
every round's ratios are measured in the same minute (and beside the load
average of that minute: the machine may be shared).

    python benches/compare/reduce_vs_python.py [--seconds 60] [--rate 500] [--rounds 3] [--rmp-cli target/release/rmp-cli]

The log is the Unitree G1 standing and swaying (``g1_log.py``: JointState and
/tf at ``--rate`` Hz, ``/robot_description``). Per round, in this order:
``rmp-cli reduce`` with its MCAP output, with CSV output, then
``python_pipeline.py`` (the same work) and ``python_minimal.py`` (decode and
``ccrba`` per message). The CoMs of ``python_pipeline.py`` are checked
against the CSV's before anything is printed. Prints a markdown table: best
and median wall time, and each process's time over ``rmp-cli reduce``'s (MCAP
and CSV output), the median over rounds of each round's ratio.
"""

from __future__ import annotations

import argparse
import csv
import os
import pathlib
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import g1_log  # noqa: E402


def wall(cmd: list[str]) -> float:
    """Wall time of one process, which must succeed."""
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def csv_coms(path: pathlib.Path) -> np.ndarray:
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return np.array([[float(r["com_x"]), float(r["com_y"]), float(r["com_z"])] for r in rows])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--rate", type=float, default=500.0)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--rmp-cli", default="target/release/rmp-cli", help="the rmp-cli binary (cargo build --release -p rmp-cli)")
    args = parser.parse_args()
    py = sys.executable
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        log = tmp / "g1.mcap"
        n = g1_log.write_log(log, args.seconds, args.rate)
        out_mcap, out_csv, coms = tmp / "out.mcap", tmp / "out.csv", tmp / "coms.npy"
        runs = {
            "rmp-cli reduce (MCAP output)": [args.rmp_cli, "reduce", str(log), "-o", str(out_mcap), "--quiet"],
            "rmp-cli reduce (CSV output)": [args.rmp_cli, "reduce", str(log), "-o", str(out_csv), "--quiet"],
            "python_pipeline.py (same work)": [py, str(HERE / "python_pipeline.py"), str(log), "--coms", str(coms)],
            "python_minimal.py (decode, ccrba)": [py, str(HERE / "python_minimal.py"), str(log)],
        }
        times: dict[str, list[float]] = {name: [] for name in runs}
        loads = []
        for _ in range(args.rounds):
            loads.append(os.getloadavg()[0])
            for name, cmd in runs.items():
                times[name].append(wall(cmd))
        ours, theirs = csv_coms(out_csv), np.load(coms)
        # the Python pipeline has no sample at the two ends (no central difference there)
        agreement = np.abs(ours[1:-1] - theirs).max()
        assert len(theirs) == len(ours) - 2 and agreement < 1e-9, (len(ours), len(theirs), agreement)
    cli = {"MCAP": times["rmp-cli reduce (MCAP output)"], "CSV": times["rmp-cli reduce (CSV output)"]}
    print(f"log: G1, {args.seconds:g} s at {args.rate:g} Hz, {n} joint states; CoM agreement {agreement:.1e} m; "
          f"1-min load average at each round: {', '.join(f'{x:.2f}' for x in loads)}")
    print()
    print("| process | best [s] | median [s] | samples/s (best) | / rmp-cli MCAP | / rmp-cli CSV |")
    print("| --- | ---: | ---: | ---: | ---: | ---: |")
    for name, ts in times.items():
        # each round's ratio, then the median over rounds
        ratios = [statistics.median(t / c for t, c in zip(ts, cli[k])) for k in ("MCAP", "CSV")]
        print(f"| {name} | {min(ts):.3f} | {statistics.median(ts):.3f} | {n / min(ts):,.0f} | "
              f"{ratios[0]:.1f}x | {ratios[1]:.1f}x |")

if __name__ == "__main__":
    main()
