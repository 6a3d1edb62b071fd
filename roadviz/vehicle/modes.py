"""Linearisation and natural modes (§4.3, Table 1).

The nonlinear elements are replaced by equivalent linear springs and dashpots about the
static state (§4.3):

* a leaf spring (or leveller channel) by its describing-function stiffness and an
  equivalent viscous dashpot dissipating the same energy per cycle,
  ``c_eq = W / (pi w A^2)``, for a sinusoidal deflection of the amplitude ``A`` and
  frequency ``w`` given in the vehicle file's ``[linearisation]`` table;
* an air spring by its tangent stiffness ``n p_abs A^2 / V`` at the static pressure;
* a tyre by its spring and damper, always in contact.

Eigenvalues of the first-order system (:func:`state_matrix`) come from
:func:`scipy.linalg.eig`. For a pair ``lambda = -alpha +- i omega`` the natural frequency is
``omega_n = sqrt(omega^2 + alpha^2)`` and the damping ratio ``zeta = alpha / omega_n``
(Table 1, notes 1 and 2). A real eigenvalue ``-alpha`` is not a vibration: it is reported
as *overdamped*, with its decay rate ``alpha`` (1/s) and no frequency or damping ratio.

Limitation (one linearisation frequency for all modes): the leaf springs are linearised
at the single frequency of ``[linearisation]`` (18 Hz for ``tandem-leaf``, the axle-hop
mode). Interleaf friction is rate-independent, so the loop energy ``W`` does not depend
on frequency and ``c_eq = W / (pi w A^2)`` falls as ``1 / w``: modes below that frequency
get too little leaf-spring damping. For ``tandem-leaf``, linearising each mode at its own
frequency (iterated to consistency) leaves the 18.0 Hz and 9.8 Hz modes unchanged (the
first is at the linearisation frequency, in the second the leveller keeps the leaf
springs undeflected) but raises the 2.3 Hz mode's damping ratio from 0.03 to about 0.09
and the 1.7 Hz pitch mode's from 0.03 to about 0.04. Table 1 is reproduced with the single
frequency; the time simulation does not linearise and is not affected.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from roadviz.errors import InputError
from roadviz.vehicle.elements import LINEARISATION_BOUNDS
from roadviz.vehicle.leaf import describing_function


@dataclass(frozen=True)
class Mode:
    """One natural mode of the linearised vehicle (§4.3, Table 1).

    Attributes
    ----------
    frequency_hz : float
        ``omega_n / 2 pi``; NaN for an overdamped (real) eigenvalue.
    damping_ratio : float
        ``zeta = alpha / omega_n``; NaN for an overdamped eigenvalue.
    description : str
        Which bodies move, in or out of phase.
    shape : ndarray of complex, `[n_q]`
        Eigenvector on the coordinates (``Vehicle.system.labels``), largest entry 1.
    overdamped : bool
        True for a real eigenvalue ``-alpha`` (no oscillation).
    decay_rate_per_s : float
        ``alpha = -Re(lambda)`` (1/s), for every eigenvalue.
    """

    frequency_hz: float
    damping_ratio: float
    description: str
    shape: np.ndarray
    overdamped: bool = False
    decay_rate_per_s: float = 0.0

    def as_dict(self) -> dict:
        """``frequency_hz``, ``damping_ratio`` (both None when overdamped), ``description``,
        ``overdamped`` and ``decay_rate_per_s``."""
        return {
            "frequency_hz": None if self.overdamped else self.frequency_hz,
            "damping_ratio": None if self.overdamped else self.damping_ratio,
            "description": self.description,
            "overdamped": self.overdamped,
            "decay_rate_per_s": self.decay_rate_per_s,
        }


def equivalent_linear(vehicle):
    """Equivalent stiffness and damping of the channels and air springs (§4.3).

    Returns
    -------
    k_eq, c_eq : ndarray, `[n_ch]`
        Per leaf-spring channel (N/m, N s/m).
    k_air : ndarray, `[n_air]`
    """
    sys, st = vehicle.system, vehicle.statics
    for key, (lo, hi) in LINEARISATION_BOUNDS.items():
        val = vehicle.linearisation[key]
        if not lo <= val <= hi:
            raise InputError(
                f"{vehicle.path or vehicle.name}: linearisation {key} = {val:g}; "
                f"allowed: {lo:g} to {hi:g}"
            )
    amp = vehicle.linearisation["amplitude_m"]
    w = 2.0 * np.pi * vehicle.linearisation["frequency_hz"]
    k_eq, c_eq = np.zeros(sys.n_ch), np.zeros(sys.n_ch)
    for i in range(sys.n_ch):
        k, energy = describing_function(
            sys.ch_k_up[i], sys.ch_k_lo[i], sys.ch_beta[i], st.ch_deflection_m[i], amp
        )
        k_eq[i] = k
        c_eq[i] = energy / (np.pi * w * amp**2)
    return k_eq, c_eq, st.air_stiffness_n_per_m.copy()


def linear_matrices(vehicle):
    """Mass, damping and stiffness matrices ``[n_q, n_q]`` of the linearised model."""
    lin = (
        vehicle.linearised().system
        if vehicle.system.n_ch or vehicle.system.n_air
        else vehicle.system
    )
    m = np.diag(lin.mass)
    c = lin.c_lin.copy()
    k = lin.k_lin.copy()
    c[lin.tyre_q, lin.tyre_q] += lin.tyre_c
    k[lin.tyre_q, lin.tyre_q] += lin.tyre_k
    return m, c, k


def wheel_force_response(vehicle, omega_rad_s: float, delays_s) -> np.ndarray:
    """Complex tyre-force amplitudes `[n_axles]` of the linearised model for road inputs
    ``r_i(t) = exp(i omega (t - delays_s[i]))`` under the tyres (N per m)."""
    m, c, k = linear_matrices(vehicle)
    sys = vehicle.system
    w = omega_rad_s
    r = np.exp(-1j * w * np.asarray(delays_s, dtype=float))
    ktc = sys.tyre_k + 1j * w * sys.tyre_c
    f = np.zeros(sys.n_q, dtype=complex)
    np.add.at(f, sys.tyre_q, ktc * r)
    z = np.linalg.solve(-(w**2) * m + 1j * w * c + k, f)
    return ktc * (r - z[sys.tyre_q])


def state_matrix(vehicle) -> np.ndarray:
    """First-order system matrix ``A`` `[2 n_q, 2 n_q]` of the linearised vehicle,
    ``d/dt [q; q'] = A [q; q'] + [0; M^-1 f]``, whose eigenvalues :func:`modes` reports."""
    m, c, k = linear_matrices(vehicle)
    n = m.shape[0]
    minv = np.diag(1.0 / np.diag(m))
    return np.block([[np.zeros((n, n)), np.eye(n)], [-minv @ k, -minv @ c]])


def modes(vehicle) -> list[Mode]:
    """Natural modes of the linearised vehicle (§4.3, Table 1).

    Oscillatory modes give one entry per complex pair, highest frequency first; they are
    followed by the overdamped (real) eigenvalues ``-alpha``, fastest decay first, each
    with ``overdamped = True``, its ``decay_rate_per_s`` and NaN frequency and damping.
    """
    n = vehicle.system.n_q
    lam, vec = scipy.linalg.eig(state_matrix(vehicle))
    out = []
    for j in range(lam.size):
        ev = lam[j]
        real = abs(ev.imag) <= 1e-9 * abs(ev)
        if not real and ev.imag < 0:
            continue
        shape = vec[:n, j]
        shape = shape / shape[np.argmax(np.abs(shape))]
        wn = abs(ev)
        words = describe(vehicle, shape)
        out.append(
            Mode(
                frequency_hz=float("nan") if real else float(wn / (2 * np.pi)),
                damping_ratio=float("nan") if real else float(-ev.real / wn),
                description=f"Overdamped: {words[0].lower()}{words[1:]}" if real else words,
                shape=shape,
                overdamped=bool(real),
                decay_rate_per_s=float(-ev.real),
            )
        )
    out.sort(
        key=lambda md: (md.overdamped, -(md.decay_rate_per_s if md.overdamped else md.frequency_hz))
    )
    return out


def linearisation_note(vehicle) -> str:
    """One line stating how the vehicle's hysteretic springs were linearised and the
    limitation of a single linearisation frequency (see the module docstring); empty for
    a vehicle without leaf springs."""
    if not vehicle.system.n_ch:
        return ""
    lin = vehicle.linearisation
    return (
        f"note: leaf springs linearised at one amplitude and frequency for all modes "
        f"({lin['amplitude_m'] * 1e3:g} mm, {lin['frequency_hz']:g} Hz); friction "
        f"hysteresis is rate-independent, so modes below {lin['frequency_hz']:g} Hz get "
        f"too little leaf damping (c_eq = W / (pi w A^2) taken at the higher w)"
    )


def describe(vehicle, shape: np.ndarray, *, threshold: float = 0.2) -> str:
    """Words for a mode shape: which bodies move, in or out of phase (Table 1 style).

    Each member's displacement is its largest complex amplitude over its attachment
    points; a member moves when that is at least ``threshold`` of the largest.
    """
    members = vehicle.system.members
    amp = {}
    for name, rows in members:
        vals = rows @ shape
        amp[name] = vals[np.argmax(np.abs(vals))]
    big = max(abs(v) for v in amp.values())
    moving = {k: v for k, v in amp.items() if abs(v) >= threshold * big}
    axles = [a for a in vehicle.axle_names if a in moving]
    bodies = [b for b, _ in members if b in moving and b not in vehicle.axle_names]
    levs = [b for b in bodies if b.startswith("leveller ")]
    bodies = [b for b in bodies if b not in levs]
    still = [
        b
        for b, _ in members
        if b not in moving and b not in vehicle.axle_names and not b.startswith("leveller ")
    ]
    n_bodies = sum(
        1 for b, _ in members if b not in vehicle.axle_names and not b.startswith("leveller ")
    )

    def body_word(b):
        return "sprung mass" if n_bodies == 1 else b

    def phase(u, v):
        return "in phase" if (u * np.conj(v)).real >= 0 else "in antiphase"

    parts = []
    if bodies and axles:
        ref = amp[bodies[0]]
        if all(phase(ref, amp[a]) == "in phase" for a in axles):
            who = " and ".join([*map(body_word, bodies), "axles" if len(axles) > 1 else "axle"])
            parts.append(f"{who} bouncing in phase")
        else:
            parts.append(
                f"{', '.join(map(body_word, bodies))} and "
                f"{'axles' if len(axles) > 1 else 'axle'} bouncing in antiphase"
            )
    elif axles:
        if len(axles) == 1:
            parts.append("axle bouncing")
        else:
            ph = phase(amp[axles[0]], amp[axles[1]])
            parts.append(f"axles bouncing {ph}")
    elif bodies:
        parts.append(f"{', '.join(map(body_word, bodies))} bouncing and pitching")
    parts.extend("load-leveller pitch" for _ in levs)
    if axles and still:
        parts.append(f"{', '.join(map(body_word, still))} stationary")
    text = ", ".join(parts) if parts else "no motion"
    return text[0].upper() + text[1:]
