"""International Roughness Index (ASTM E1926): the golden quarter car at 80 km/h.

The reference quarter car, with parameters per unit sprung mass (ASTM E1926, Sayers 1995),
``k1 = 653 s⁻²`` (tyre), ``k2 = 63.3 s⁻²`` (suspension), ``c = 6.0 s⁻¹``, ``μ = 0.15``::

    ẍs = -k2 (zs - zu) - c (żs - żu)
    μ ẍu = k2 (zs - zu) + c (żs - żu) - k1 (zu - y)

runs at ``V = 80 km/h`` over the profile ``y(x)``. As in E1926 the input is the slope of the
profile smoothed by a 250 mm moving average (when the spacing is finer than 250 mm; ``k =
round(0.25/dx)`` samples), ``s_i = (y[i+k] - y[i]) / (k dx)``, held constant over each step
``dt = dx / V``; the state (slopes ``dzs/dx``, their time derivatives, ``dzu/dx`` and its
derivative) advances by the exact state-transition matrices ``S = e^{A dt}`` and
``P = A⁻¹ (S - I) B``; the rectified slope ``|z1 - z3|`` averaged over the profile is the
IRI (m/m, reported in m/km). The state starts at ``z1 = z3 = (y[i11] - y[0]) / 11 m``
with ``i11 = round(11 m / dx)``, ``z2 = z4 = 0`` (E1926's 11 m initialisation, as in its
listing: the nearest sample to 11 m, divided by exactly 11 m).

The spacing must be at most :data:`MAX_DX_M` (0.305 m): E1926 (and the E950 profiler
classes it relies on) computes IRI from profiles sampled at 300 mm or finer; 0.305 m also
admits the 1 ft (0.3048 m) spacing of US profilers. Coarser profiles are refused with an
:class:`~roadviz.errors.InputError` rather than given an IRI the standard does not define.

For speed the recursion is diagonalised: with ``S = V Λ V⁻¹`` each mode is a first-order
recursion ``w[i+1] = λ w[i] + g s[i]`` run by :func:`scipy.signal.lfilter` (four complex
one-pole filters instead of a Python loop over millions of steps).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
import scipy.linalg
import scipy.signal

from roadviz.errors import InputError
from roadviz.params import require_positive
from roadviz.road.profile import Profile

#: Golden car, per unit sprung mass (ASTM E1926).
K1_PER_S2 = 653.0
K2_PER_S2 = 63.3
C_PER_S = 6.0
MU = 0.15
#: Reference speed, 80 km/h.
SPEED_MPS = 80.0 / 3.6
#: Moving-average base length applied when the spacing is finer (m).
BASE_LENGTH_M = 0.25
#: Length over which the initial slope is taken (m).
INIT_LENGTH_M = 11.0
#: Coarsest sample spacing accepted (m): E1926's 300 mm, with room for 1 ft (0.3048 m).
MAX_DX_M = 0.305


def golden_car() -> tuple[np.ndarray, np.ndarray]:
    """State matrices ``(A [4, 4], B [4])`` of the golden car, state ``(zs, żs, zu, żu)``.

    The same ``A, B`` describe the slope form (input slope, states the x-derivatives),
    since the system is linear and time-invariant.
    """
    k1, k2, c, mu = K1_PER_S2, K2_PER_S2, C_PER_S, MU
    A = np.array(
        [
            [0.0, 1.0, 0.0, 0.0],
            [-k2, -c, k2, c],
            [0.0, 0.0, 0.0, 1.0],
            [k2 / mu, c / mu, -(k1 + k2) / mu, -c / mu],
        ]
    )
    B = np.array([0.0, 0.0, 0.0, k1 / mu])
    return A, B


@lru_cache(maxsize=64)
def transition(dx_m: float) -> tuple[np.ndarray, np.ndarray]:
    """E1926's ``S = e^{A dt}`` `[4, 4]` and ``P = A⁻¹ (S - I) B`` `[4]`, ``dt = dx / V``."""
    A, B = golden_car()
    S = scipy.linalg.expm(A * (dx_m / SPEED_MPS))
    P = np.linalg.solve(A, (S - np.eye(4)) @ B)
    return S, P


def _smoothing_samples(dx_m: float) -> int:
    return max(1, int(round(BASE_LENGTH_M / dx_m)))


def _name(profile: Profile) -> str:
    pv = profile.provenance
    return pv.source if pv.kind == "measured" and pv.source else f"profile {pv.spec or pv.kind}"


