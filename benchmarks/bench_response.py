"""Superposition (eq. 19, DESIGN §5): the Taichi fused-peak kernel against NumPy/SciPy.

Dense case: 20 000 stations spaced at ``VΔt`` (so the ``K_V`` rows are shared and exact),
each with its own 400-step window around the passage, a 512-tap impulse response and 2
axles; float32 and float64. Printed side by side, medians of repeats, in one run:

* the Taichi kernel (``kernels.reductions.window_peaks``);
* NumPy/SciPy formulations of the same sums: (a) banded matrix products — per tile of
  ``T`` window steps, ``[T × (T + N0 − 1)]`` band of ``K_V`` rows times the Hankel matrix of
  the force history, one BLAS GEMM; (b) FFT convolution — for each window step ``w`` the
  station sequence is a convolution of the force history with one ``K_V`` row
  (``scipy.fft``, all workers);
* the floor ``2·Ns·W·N0·Na / R``, with ``R`` the matmul FLOP/s measured here;
* the peak memory of a fused Miner-sum run over 10⁶ stations, in a subprocess.

Not a test. ``OPENBLAS_CORETYPE`` is reported (it changes which BLAS kernel runs).
"""

from __future__ import annotations

import dataclasses
import os
import platform
import statistics
import subprocess
import sys
import time

os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")

import numpy as np  # noqa: E402
import scipy.fft as sfft  # noqa: E402

NS, W, N0, NA = 20_000, 400, 512, 2
SPEED, DT = 20.0, 1e-3
REPEATS = 5


def dense_case(dtype):
    from roadviz.impulse import default_grid
    from roadviz.pavement import default_beam
    from roadviz.response import _setup

    beam = default_beam()
    grid = dataclasses.replace(
        default_grid(beam, "strain", DT, contact_length_m=0.2), n_taps=N0, n_fft=4 * N0
    )
    rng = np.random.default_rng(0)
    step_m = SPEED * DT
    stations = 30.0 + np.arange(NS) * step_m
    offsets = np.array([0.0, -1.4])
    lead = 80  # window starts 80 steps (1.6 m) before the first axle arrives
    n_steps = NS + W + 2000
    forces = 4e4 * (1 + 0.2 * rng.standard_normal((NA, n_steps)))
    kv, f, u0, step = _setup(
        beam, "strain", SPEED, DT, forces, offsets, stations, 0.2, np.dtype(dtype), grid
    )
    assert step == 1.0 and np.all(u0 == np.rint(u0)), "benchmark case must be aligned"
    n_arrive = np.rint(stations / step_m).astype(np.int64)
    start = (n_arrive - lead).astype(np.int32)[:, None]
    stop = start + W
    return kv, f, u0, step, start, stop


def taichi_peaks(kv, f, u0, step, start, stop):
    from kernels.reductions import window_peaks

    out = np.empty(start.shape, dtype=kv.dtype)
    window_peaks(kv, f, u0, step, DT, start, stop, out)
    return out[:, 0]


def shared_rows(kv, u0, start):
    """With stations on the ``VΔt`` grid, station k at window step w uses row
    ``u0[k, i] − start[k] − w``, the same for every k: ``R_i[w, j]``, `[W, N0]` per axle."""
    base = (u0[:, :] - start[:, :1]).astype(np.int64)
    assert np.all(base == base[0]), "rows not shared"
    rows = base[0][:, None] - np.arange(W)[None, :]  # [NA, W]
    return kv[rows]  # [NA, W, N0]


