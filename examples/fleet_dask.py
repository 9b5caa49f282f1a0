"""Reduce a fleet of ROS 2 logs on a Dask cluster into one Parquet dataset.

Every log under LOGS_DIR (``.mcap`` and ``.db3`` files, and rosbag2 bag
directories: those holding a ``metadata.yaml``) becomes one task: a call of
``rmp.reduce_to_file``, which streams the log through the Rust reducer (the
GIL released, memory bounded by the streaming reduction, not by the log's
length) into ``OUT_DIR/<log>.parquet``. Each file's rows carry a ``log`` column
naming their source (the log's path under LOGS_DIR), so the directory reads as
one table:

    python examples/fleet_dask.py LOGS_DIR --urdf robot.urdf -o OUT_DIR [--workers N] [--scheduler ADDRESS]

    import pandas as pd;  df = pd.read_parquet("OUT_DIR")           # or polars / DuckDB:
    duckdb.sql("SELECT log, avg(leg_length) FROM 'OUT_DIR/*.parquet' GROUP BY log")

Without ``--scheduler`` a ``distributed.LocalCluster`` of ``--workers``
processes (one thread each) runs here; with it, the tasks go to that
scheduler's workers, which need ``rmp`` installed and LOGS_DIR / OUT_DIR on a
shared path. A log that fails is reported and the others go on; the exit code
is 1 if any failed.

Needs ``dask[distributed]`` (test-only dependency of rmp).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path


def find_logs(root: Path) -> list[Path]:
    """The logs under ``root``: bag directories, and the ``.mcap`` / ``.db3``
    files that are not inside one; sorted."""
    logs = []
    for dirpath, dirnames, filenames in os.walk(root):
        here = Path(dirpath)
        if "metadata.yaml" in filenames and here != root:
            logs.append(here)
            dirnames.clear()  # its storage files belong to the bag
            continue
        logs += [here / f for f in filenames if f.endswith((".mcap", ".db3"))]
        dirnames.sort()
    return sorted(logs)


def log_name(log: Path, root: Path) -> str:
    """The ``log`` column's value: the path under LOGS_DIR, '/'-separated."""
    return log.relative_to(root).as_posix()


def output_for(name: str, out_dir: Path) -> Path:
    return out_dir / (name.replace("/", "__") + ".parquet")


def reduce_one(log: str, name: str, output: str, urdf: str | None) -> dict:
    """One task: the log into its Parquet file (runs on a worker)."""
    import rmp

    try:
        result = rmp.reduce_to_file(log, output, urdf=urdf, log_column=name)
    except Exception as e:  # reported per log; the fleet goes on
        return {"log": name, "ok": False, "error": f"{type(e).__name__}: {e}"}
    info = result["info"]
    return {"log": name, "ok": True, "samples": info["samples"],
            "damage": info["damage"], "seconds": info["elapsed_s"]}


def reduce_fleet(logs_dir, out_dir, urdf=None, workers=2, scheduler=None):
    """Reduces every log under ``logs_dir`` on Dask; returns one dict per log."""
    from dask.distributed import Client, LocalCluster

    root, out = Path(logs_dir).resolve(), Path(out_dir).resolve()
    out.mkdir(parents=True, exist_ok=True)
    logs = find_logs(root)
    if not logs:
        raise SystemExit(f"no logs (.mcap, .db3, bag directories) under {root}")
    urdf = str(Path(urdf).resolve()) if urdf else None
    if scheduler:
        cluster, client = None, Client(scheduler)
    else:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=None)
        client = Client(cluster)
    try:
        names = [log_name(p, root) for p in logs]
        futures = [client.submit(reduce_one, str(p), n, str(output_for(n, out)), urdf,
                                 key=f"rmp-reduce-{n}", pure=False)
                   for p, n in zip(logs, names)]
        return client.gather(futures)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("logs_dir", help="directory searched for logs (files and bag directories)")
    p.add_argument("--urdf", help="robot file (URDF or MJCF); default: each log's /robot_description")
    p.add_argument("-o", "--out", required=True, help="output directory of the Parquet dataset")
    p.add_argument("--workers", type=int, default=2, help="LocalCluster worker processes (default 2)")
    p.add_argument("--scheduler", help="address of an existing Dask scheduler (tcp://host:8786)")
    args = p.parse_args(argv)
    if args.workers < 1:
        p.error("--workers must be at least 1")
    results = reduce_fleet(args.logs_dir, args.out, args.urdf, args.workers, args.scheduler)
    width = max(len(r["log"]) for r in results)
    for r in results:
        if r["ok"]:
            state = "truncated" if r["damage"] else "ok"
            print(f"{r['log']:<{width}}  {state:<9}  {r['samples']:>8} samples  {r['seconds']:.2f} s")
        else:
            print(f"{r['log']:<{width}}  FAILED     {r['error']}")
    failed = sum(not r["ok"] for r in results)
    print(f"{len(results) - failed} of {len(results)} logs reduced into {args.out}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
