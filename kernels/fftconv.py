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

LANES = {"float32": 16, "float64": 8}  # sequences per vector transform
# Taichi's CPU backend hands out a range-for in chunks of at least 512 iterations (adaptive
# block_dim), so a loop over a few long tasks would run on one thread: each task is spread
# over SPREAD iterations, of which the first does the work, so that each is its own chunk.
SPREAD = 512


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
    lanes = LANES[dtype_name]
    vec = ti.types.vector(lanes, real)
    bits = n_fft.bit_length() - 1
    half_n = n_fft // 2

    @ti.func
    def at(t, n, c):
        """Flat index of component ``c`` (0: real, 1: imaginary) of point ``n`` of
        sequence group ``t``: buffers are 1-D so that addresses are cheap."""
        return (t * n_fft + n) * 2 + c

    @ti.func
    def cmul(xr, xi, wr, wi):
        return xr * wr - xi * wi, xr * wi + xi * wr

    @ti.func
    def transform(buf: ti.template(), t, tw: ti.template()):
        """In place ``U(z)[n] = Σ_f z[f] e^{+2πi fn/N}`` of ``buf[at(t, :, :)]`` (every lane);
        the input is in bit-reversed order. Radix-2 stages fused in pairs (radix 4)."""
        if ti.static(bits % 2 == 1):
            for q in range(half_n):  # stage 0 alone: twiddle 1
                i0 = 2 * q
                ar = buf[at(t, i0, 0)]
                ai = buf[at(t, i0, 1)]
                br = buf[at(t, i0 + 1, 0)]
                bi = buf[at(t, i0 + 1, 1)]
                buf[at(t, i0, 0)] = ar + br
                buf[at(t, i0, 1)] = ai + bi
                buf[at(t, i0 + 1, 0)] = ar - br
                buf[at(t, i0 + 1, 1)] = ai - bi
        for ss in range(bits // 2):
            s = 2 * ss + bits % 2  # stages s and s + 1
            half = 1 << s
            for q in range(n_fft // 4):
                j = q & (half - 1)
                a0 = ((q >> s) << (s + 2)) + j
                a1 = a0 + half
                a2 = a1 + half
                a3 = a2 + half
                w1r = tw[j << (bits - 1 - s), 0]
                w1i = tw[j << (bits - 1 - s), 1]
                w2r = tw[j << (bits - 2 - s), 0]
                w2i = tw[j << (bits - 2 - s), 1]
                b1r, b1i = cmul(buf[at(t, a1, 0)], buf[at(t, a1, 1)], w1r, w1i)
                b3r, b3i = cmul(buf[at(t, a3, 0)], buf[at(t, a3, 1)], w1r, w1i)
                x0r = buf[at(t, a0, 0)]
                x0i = buf[at(t, a0, 1)]
                x2r = buf[at(t, a2, 0)]
                x2i = buf[at(t, a2, 1)]
                c2r, c2i = cmul(x2r + b3r, x2i + b3i, w2r, w2i)
                # (x2 − b3)·w2·i
                c3i, c3r = cmul(x2r - b3r, x2i - b3i, w2r, w2i)
                c3r = -c3r
                y0r = x0r + b1r
                y0i = x0i + b1i
                y1r = x0r - b1r
                y1i = x0i - b1i
                buf[at(t, a0, 0)] = y0r + c2r
                buf[at(t, a0, 1)] = y0i + c2i
                buf[at(t, a2, 0)] = y0r - c2r
                buf[at(t, a2, 1)] = y0i - c2i
                buf[at(t, a1, 0)] = y1r + c3r
                buf[at(t, a1, 1)] = y1i + c3i
                buf[at(t, a3, 0)] = y1r - c3r
                buf[at(t, a3, 1)] = y1i - c3i

    @ti.kernel
    def filter_spectra(
        kv: ti.types.ndarray(dtype=real, ndim=2),
        base: ti.types.ndarray(dtype=ti.i32, ndim=1),
        step: ti.i32,
        width: ti.i32,
        rev: ti.types.ndarray(dtype=ti.i32, ndim=1),
        tw: ti.types.ndarray(dtype=real, ndim=2),
        zc: ti.types.ndarray(dtype=vec, ndim=1),
    ):
        """``zc[at(i·G + g, :, :)][v] = U(c_i,2p − i c_i,2p+1)``, ``p = g·LANES + v``, with
        ``c_i,d[(j − d) mod N] = K_V[base_i − step·d, j]`` (zero outside the table). Steps
        ``d >= width`` repeat ``d = width − 1``, so that they leave the peaks unchanged."""
        n_groups = zc.shape[0] // (2 * n_fft * base.shape[0])
        n_rows = kv.shape[0]
        for it in range(zc.shape[0] // (2 * n_fft) * SPREAD):
            if it % SPREAD != 0:
                continue
            t = it // SPREAD
            i = t // n_groups
            g = t % n_groups
            for n in range(n_fft):
                zc[at(t, n, 0)] = vec(0.0)
                zc[at(t, n, 1)] = vec(0.0)
            for c, v in ti.static(ti.ndrange(2, lanes)):
                d = ti.min(2 * (g * lanes + v) + c, width - 1)
                row = base[i] - step * d
                if row >= 0 and row < n_rows - 1:
                    for j in range(kv.shape[1]):
                        n = j - d
                        if n < 0:
                            n += n_fft
                        zc[at(t, rev[n], c)][v] = kv[row, j] if ti.static(c == 0) else -kv[row, j]
            transform(zc, t, tw)

    @ti.kernel
    def force_spectra(
        forces: ti.types.ndarray(dtype=real, ndim=2),
        lo: ti.i32,
        hop: ti.i32,
        n_blocks: ti.i32,
        rev: ti.types.ndarray(dtype=ti.i32, ndim=1),
        tw: ti.types.ndarray(dtype=real, ndim=2),
        xc: ti.types.ndarray(dtype=vec, ndim=1),
    ):
        """``U(x_i,b)`` for sequence ``c = i·n_blocks + b`` in lane ``c % LANES`` of
        ``xc[c // LANES]``, ``x_i,b[n] = p_i[lo + b·hop + n]`` (before 0: ``p_i[0]``)."""
        n_steps = forces.shape[1]
        n_seq = forces.shape[0] * n_blocks
        for it in range(xc.shape[0] // (2 * n_fft) * SPREAD):
            if it % SPREAD != 0:
                continue
            t = it // SPREAD
            for n in range(n_fft):
                re = vec(0.0)
                for v in ti.static(range(lanes)):
                    c = t * lanes + v
                    if c < n_seq:
                        i = c // n_blocks
                        b = c % n_blocks
                        re[v] = forces[i, ti.min(ti.max(lo + b * hop + n, 0), n_steps - 1)]
                xc[at(t, rev[n], 0)] = re
                xc[at(t, rev[n], 1)] = vec(0.0)
            transform(xc, t, tw)

    @ti.kernel
    def peaks(
        xs: ti.types.ndarray(dtype=real, ndim=3),
        zc: ti.types.ndarray(dtype=vec, ndim=1),
        n_blocks: ti.i32,
        hop: ti.i32,
        n_taps: ti.i32,
        n_stations: ti.i32,
        scale: real,
        rev: ti.types.ndarray(dtype=ti.i32, ndim=1),
        tw: ti.types.ndarray(dtype=real, ndim=2),
        buf: ti.types.ndarray(dtype=vec, ndim=1),
        partial: ti.types.ndarray(dtype=vec, ndim=2),
    ):
        """Task ``(b, h)``: block ``b``, lane groups ``g ≡ h (mod n_split)``; running peaks of
        stations ``b·hop + r``, per lane, into ``partial[h, ·]`` (``−inf`` on entry). ``xs[c, f, :]``:
        ``U(x_c)[f]``, sequence ``c = i·n_blocks + b``."""
        n_split = partial.shape[0]
        n_axles = xs.shape[0] // n_blocks
        n_groups = zc.shape[0] // (2 * n_fft * n_axles)
        for it in range(n_blocks * n_split * SPREAD):
            if it % SPREAD != 0:
                continue
            task = it // SPREAD
            b = task // n_split
            h = task % n_split
            for gg in range((n_groups - h + n_split - 1) // n_split):
                g = h + gg * n_split
                # T[f] = Σ_i U(x_i,b)[f] U(c̄_i,g)[f], stored bit-reversed
                for f in range(n_fft):
                    tr = vec(0.0)
                    tim = vec(0.0)
                    for i in range(n_axles):
                        xr = xs[i * n_blocks + b, f, 0]
                        xi = xs[i * n_blocks + b, f, 1]
                        zr = zc[at(i * n_groups + g, f, 0)]
                        zi = zc[at(i * n_groups + g, f, 1)]
                        tr += xr * zr - xi * zi
                        tim += xr * zi + xi * zr
                    buf[at(task, rev[f], 0)] = tr
                    buf[at(task, rev[f], 1)] = tim
                transform(buf, task, tw)
                # φ(k, d) = Re, φ(k, d + 1) = −Im of U(T)[(N − n) mod N] / N, n = N0 − 1 + r
                for r in range(hop):
                    k = b * hop + r
                    if k < n_stations:
                        n = n_fft - (n_taps - 1 + r)
                        if n == n_fft:
                            n = 0
                        partial[h, k] = ti.max(
                            partial[h, k],
                            ti.max(scale * buf[at(task, n, 0)], -scale * buf[at(task, n, 1)]),
                        )

    return filter_spectra, force_spectra, peaks


def plan(n_stations: int, width: int, n_taps: int, n_axles: int, dtype_name: str):
    """``(N, M)`` minimising the estimated work, or ``None`` when direct sums are cheaper."""
    lanes = LANES[dtype_name]
    pairs = -(-width // (2 * lanes)) * lanes
    best = None
    for bits in range(4, 17):
        n = 1 << bits
        m = n - n_taps - width + 2
        if m < 1:
            continue
        blocks = -(-n_stations // m)
        cost = (blocks + n_axles) * pairs * (5 * n * bits + 8 * n * n_axles) + 4 * blocks * m * pairs
        if best is None or cost < best[0]:
            best = (cost, n, m)
    if best is None:
        return None
    direct = 2.0 * n_stations * width * n_taps * n_axles
    return (best[1], best[2]) if 4 * best[0] < direct else None


MAX_BLOCKS = 32  # blocks per launch, which bounds the scratch memory


def run_peaks(kv, forces, base, step, s0, width, n_stations, scale, out, n_fft, hop) -> None:
    """Peaks of one run into ``out`` `[n_stations]` (``kv``'s dtype).

    Parameters
    ----------
    kv : ndarray `[n_rows, n_taps]`, contiguous float32/float64.
    forces : ndarray `[n_axles, n_steps]`, contiguous, of ``kv``'s dtype.
    base : ndarray `[n_axles]`, int
        ``K_V`` row of each axle at the window start of station 0 (and of every station of
        the run); window step ``d`` uses row ``base_i − step·d``.
    step : int
        ``VΔt/Δξ``.
    s0 : int
        First window step of station 0; station ``k`` covers ``[s0 + k, s0 + k + width)``.
    width, n_stations : int
    scale : float
        ``Δθ``.
    n_fft, hop : int
        From :func:`plan`.
    """
    dtype = kv.dtype
    lanes = LANES[dtype.name]
    n_axles, n_taps = forces.shape[0], kv.shape[1]
    if hop != n_fft - n_taps - width + 2 or hop < 1:
        raise ValueError("hop must be n_fft − n_taps − width + 2 >= 1")
    if s0 < 0 or s0 + n_stations - 1 + width > forces.shape[1]:
        raise ValueError("windows out of the range of forces")
    filter_spectra, force_spectra, peaks = _kernels(dtype.name, int(n_fft))
    rev, tw = _tables(int(n_fft))
    tw = tw.astype(dtype)
    n_groups = -(-width // (2 * lanes))
    zc = np.empty((n_axles * n_groups, n_fft, 2, lanes), dtype=dtype)
    filter_spectra(kv, np.ascontiguousarray(base, dtype=np.int32), int(step), int(width), rev, tw,
                   zc.reshape(-1, lanes))
    n_blocks_all = -(-n_stations // hop)
    for b0 in range(0, n_blocks_all, MAX_BLOCKS):
        n_blocks = min(MAX_BLOCKS, n_blocks_all - b0)
        k0 = b0 * hop
        n_st = min(n_stations - k0, n_blocks * hop)
        xc = np.empty((-(-n_axles * n_blocks // lanes), n_fft, 2, lanes), dtype=dtype)
        force_spectra(forces, int(s0 + k0 - (n_taps - 1)), int(hop), n_blocks, rev, tw,
                      xc.reshape(-1, lanes))
        xs = np.ascontiguousarray(
            xc.transpose(0, 3, 1, 2).reshape(-1, n_fft, 2)[: n_axles * n_blocks]
        )
        # enough tasks for every thread, each owning its own scratch and partial peaks
        n_split = max(1, min(n_groups, math.ceil(16 / n_blocks)))
        buf = np.empty((n_blocks * n_split, n_fft, 2, lanes), dtype=dtype)
        partial = np.full((n_split, n_st, lanes), -np.inf, dtype=dtype)
        peaks(xs, zc.reshape(-1, lanes), n_blocks, int(hop), n_taps, int(n_st),
              float(scale) / n_fft, rev, tw, buf.reshape(-1, lanes), partial)
        np.max(partial, axis=(0, 2), out=out[k0 : k0 + n_st])