def numpy_banded(kv, f, u0, step, start, stop, tile=64):
    """φ[k, w] = Σ_i Σ_u L_i[w, u] P_i[u, k]: band of K_V rows × Hankel force matrix (GEMM)."""
    r = shared_rows(kv, u0, start)
    n0 = kv.shape[1]
    s0 = int(start[0, 0])
    # P_i[u, k] = p_i[s0 + k + u − (N0 − 1)]  (u = w − j + N0 − 1), forces before 0 are p[0]
    idx = s0 - (n0 - 1) + np.arange(W + n0 - 1)[:, None] + np.arange(NS)[None, :]
    peaks = np.full(NS, -np.inf, dtype=kv.dtype)
    hankel = [np.ascontiguousarray(f[i][np.maximum(idx, 0)]) for i in range(NA)]
    for w0 in range(0, W, tile):
        t = min(tile, W - w0)
        width = t + n0 - 1
        band = np.zeros((NA, t, width), dtype=kv.dtype)
        for a in range(t):
            band[:, a, a : a + n0] = r[:, w0 + a, ::-1]
        lhs = band.transpose(1, 0, 2).reshape(t, NA * width)
        rhs = np.concatenate([h[w0 : w0 + width] for h in hankel], axis=0)
        phi = lhs @ rhs
        np.maximum(peaks, phi.max(axis=0), out=peaks)
    return peaks * kv.dtype.type(DT)


def numpy_fft(kv, f, u0, step, start, stop):
    """For each window step w, φ[:, w] is the force history convolved with row R_i[w]."""
    r = shared_rows(kv, u0, start)
    n0 = kv.shape[1]
    s0 = int(start[0, 0])
    lo = s0 - (n0 - 1)
    seg = f[:, np.maximum(np.arange(lo, s0 + NS + W), 0)]  # forces from lo on, [NA, L]
    length = sfft.next_fast_len(seg.shape[1] + n0, real=True)
    fp = sfft.rfft(seg, n=length, axis=1, workers=-1)  # [NA, F]
    fr = sfft.rfft(r, n=length, axis=2, workers=-1)  # [NA, W, F]
    spec = np.einsum("iwf,if->wf", fr, fp)
    conv = sfft.irfft(spec, n=length, axis=1, workers=-1)  # [W, length]
    # φ[k, w] = Σ_j R[w, j] p[s0 + k + w − j] = conv[w, (s0 + k + w) − lo]
    cols = (n0 - 1) + np.arange(W)[:, None] + np.arange(NS)[None, :]
    phi = np.take_along_axis(conv, cols, axis=1)
    return phi.max(axis=0).astype(kv.dtype) * kv.dtype.type(DT)


MEMORY_CHILD = r"""
import os, sys
os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")
import numpy as np
from roadviz.runtime import ensure_taichi
ensure_taichi()
from roadviz.pavement import default_beam
from roadviz.response import window_power_sum
ns, n_win, width = 1_000_000, 3, 20
beam = default_beam()
dt, v = 2e-3, 25.0
stations = 20.0 + np.arange(ns) * 0.15
n_steps = int((stations[-1] + 20.0) / (v * dt))
forces = 4e4 * (1 + 0.2 * np.random.default_rng(0).standard_normal((2, n_steps)))
arrive = (stations / (v * dt)).astype(np.int64)
start = arrive[:, None] + np.array([-40, -10, 40])[None, :]
stop = start + width
def rss():
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
kw = dict(quantity="strain", speed=v, axle_offsets=[0.0, -1.4], dt=dt, contact_length_m=0.2,
          exponent=5.1, coefficient=1.3e-14)
window_power_sum(beam, forces=forces[:, :2000], stations=stations[:100], window_start=start[:100],
                 window_stop=stop[:100], **kw)  # compile, build tables
before = rss()
import time; t0 = time.perf_counter()
miner = window_power_sum(beam, forces=forces, stations=stations, window_start=start,
                         window_stop=stop, **kw)
elapsed = time.perf_counter() - t0
with open("/proc/self/status") as fh:  # VmHWM: this image's peak RSS (ru_maxrss keeps
    peak = [int(ln.split()[1]) * 1024 for ln in fh if ln.startswith("VmHWM")][0]  # the parent's)
inputs = forces.nbytes + stations.nbytes + start.nbytes + stop.nbytes
print(ns, n_steps, before, peak, inputs, elapsed, float(miner.mean()))
"""


