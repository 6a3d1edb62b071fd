"""Window peaks of eq. 19 by FFT convolution, for runs of stations on the ``VΔt`` grid.

When consecutive stations ``k = 0 .. n − 1`` of a run sit one ``VΔt`` apart and their
windows move with the vehicle (``start[k] = s0 + k``, one width ``W``, one row index
``base_i`` per axle at the window start), the response at window step ``d`` is one
convolution over the stations (DESIGN §5)::

    φ(k, d) = Σ_i Σ_j K_i,d[j] p_i[s0 + k + d − j],   K_i,d[j] = K_V[base_i − d, j]

the same ``K_V`` row for every station. It is done by overlap-save: blocks of ``M``
stations, transforms of length ``N`` (a power of two, ``M = N − N0 − W + 2``), the shift
``d`` folded into the filter (``c_i,d[(j − d) mod N] = K_i,d[j]``) so that one transform
of the forces serves every ``d``; axles are summed in the frequency domain, and two
window steps share one complex inverse transform (``d`` in the real part, ``d + 1`` in
the imaginary part). ``O(log N)`` work per output instead of ``N0 Na``; exact up to
rounding.

The transform is an iterative radix-2 FFT (bit-reversed input) run on ``LANES``
independent sequences at once, the lane index innermost and unrolled, so that the
compiler emits vector code for every stage. Three ``@ti.kernel`` s, all parallel over
independent outputs, no atomics (deterministic): the filter spectra, the force spectra,
and the fused multiply–transform–peak pass. No ``ti.init``, no globals.
"""


import functools
import math

import numpy as np
import taichi as ti

from kernels.superposition import DTYPES

LANES = 8  # sequences per vector transform (one 256-bit register of float32)


