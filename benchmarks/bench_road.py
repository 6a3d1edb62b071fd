"""Road profiles: generate 100 km at 0.05 m spacing (2 000 001 points) and its IRI.

Prints median wall times over repeats (aim: each under 1 s), and the vectorised IRI
against the plain Python loop of the ASTM E1926 recursion per point, measured side by side.
Not a test.
"""

from __future__ import annotations

import platform
import statistics
import time

import numpy as np

from roadviz.iri import iri, transition
from roadviz.road import from_spec


def median_time(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def loop_iri(profile) -> float:
    S, P = transition(profile.dx_m)
    k = max(1, round(0.25 / profile.dx_m))
    y = profile.z_m
    i11 = round(11.0 / profile.dx_m)
    s0 = (y[i11] - y[0]) / 11.0  # E1926: over exactly 11 m
    z = np.array([s0, 0.0, s0, 0.0])
    acc = 0.0
    for i in range(profile.n - k):
        z = S @ z + P * ((y[i + k] - y[i]) / (k * profile.dx_m))
        acc += abs(z[0] - z[2])
    return acc / (profile.n - k) * 1e3


def main() -> None:
    length_m, dx_m, repeats = 100_000.0, 0.05, 5
    print(f"machine: {platform.machine()} {platform.processor() or ''}, numpy {np.__version__}")
    prof = from_spec("paper-1", length_m=length_m, dx_m=dx_m, seed=1)
    t_gen = median_time(lambda: from_spec("paper-1", length_m=length_m, dx_m=dx_m, seed=1), repeats)
    t_iri = median_time(lambda: iri(prof), repeats)
    t_env = median_time(lambda: prof.enveloped(0.25), repeats)
    print(
        f"generate paper-1, {length_m / 1e3:g} km at {dx_m} m ({prof.n} points): "
        f"{t_gen:.3f} s median"
    )
    print(f"IRI of it ({iri(prof):.3f} m/km):                               {t_iri:.3f} s median")
    print(f"enveloped(0.25 m):                                           {t_env:.3f} s median")
    short = prof.segment(0.0, 1000.0)
    t_loop = median_time(lambda: loop_iri(short), 3)
    t_vec = median_time(lambda: iri(short), repeats)
    print(
        f"IRI per point: lfilter {t_iri / prof.n * 1e9:.0f} ns, "
        f"Python loop {t_loop / short.n * 1e9:.0f} ns "
        f"(1 km: loop {t_loop:.3f} s vs vectorised {t_vec:.4f} s, ratio {t_loop / t_vec:.0f}x)"
    )


if __name__ == "__main__":
    main()
