"""Throughput of a grid-25 sweep: this process, 2 local processes, a 2-worker LocalCluster.

    python benchmarks/bench_sweep.py [--variants 100] [--workers 2] [--chain 8]

Prints the machine, variants per second of each runner, the speed-up over the
sequential run and the scaling efficiency (speed-up / workers), and checks that
every runner wrote the same table to the last bit. The process pool's time
includes starting its processes (each sweep starts them); the LocalCluster is
started once before timing, as a cluster one sweeps on already runs, and its
start-up time is printed on its own. A cold sequential run (no warm starts)
shows what the warm-start chains save.
"""

from __future__ import annotations

import argparse
import hashlib
import math
import os
import platform
import tempfile
import time
from pathlib import Path

from funicular.sweep import plan_sweep, run_sweep


def plan(variants: int, chain: int):
    side = max(1, round(math.sqrt(variants)))
    other = max(1, variants // side)
    return plan_sweep(
        "grid-25",
        [f"stiffness_scale=0.5:2:{other}", f"rest_length_scale=1.0:1.2:{side}"],
        chain=chain,
    )


def timed(label, fn):
    start = time.perf_counter()
    report = fn()
    seconds = time.perf_counter() - start
    digest = hashlib.sha1(report.table.read_bytes()).hexdigest()[:12]
    return label, seconds, report, digest


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--variants", type=int, default=100)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--chain", type=int, default=8)
    args = parser.parse_args()
    p = plan(args.variants, args.chain)
    cold = plan(args.variants, 1)
    n = len(p.variants)
    print(
        f"machine: {platform.platform()}, {platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} CPUs, Python {platform.python_version()}, "
        f"load average {os.getloadavg()[0]:.1f} at start"
    )
    print(
        f"sweep: grid-25 (676 particles, 1300 springs), {n} variants in {len(p.tasks)} tasks "
        f"(warm-start chains of up to {p.chain})"
    )
    fmt = "parquet"
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        runs.append(
            timed(
                "sequential, cold (no warm start)",
                lambda: run_sweep(cold, tmp / "cold", fmt=fmt, forms=False),
            )
        )
        runs.append(timed("sequential", lambda: run_sweep(p, tmp / "seq", fmt=fmt, forms=False)))
        runs.append(
            timed(
                f"{args.workers} local processes",
                lambda: run_sweep(p, tmp / "pool", workers=args.workers, fmt=fmt, forms=False),
            )
        )
        from distributed import Client, LocalCluster

        start = time.perf_counter()
        cluster = LocalCluster(
            n_workers=args.workers,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address="127.0.0.1:0",
        )
        client = Client(cluster)
        startup = time.perf_counter() - start
        try:
            runs.append(
                timed(
                    f"{args.workers}-worker LocalCluster",
                    lambda: run_sweep(p, tmp / "dask", scheduler=client, fmt=fmt, forms=False),
                )
            )
        finally:
            client.close()
            cluster.close()
    base = runs[1][1]
    print(
        f"{'runner':36s} {'seconds':>8s} {'variants/s':>11s} {'speed-up':>9s} "
        f"{'efficiency':>10s}  table"
    )
    for label, seconds, _report, digest in runs:
        workers = args.workers if ("process" in label or "Cluster" in label) else 1
        speedup = base / seconds
        eff = f"{speedup / workers:10.0%}" if "cold" not in label else f"{'':10s}"
        print(f"{label:36s} {seconds:8.2f} {n / seconds:11.2f} {speedup:8.2f}x {eff}  {digest}")
    print(f"LocalCluster start-up (not in its time): {startup:.2f} s")
    print(f"load average at the end: {os.getloadavg()[0]:.1f} (other work skews ratios)")
    digests = {d for label, _, _, d in runs if "cold" not in label}
    print("tables identical across runners:", "yes" if len(digests) == 1 else "NO")
    reference = runs[1][2].rows
    for label, _, report, _ in runs[2:]:
        for a, b in zip(reference, report.rows, strict=True):
            differ = [k for k in a if a[k] != b[k] and a[k] == a[k]]
            if differ:
                shown = ", ".join(f"{k}: {a[k]!r} vs {b[k]!r}" for k in differ[:3])
                print(f"  {label}: variant {a['variant']} differs ({shown})")


if __name__ == "__main__":
    main()
