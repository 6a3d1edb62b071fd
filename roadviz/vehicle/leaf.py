"""Fancher's hysteretic leaf-spring law (§4.1 "nonlinear leaf spring elements").

The spring force ``F`` (compression positive) relaxes exponentially, over a deflection
length ``beta``, towards the upper envelope ``k_up * d`` while the deflection ``d``
increases (loading) and towards the lower envelope ``k_lo * d`` while it decreases
(unloading). Written as a rate law,

    dF/dd = k_up + (k_up d - F) / beta      (loading,   dd > 0)
    dF/dd = k_lo + (F - k_lo d) / beta      (unloading, dd < 0)

so ``dF/dt = k_t(F, d, sign(dd/dt)) dd/dt``. For straight envelopes the law integrates
exactly over any monotone increment, ``F1 = env(d1) + (F0 - env(d0)) exp(-|d1 - d0| / beta)``,
which :func:`force_path` uses. With ``k_up == k_lo`` and ``F = k d`` the spring is linear.

Linearisation (§4.3, "equivalent linear springs and dashpots"): :func:`describing_function`
drives the spring round its steady loop ``d = d_s + A sin(theta)`` about its static
deflection and returns the first-harmonic (describing-function) stiffness and
the energy of one steady loop; the equivalent viscous dashpot at circular frequency ``w`` is
``c_eq = W / (pi w A^2)`` (equal energy per cycle).
"""

from __future__ import annotations

import numpy as np


def tangent_stiffness(force_n, deflection_m, rate, k_up, k_lo, beta_m):
    """``dF/dd`` of the law for the direction of ``rate`` (arrays broadcast)."""
    load = k_up + (k_up * deflection_m - force_n) / beta_m
    unload = k_lo + (force_n - k_lo * deflection_m) / beta_m
    return np.where(rate >= 0.0, load, unload)


def force_path(deflection_m, force0_n, k_up, k_lo, beta_m):
    """Force along a sampled deflection path, exact for each monotone increment.

    Parameters
    ----------
    deflection_m : array_like, `[n]`
        Absolute deflection history (m).
    force0_n : float
        Force at the first sample (N), between the envelopes.

    Returns
    -------
    ndarray, `[n]`
    """
    d = np.asarray(deflection_m, dtype=float)
    out = np.empty_like(d)
    f = float(force0_n)
    out[0] = f
    for i in range(1, d.size):
        step = d[i] - d[i - 1]
        k = k_up if step >= 0 else k_lo
        f = k * d[i] + (f - k * d[i - 1]) * np.exp(-abs(step) / beta_m)
        out[i] = f
    return out


def steady_loop_start(k_up, k_lo, beta_m, d_lo, d_hi):
    """Force at the lower turning point ``d_lo`` of the steady loop between ``d_lo`` and
    ``d_hi`` (closed form).

    Loading from ``(d_lo, F_lo)`` relaxes towards ``k_up d`` and unloading from
    ``(d_hi, F_hi)`` towards ``k_lo d``; with ``E = exp(-(d_hi - d_lo) / beta)`` the loop
    closes when ``F_lo - k_up d_lo = (k_up - k_lo) (E d_hi - d_lo) / (1 - E^2)``.
    """
    e = np.exp(-(d_hi - d_lo) / beta_m)
    return k_up * d_lo + (k_up - k_lo) * (e * d_hi - d_lo) / (1.0 - e * e)


def describing_function(k_up, k_lo, beta_m, static_deflection_m, amplitude_m, *, n=2000):
    """Equivalent stiffness and loop energy at a deflection amplitude (§4.3).

    The spring is taken round its steady loop ``d = d_s + A sin(theta)`` (started at the
    loop's lower turning point with the closed-form force of :func:`steady_loop_start`,
    so no start-up cycles are needed whatever ``beta / A``), sampled at ``n`` points.

    Parameters
    ----------
    k_up, k_lo : float
        Envelope slopes (N/m).
    beta_m : float
        Relaxation length (m).
    static_deflection_m : float
        Deflection at the static state ``d_s``.
    amplitude_m : float
        Amplitude ``A`` of the sinusoidal deflection (m).

    Returns
    -------
    k_eq_n_per_m : float
        First-harmonic in-phase force over ``A``.
    loop_energy_j : float
        Energy dissipated in one steady cycle (the loop area).
    """
    theta = np.linspace(-0.5 * np.pi, 1.5 * np.pi, n + 1)
    d = static_deflection_m + amplitude_m * np.sin(theta)
    f0 = steady_loop_start(
        k_up, k_lo, beta_m, static_deflection_m - amplitude_m, static_deflection_m + amplitude_m
    )
    f = force_path(d, f0, k_up, k_lo, beta_m)
    k_eq = np.trapezoid(f * np.sin(theta), theta) / (np.pi * amplitude_m)
    energy = np.trapezoid(f, d)
    return float(k_eq), float(abs(energy))