def _inputs(profile: Profile) -> tuple[np.ndarray, np.ndarray, int]:
    """Smoothed slopes `[n - k]`, initial state `[4]`, and ``k``."""
    dx = profile.dx_m
    n = profile.n
    name = _name(profile)
    if dx > MAX_DX_M:
        read = profile.provenance.get("spacing_read_m")
        how = f" (resampled from spacings {read[0]:g} to {read[1]:g} m)" if read else ""
        raise InputError(
            f"{name}: sample spacing {dx:g} m{how} is too coarse for IRI; ASTM E1926 needs "
            f"a spacing in (0, {MAX_DX_M:g}] m"
        )
    i11 = int(round(INIT_LENGTH_M / dx))
    if i11 > n - 1 or profile.length_m < INIT_LENGTH_M - 1e-9 * dx:
        raise InputError(
            f"{name}: {profile.length_m:g} m ({n} points at {dx:g} m) is too short for IRI; "
            f"ASTM E1926 needs at least {INIT_LENGTH_M:g} m for its initialisation"
        )
    k = _smoothing_samples(dx)
    y = profile.z_m - profile.z_m[0]
    slopes = (y[k:] - y[:-k]) / (k * dx)
    s0 = (y[i11] - y[0]) / INIT_LENGTH_M  # E1926: Z1 = (Y(I11) - Y(1)) / 11
    return slopes, np.array([s0, 0.0, s0, 0.0]), k


def rectified_slope(profile: Profile) -> tuple[np.ndarray, np.ndarray]:
    """The golden car's rectified slope ``|z1 - z3|`` after each step.

    Returns
    -------
    x_m : ndarray, `[n - k]`
        Centre of each step of the smoothed profile (m).
    rs : ndarray, `[n - k]`
        Rectified suspension slope (m/m) at the end of each step.
    """
    slopes, z0, k = _inputs(profile)
    S, P = transition(profile.dx_m)
    lam, V = np.linalg.eig(S)
    Vinv = np.linalg.inv(V)
    g = Vinv @ P
    w0 = Vinv @ z0
    c = np.array([1.0, 0.0, -1.0, 0.0]) @ V
    u = slopes.astype(np.complex128)
    out = np.zeros(slopes.size)
    for j in range(4):
        y = scipy.signal.lfilter([g[j]], [1.0, -lam[j]], u, zi=[lam[j] * w0[j]])[0]
        out += (c[j] * y).real
    x = profile.x0_m + (np.arange(slopes.size) + 0.5 * k) * profile.dx_m
    return x, np.abs(out)


def iri(profile: Profile) -> float:
    """IRI of the whole profile (m/km), ASTM E1926.

    Parameters
    ----------
    profile : Profile
        At least 11 m long. Absolute elevations are fine (only slopes enter).

    Returns
    -------
    float
        Average rectified slope of the golden car at 80 km/h, in m/km.
    """
    _, rs = rectified_slope(profile)
    return float(rs.mean() * 1e3)


def segment_edges_m(profile: Profile, segment_m: float) -> np.ndarray:
    """Edges `[n_segments + 1]` (m) of consecutive segments from ``x0_m``; the last segment
    ends at the end of the profile and may be shorter than ``segment_m`` (a ``segment_m`` at
    least the profile's length gives one segment, the whole profile). An edge within
    ``1e-6 dx`` of the end is taken as the end."""
    L = require_positive("segment_m", segment_m, where="IRI segments")
    if L < profile.dx_m:
        raise InputError(f"IRI segment_m = {L:g} is shorter than the spacing {profile.dx_m:g} m")
    tol = 1e-6 * profile.dx_m  # an edge this close to the end is the end
    n_full = int(math.floor((profile.length_m + tol) / L))
    edges = profile.x0_m + L * np.arange(n_full + 1, dtype=np.float64)
    if profile.x_end_m - edges[-1] > tol:
        edges = np.append(edges, profile.x_end_m)  # shorter last segment (or the only one)
    else:
        edges[-1] = profile.x_end_m
    return edges


def iri_segments(profile: Profile, segment_m: float) -> np.ndarray:
    """IRI (m/km) of consecutive segments of ``segment_m`` (ASTM E1926 segment reporting).

    The car runs once over the whole profile (initialised at its start), and each
    segment's IRI is the mean rectified slope of the steps centred in it; the edges are
    :func:`segment_edges_m` (a shorter last segment covers the remainder).

    Returns
    -------
    ndarray, `[n_segments]`
    """
    edges = segment_edges_m(profile, segment_m)
    x, rs = rectified_slope(profile)
    idx = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, edges.size - 2)
    sums = np.bincount(idx, weights=rs, minlength=edges.size - 1)
    counts = np.bincount(idx, minlength=edges.size - 1)
    with np.errstate(invalid="ignore"):
        out = np.where(counts > 0, sums / np.maximum(counts, 1), np.nan) * 1e3
    return out
