"""Eq. 19 of §3.1.3 as Taichi kernels: the response at stations to loads moving at one speed.

``φ(x_k, t_n) = Δθ Σ_i Σ_j K_V(ξ_ki(t_n), θ_j) p_i(t_n − θ_j)``, with
``K_V(ξ, θ_j) = h(ξ + Vθ_j, θ_j)`` tabulated on a uniform ``ξ`` grid (DESIGN §5). The
caller passes the fractional row index of each (station, axle) at ``n = 0``,
``u0[k, i] = (x_k − x_i(0) − ξ_0)/Δξ``; at step ``n`` it is ``u0 − n·step`` with
``step = VΔt/Δξ``. Rows are interpolated linearly in ``ξ``; when the index is an integer
(station and time grids aligned) the row is used exactly. Outside the table the response
is zero. Forces before ``n = 0`` are ``forces[:, 0]`` (steady arrival).

Three parts, as STYLE asks: :func:`make_response_at` builds the ``@ti.func`` for one
output, :func:`history_kernel` the ``@ti.kernel`` parallel over (station, time), and
:func:`superpose_history` the NumPy-facing wrapper. No ``ti.init`` and no globals here;
kernels are built per dtype by cached factories.
"""


import functools

import numpy as np
import taichi as ti

DTYPES = {np.dtype(np.float32): ti.f32, np.dtype(np.float64): ti.f64}


@functools.cache
def make_response_at(dtype_name: str):
    """``@ti.func response_at(kv, forces, u0, step, k, n) -> T``: eq. 19 without ``Δθ``."""
    real = DTYPES[np.dtype(dtype_name)]

    @ti.func
    def response_at(
        kv: ti.template(), forces: ti.template(), u0: ti.template(), step, k, n
    ) -> real:
        n_rows = kv.shape[0]
        n_taps = kv.shape[1]
        acc = ti.cast(0.0, real)
        for i in range(forces.shape[0]):
            u = u0[k, i] - step * ti.cast(n, ti.f64)
            if u >= 0.0 and u < ti.cast(n_rows - 1, ti.f64):
                g = ti.cast(ti.floor(u), ti.i32)
                f = ti.cast(u - ti.cast(g, ti.f64), real)
                jlim = ti.min(n + 1, n_taps)
                p0 = forces[i, 0]
                if f == 0.0:
                    for j in range(jlim):
                        acc += kv[g, j] * forces[i, n - j]
                    for j in range(jlim, n_taps):
                        acc += kv[g, j] * p0
                else:
                    e = ti.cast(1.0, real) - f
                    for j in range(jlim):
                        acc += (e * kv[g, j] + f * kv[g + 1, j]) * forces[i, n - j]
                    for j in range(jlim, n_taps):
                        acc += (e * kv[g, j] + f * kv[g + 1, j]) * p0
        return acc

    return response_at


@functools.cache
def history_kernel(dtype_name: str):
    """``@ti.kernel`` filling ``out[k, n]`` for steps ``n_first .. n_first + n_out − 1``."""
    real = DTYPES[np.dtype(dtype_name)]
    response_at = make_response_at(dtype_name)

    @ti.kernel
    def history(
        kv: ti.types.ndarray(dtype=real, ndim=2),
        forces: ti.types.ndarray(dtype=real, ndim=2),
        u0: ti.types.ndarray(dtype=ti.f64, ndim=2),
        step: ti.f64,
        scale: real,
        n_first: ti.i32,
        out: ti.types.ndarray(dtype=real, ndim=2),
    ):
        for k, m in ti.ndrange(out.shape[0], out.shape[1]):
            out[k, m] = scale * response_at(kv, forces, u0, step, k, n_first + m)

    return history


def check_operands(kv, forces, u0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Contiguous operands of one dtype (float32/float64); ``u0``: float64
    `[n_stations, n_axles]`."""
    kv = np.asarray(kv)
    if kv.dtype not in DTYPES:
        raise TypeError(f"kv dtype {kv.dtype}; allowed: float32, float64")
    kv = np.ascontiguousarray(kv)
    forces = np.ascontiguousarray(forces, dtype=kv.dtype)
    u0 = np.ascontiguousarray(u0, dtype=np.float64)
    if kv.ndim != 2 or forces.ndim != 2 or u0.ndim != 2:
        raise ValueError("kv, forces and u0 must be 2-D")
    if u0.shape[1] != forces.shape[0]:
        raise ValueError(f"u0 has {u0.shape[1]} axles, forces {forces.shape[0]}")
    return kv, forces, u0


def superpose_history(kv, forces, u0, step: float, scale: float, n_first: int, out) -> None:
    """Station histories of eq. 19 into the caller's ``out``.

    Parameters
    ----------
    kv : ndarray `[n_rows, n_taps]`
        ``K_V(ξ_0 + gΔξ, θ_j)``, float32 or float64.
    forces : ndarray `[n_axles, n_steps]`
        Loads in N, sampled every ``Δt``.
    u0 : ndarray `[n_stations, n_axles]`, float64
        Row index of each station relative to each axle at ``n = 0``.
    step : float
        ``VΔt/Δξ``, rows per time step.
    scale : float
        ``Δθ``.
    n_first : int
        Step of ``out[:, 0]``.
    out : ndarray `[n_stations, n_out]`, contiguous, of ``kv``'s dtype; written.
    """
    kv, forces, u0 = check_operands(kv, forces, u0)
    if out.dtype != kv.dtype or not out.flags.c_contiguous or out.shape[0] != u0.shape[0]:
        raise ValueError("out must be C-contiguous, of kv's dtype, with one row per station")
    if n_first < 0 or n_first + out.shape[1] > forces.shape[1]:
        raise ValueError("steps out of the range of forces")
    history_kernel(kv.dtype.name)(kv, forces, u0, float(step), float(scale), int(n_first), out)
