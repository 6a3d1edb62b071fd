"""Benchmark of the end-to-end pipeline (issue 5).

1. ``roadviz reproduce`` cold: a fresh process, Taichi's offline cache off (so every
   kernel is compiled), a new output directory. Total time and the share of each stage.
2. ``roadviz reproduce`` warm: the same study again in one process after a first run.
3. One case (profile 1, 30 m/s, 200 m) warm: median of repeated runs in one process.

Run: ``.venv/bin/python benchmarks/bench_pipeline.py [--quick]``.
"""

from __future__ import annotations

import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")
os.environ.setdefault("MPLBACKEND", "Agg")


def shares(stages: dict) -> str:
    total = sum(stages.values()) or 1.0
    return ", ".join(
        f"{k} {v:.3g} s ({100 * v / total:.0f} %)"
        for k, v in sorted(stages.items(), key=lambda kv: -kv[1])
    )


def main() -> None:
    quick = "--quick" in sys.argv
    speeds = "10:40:10" if quick else "5:40:1"
    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, python {platform.python_version()}"
    )
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        # cold: Taichi compiles every kernel (its offline cache off, and pointed at an
        # empty folder in case a setting turns it back on)
        env = dict(os.environ, TI_OFFLINE_CACHE="0", TI_OFFLINE_CACHE_FILE_PATH=str(tmp / "ticache"))
        t0 = time.perf_counter()
        r = subprocess.run(
            [
                sys.executable,
                "-m",
                "roadviz",
                "reproduce",
                "--out",
                str(tmp / "cold"),
                "--speeds-mps",
                speeds,
            ],
            env=env,
            capture_output=True,
            text=True,
        )
        cold = time.perf_counter() - t0
        if r.returncode:
            print(r.stderr)
            raise SystemExit(1)
        t = json.loads((tmp / "cold" / "timings.json").read_text())
        print(
            f"reproduce cold ({speeds} m/s, 3 profiles, {t['cases_run']} cases): {cold:.1f} s wall "
            f"(cases {t['cases_s']:.1f} s, figures {t['figures_s']:.1f} s; process start and imports the rest)"
        )
        print(f"  stages: {shares(t['stages_s'])}   target < 60 s cold")

        from roadviz.cli import main as cli
        from roadviz.runtime import ensure_taichi

        ensure_taichi()
        cli(["reproduce", "--out", str(tmp / "w1"), "--speeds-mps", speeds])
        t0 = time.perf_counter()
        cli(["reproduce", "--out", str(tmp / "w2"), "--speeds-mps", speeds])
        warm = time.perf_counter() - t0
        t = json.loads((tmp / "w2" / "timings.json").read_text())
        print(
            f"reproduce warm: {warm:.1f} s (cases {t['cases_s']:.1f} s, figures {t['figures_s']:.1f} s)"
        )
        print(f"  stages: {shares(t['stages_s'])}")

    from roadviz import pipeline
    from roadviz.case import Case

    case = Case(profile="paper-1", speed_mps=30.0, length_m=200.0)
    pipeline.run_case(case)
    times, stages = [], []
    for _ in range(7):
        t0 = time.perf_counter()
        res = pipeline.run_case(case)
        times.append(time.perf_counter() - t0)
        stages.append(res.timings_s)
    med = statistics.median(times)
    st = {k: statistics.median(s[k] for s in stages) for k in stages[0]}
    print(
        f"one case (profile 1, 30 m/s, 200 m, {res.stations.height} stations) warm: median {med * 1e3:.0f} ms "
        f"of 7 (min {min(times) * 1e3:.0f}, max {max(times) * 1e3:.0f})   target < 300 ms"
    )
    print(f"  stages: {shares(st)}")


if __name__ == "__main__":
    main()