@functools.cache
def _tables(n_fft: int):
    """Bit reversal and ``e^{+2πi k/N}``, ``k < N/2`` (float64, cast by the caller)."""
    bits = n_fft.bit_length() - 1
    rev = np.zeros(n_fft, dtype=np.int32)
    for b in range(bits):
        rev |= ((np.arange(n_fft) >> b) & 1).astype(np.int32) << (bits - 1 - b)
    ang = 2.0 * np.pi * np.arange(n_fft // 2) / n_fft
    tw = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    return rev, tw


@functools.cache
def _kernels(dtype_name: str, n_fft: int):
    real = DTYPES[np.dtype(dtype_name)]
    bits = n_fft.bit_length() - 1
    half_n = n_fft // 2
    lanes = LANES

    @ti.func
    def transform(buf: ti.template(), t, tw: ti.template()):
        """In place ``U(z)[n] = Σ_f z[f] e^{+2πi fn/N}`` of ``buf[t, :, :, v]`` for every
        lane ``v``; the input is in bit-reversed order."""
        # stage 0 (twiddle 1)
        for q in range(half_n):
            i0 = 2 * q
            for c, v in ti.static(ti.ndrange(2, lanes)):
                a = buf[t, i0, c, v]
                b = buf[t, i0 + 1, c, v]
                buf[t, i0, c, v] = a + b
                buf[t, i0 + 1, c, v] = a - b
        for s in range(1, bits):
            half = 1 << s
            shift = bits - 1 - s
            for q in range(half_n):
                j = q & (half - 1)
                i0 = ((q >> s) << (s + 1)) + j
                i1 = i0 + half
                wr = tw[j << shift, 0]
                wi = tw[j << shift, 1]
                for v in ti.static(range(lanes)):
                    xr = buf[t, i1, 0, v]
                    xi = buf[t, i1, 1, v]
                    br = xr * wr - xi * wi
                    bi = xr * wi + xi * wr
                    ar = buf[t, i0, 0, v]
                    ai = buf[t, i0, 1, v]
                    buf[t, i0, 0, v] = ar + br
                    buf[t, i0, 1, v] = ai + bi
                    buf[t, i1, 0, v] = ar - br
                    buf[t, i1, 1, v] = ai - bi

    @ti.func
    def filter_tap(kv: ti.template(), base, width, i, d, n) -> real:
        """``c_i,d[n]``: ``K_V[base_i − d, (n + d) mod N]``, zero outside the table."""
        val = ti.cast(0.0, real)
        if d < width:
            j = n + d
            if j >= n_fft:
                j -= n_fft
            row = base[i] - d
            if j < kv.shape[1] and row >= 0 and row < kv.shape[0] - 1:
                val = kv[row, j]
        return val

    @ti.kernel
    def filter_spectra(
        kv: ti.types.ndarray(dtype=real, ndim=2),
        base: ti.types.ndarray(dtype=ti.i32, ndim=1),
        width: ti.i32,
        rev: ti.types.ndarray(dtype=ti.i32, ndim=1),
        tw: ti.types.ndarray(dtype=real, ndim=2),
        zc: ti.types.ndarray(dtype=real, ndim=4),
    ):
        """``zc[i·G + g, :, :, v] = U(c_i,2p − i c_i,2p+1)``, ``p = g·LANES + v``."""
        n_groups = zc.shape[0] // base.shape[0]
        for t in range(zc.shape[0]):
            i = t // n_groups
            g = t % n_groups
            for n in range(n_fft):
                rn = rev[n]
                for v in ti.static(range(lanes)):
                    d = 2 * (g * lanes + v)
                    zc[t, rn, 0, v] = filter_tap(kv, base, width, i, d, n)
                    zc[t, rn, 1, v] = -filter_tap(kv, base, width, i, d + 1, n)
            transform(zc, t, tw)

    @ti.kernel
    def force_spectra(
        forces: ti.types.ndarray(dtype=real, ndim=2),
        lo: ti.i32,
        hop: ti.i32,
        n_blocks: ti.i32,
        rev: ti.types.ndarray(dtype=ti.i32, ndim=1),
        tw: ti.types.ndarray(dtype=real, ndim=2),
        xc: ti.types.ndarray(dtype=real, ndim=4),
    ):
        """``U(x_i,b)`` for sequence ``c = i·n_blocks + b`` in ``xc[c // LANES, :, :, c % LANES]``,
        ``x_i,b[n] = p_i[lo + b·hop + n]`` (before 0: ``p_i[0]``)."""
        n_steps = forces.shape[1]
        n_seq = forces.shape[0] * n_blocks
        for t in range(xc.shape[0]):
            for n in range(n_fft):
                rn = rev[n]
                for v in ti.static(range(lanes)):
                    c = t * lanes + v
                    val = ti.cast(0.0, real)
                    if c < n_seq:
                        i = c // n_blocks
                        b = c % n_blocks
                        m = ti.min(ti.max(lo + b * hop + n, 0), n_steps - 1)
                        val = forces[i, m]
                    xc[t, rn, 0, v] = val
                    xc[t, rn, 1, v] = 0.0
            transform(xc, t, tw)

    @ti.kernel
    def peaks(
        xc: ti.types.ndarray(dtype=real, ndim=4),
        zc: ti.types.ndarray(dtype=real, ndim=4),
        n_axles: ti.i32,
        n_blocks: ti.i32,
        hop: ti.i32,
        n_taps: ti.i32,
        width: ti.i32,
        n_stations: ti.i32,
        scale: real,
        rev: ti.types.ndarray(dtype=ti.i32, ndim=1),
        tw: ti.types.ndarray(dtype=real, ndim=2),
        buf: ti.types.ndarray(dtype=real, ndim=4),
        partial: ti.types.ndarray(dtype=real, ndim=2),
    ):
        """Task ``(b, h)``: block ``b``, lane groups ``g ≡ h (mod n_split)``; running peaks of
        stations ``b·hop + r`` into ``partial[h, ·]`` (``−inf`` on entry)."""
        n_split = partial.shape[0]
        n_groups = zc.shape[0] // n_axles
        for task in range(n_blocks * n_split):
            b = task // n_split
            h = task % n_split
            for g in range(h, n_groups, n_split):
                # T[f] = Σ_i U(x_i,b)[f] U(c̄_i,g)[f], stored bit-reversed
                for f in range(n_fft):
                    rf = rev[f]
                    for v in ti.static(range(lanes)):
                        buf[task, rf, 0, v] = 0.0
                        buf[task, rf, 1, v] = 0.0
                    for i in range(n_axles):
                        c = i * n_blocks + b
                        xr = xc[c // lanes, f, 0, c % lanes]
                        xi = xc[c // lanes, f, 1, c % lanes]
                        for v in ti.static(range(lanes)):
                            zr = zc[i * n_groups + g, f, 0, v]
                            zi = zc[i * n_groups + g, f, 1, v]
                            buf[task, rf, 0, v] += xr * zr - xi * zi
                            buf[task, rf, 1, v] += xr * zi + xi * zr
                transform(buf, task, tw)
                # φ(k, d) = Re, φ(k, d + 1) = −Im of U(T)[(N − n) mod N] / N, n = N0 − 1 + r
                for r in range(hop):
                    k = b * hop + r
                    if k < n_stations:
                        n = n_fft - (n_taps - 1 + r)
                        if n == n_fft:
                            n = 0
                        best = partial[h, k]
                        for v in ti.static(range(lanes)):
                            d = 2 * (g * lanes + v)
                            if d < width:
                                best = ti.max(best, scale * buf[task, n, 0, v])
                            if d + 1 < width:
                                best = ti.max(best, -scale * buf[task, n, 1, v])
                        partial[h, k] = best

    return filter_spectra, force_spectra, peaks


def plan(n_stations: int, width: int, n_taps: int, n_axles: int = 2):
    """``(N, M)`` minimising the estimated work, or ``None`` when direct sums are cheaper."""
    best = None
    for bits in range(4, 17):
        n = 1 << bits
        m = n - n_taps - width + 2
        if m < 1:
            continue
        blocks = -(-n_stations // m)
        pairs = -(-width // (2 * LANES)) * LANES
        cost = blocks * pairs * (5 * n * bits + 8 * n * n_axles) + n_axles * pairs * 5 * n * bits
        if best is None or cost < best[0]:
            best = (cost, n, m)
    if best is None:
        return None
    direct = 2.0 * n_stations * width * n_taps * n_axles
    return (best[1], best[2]) if 8 * best[0] < direct else None


def run_peaks(kv, forces, base, s0, width, n_stations, scale, out, n_fft, hop) -> None:
    """Peaks of one run into ``out`` `[n_stations]` (``kv``'s dtype).

    Parameters
    ----------
    kv : ndarray `[n_rows, n_taps]`, contiguous float32/float64.
    forces : ndarray `[n_axles, n_steps]` of ``kv``'s dtype.
    base : ndarray `[n_axles]`, int
        ``K_V`` row of each axle at the window start of station 0.
    s0 : int
        First window step of station 0; station ``k`` covers ``[s0 + k, s0 + k + width)``.
    width, n_stations : int
    scale : float
        ``Δθ``.
    n_fft, hop : int
        From :func:`plan`.
    """
    dtype = kv.dtype
    n_axles, n_taps = forces.shape[0], kv.shape[1]
    if hop != n_fft - n_taps - width + 2 or hop < 1:
        raise ValueError("hop must be n_fft − n_taps − width + 2 >= 1")
    if s0 < 0 or s0 + n_stations - 1 + width > forces.shape[1]:
        raise ValueError("windows out of the range of forces")
    filter_spectra, force_spectra, peaks = _kernels(dtype.name, int(n_fft))
    rev, tw = _tables(int(n_fft))
    tw = tw.astype(dtype)
    n_groups = -(-width // (2 * LANES))
    n_blocks = -(-n_stations // hop)
    zc = np.empty((n_axles * n_groups, n_fft, 2, LANES), dtype=dtype)
    filter_spectra(kv, np.ascontiguousarray(base, dtype=np.int32), int(width), rev, tw, zc)
    xc = np.empty((-(-n_axles * n_blocks // LANES), n_fft, 2, LANES), dtype=dtype)
    force_spectra(forces, int(s0 - (n_taps - 1)), int(hop), n_blocks, rev, tw, xc)
    n_split = max(1, min(n_groups, math.ceil(16 / n_blocks)))
    buf = np.empty((n_blocks * n_split, n_fft, 2, LANES), dtype=dtype)
    partial = np.full((n_split, n_stations), -np.inf, dtype=dtype)
    peaks(xc, zc, n_axles, n_blocks, int(hop), n_taps, int(width), int(n_stations),
          float(scale) / n_fft, rev, tw, buf, partial)
    np.max(partial, axis=0, out=out)
