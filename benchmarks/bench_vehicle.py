"""Vehicle simulation speed (§5): the default tandem over 500 m of profile 1 at every speed
from 5 to 40 m/s in 1 m/s steps (36 cases), batched into one state array, against the
same cases one at a time. Target: all 36 in under 10 s on a 2-core machine.

Run: ``.venv/bin/python benchmarks/bench_vehicle.py [--repeat N]``
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np

os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")

from roadviz.road import from_spec  # noqa: E402
from roadviz.vehicle import default_vehicle, simulate, simulate_many  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--dt-s", type=float, default=0.01, help="output time step (default 0.01 s)")
    args = ap.parse_args()
    vehicle = default_vehicle()
    profile = from_spec("paper-1", length_m=500.0, dx_m=0.05, seed=1)
    speeds = np.arange(5.0, 40.5, 1.0)
    batched = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        sims = simulate_many(vehicle, profile, speeds, dt_s=args.dt_s)
        batched.append(time.perf_counter() - t0)
    total = statistics.median(batched)
    print(
        f"cases: {speeds.size} speeds {speeds[0]:g}-{speeds[-1]:g} m/s, 500 m of paper-1, "
        f"dt_s {args.dt_s:g}, {os.cpu_count()} CPUs"
    )
    print(
        f"batched simulate_many: total {total:.2f} s, per case {total / speeds.size * 1e3:.0f} ms "
        f"(target: total < 10 s) -> {'PASS' if total < 10 else 'MISS'}"
    )
    one_at_a_time = []
    for v in (5.0, 20.0, 40.0):
        t0 = time.perf_counter()
        simulate(vehicle, profile, v, dt_s=args.dt_s)
        one_at_a_time.append((v, time.perf_counter() - t0))
    seq_est = sum(t for _, t in one_at_a_time) / 3 * speeds.size
    for v, t in one_at_a_time:
        print(f"one case alone at {v:4.0f} m/s: {t:.2f} s")
    print(
        f"one at a time, estimated for all 36: {seq_est:.1f} s; "
        f"batched is {seq_est / total:.1f}x faster"
    )
    dlc = np.array([s.dlc().mean() for s in sims])
    print(
        "mean DLC at 5/10/20/30/40 m/s:",
        " ".join(f"{dlc[list(speeds).index(v)]:.3f}" for v in (5, 10, 20, 30, 40)),
    )


if __name__ == "__main__":
    main()
