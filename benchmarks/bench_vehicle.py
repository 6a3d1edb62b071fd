"""Vehicle simulation speed (§5): the default tandem over 500 m of profile 1 at every speed
from 5 to 40 m/s in 1 m/s steps (36 cases), batched into one state array, against the
same cases simulated one at a time, measured side by side in one run. Target: all 36
batched in under 10 s on a 2-core machine.

Each measurement is the median of ``--repeat`` runs (default 3). "One at a time" runs
every case separately (all 36 by default; ``--alone-every K`` measures every K-th speed
only, and the total is then reported for that measured subset, never extrapolated).

Run: ``.venv/bin/python benchmarks/bench_vehicle.py [--repeat N] [--alone-every K]``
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


def _median_time(fn, repeat: int):
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="runs per measurement (median; >= 1)")
    ap.add_argument("--dt-s", type=float, default=0.01, help="output time step (default 0.01 s)")
    ap.add_argument(
        "--alone-every",
        type=int,
        default=1,
        help="measure one-at-a-time runs for every K-th speed only (default 1: all 36)",
    )
    args = ap.parse_args()
    if args.repeat < 1 or args.alone_every < 1:
        ap.error("--repeat and --alone-every must be >= 1")
    vehicle = default_vehicle()
    profile = from_spec("paper-1", length_m=500.0, dx_m=0.05, seed=1)
    speeds = np.arange(5.0, 40.5, 1.0)
    alone = speeds[:: args.alone_every]
    print(
        f"cases: {speeds.size} speeds {speeds[0]:g}-{speeds[-1]:g} m/s, 500 m of paper-1, "
        f"dt_s {args.dt_s:g}, {os.cpu_count()} CPUs, median of {args.repeat}"
    )

    total, sims = _median_time(
        lambda: simulate_many(vehicle, profile, speeds, dt_s=args.dt_s), args.repeat
    )
    print(
        f"batched simulate_many, all {speeds.size}: {total:.2f} s, "
        f"{total / speeds.size * 1e3:.0f} ms per case (target: < 10 s) -> "
        f"{'PASS' if total < 10 else 'MISS'}"
    )
    sub_batched = (
        total
        if alone.size == speeds.size
        else _median_time(
            lambda: simulate_many(vehicle, profile, alone, dt_s=args.dt_s), args.repeat
        )[0]
    )
    per_case = []
    for v in alone:
        t, sim = _median_time(
            lambda v=v: simulate(vehicle, profile, v, dt_s=args.dt_s), args.repeat
        )
        per_case.append(t)
        ref = sims[int(np.flatnonzero(speeds == v)[0])]
        if not np.allclose(sim.forces_n, ref.forces_n, rtol=1e-12, atol=1e-6):
            raise SystemExit(f"one-at-a-time run at {v:g} m/s differs from the batched one")
    seq = float(np.sum(per_case))
    label = f"all {alone.size}" if alone.size == speeds.size else f"measured subset of {alone.size}"
    print(
        f"one at a time, {label} (speeds {', '.join(f'{v:g}' for v in alone[:3])}"
        f"{', ...' if alone.size > 3 else ''}): {seq:.2f} s in total "
        f"(slowest {max(per_case):.2f} s at {alone[int(np.argmax(per_case))]:g} m/s, "
        f"fastest {min(per_case):.2f} s at {alone[int(np.argmin(per_case))]:g} m/s)"
    )
    print(
        f"same {alone.size} cases batched: {sub_batched:.2f} s -> batching is "
        f"{seq / sub_batched:.1f}x faster"
    )
    dlc = np.array([s.dlc() for s in sims])
    print("DLC (front, rear) by speed:")
    for v in (5, 10, 15, 20, 25, 30, 35, 40):
        d = dlc[int(np.flatnonzero(speeds == v)[0])]
        print(f"  {v:2d} m/s: {d[0]:.3f} {d[1]:.3f}")


if __name__ == "__main__":
    main()