def memory_run():
    res = subprocess.run(
        [sys.executable, "-c", MEMORY_CHILD], capture_output=True, text=True, check=True,
        cwd=os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
    )
    ns, n_steps, before, peak, inputs, elapsed, _ = res.stdout.split()[-7:]
    return int(ns), int(n_steps), int(before), int(peak), int(inputs), float(elapsed)


def main():
    from roadviz.runtime import ensure_taichi

    mem = memory_run()  # first, while this process is small
    ensure_taichi()
    print(f"# {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"numpy {np.__version__}, OPENBLAS_CORETYPE={os.environ.get('OPENBLAS_CORETYPE')!r}")
    print(f"# load average before: {os.getloadavg()[0]:.2f}")
    print(f"# dense case: Ns={NS} stations, W={W}-step windows, N0={N0} taps, Na={NA} axles")
    flops = 2.0 * NS * W * N0 * NA
    rows = []
    for dtype in (np.float32, np.float64):
        case = dense_case(dtype)
        n = 3000
        a = np.random.default_rng(0).standard_normal((n, n)).astype(dtype)
        bm = np.random.default_rng(1).standard_normal((n, n)).astype(dtype)
        fns = {
            "matmul": lambda a=a, bm=bm: a @ bm,
            "taichi": lambda case=case: taichi_peaks(*case),
            "gemm": lambda case=case: numpy_banded(*case),
            "fft": lambda case=case: numpy_fft(*case),
        }
        for fn in fns.values():
            fn()  # warm up, compile
        # interleaved repeats, so that a busy machine slows every formulation alike
        times = {k: [] for k in fns}
        for _ in range(REPEATS):
            for k, fn in fns.items():
                t0 = time.perf_counter()
                fn()
                times[k].append(time.perf_counter() - t0)
        med = {k: statistics.median(v) for k, v in times.items()}
        rate = 2.0 * n**3 / med["matmul"]
        t_ti, t_mm, t_fft = med["taichi"], med["gemm"], med["fft"]
        ref = taichi_peaks(*case)
        scale = np.abs(ref).max()
        err_mm = np.abs(numpy_banded(*case) - ref).max() / scale
        err_fft = np.abs(numpy_fft(*case) - ref).max() / scale
        floor = flops / rate
        best_name, t_best = min((("banded GEMM", t_mm), ("FFT conv", t_fft)), key=lambda p: p[1])
        rows.append((np.dtype(dtype).name, rate, t_ti, t_mm, t_fft, err_mm, err_fft, floor,
                     best_name, t_best))
    print(f"{'dtype':8} {'R GFLOP/s':>10} {'taichi s':>9} {'GEMM s':>8} {'FFT s':>8} "
          f"{'best np':>12} {'np/taichi':>9} {'floor s':>8} {'taichi/floor':>12} "
          f"{'GFLOP/s ti':>10} {'err GEMM':>9} {'err FFT':>9}")
    for name, rate, t_ti, t_mm, t_fft, e_mm, e_fft, floor, best_name, t_best in rows:
        print(f"{name:8} {rate / 1e9:10.1f} {t_ti:9.3f} {t_mm:8.3f} {t_fft:8.3f} "
              f"{best_name:>12} {t_best / t_ti:9.2f} {floor:8.3f} {t_ti / floor:12.2f} "
              f"{flops / t_ti / 1e9:10.1f} {e_mm:9.1e} {e_fft:9.1e}")
    ns, n_steps, before, peak, inputs, elapsed = mem
    print(f"# load average after: {os.getloadavg()[0]:.2f}")
    print(f"# fused Miner sum over {ns} stations ({n_steps} steps, 3 windows of 20 steps, "
          f"strain, float64): {elapsed:.2f} s; RSS before the call {before / 2**20:.0f} MiB, "
          f"peak {peak / 2**20:.0f} MiB (growth {(peak - before) / 2**20:.0f} MiB; "
          f"inputs {inputs / 2**20:.0f} MiB)")


if __name__ == "__main__":
    main()
