"""Linearisation and natural modes (§4.3, Table 1).

The nonlinear elements are replaced by equivalent linear springs and dashpots about the
static state (§4.3):

* a leaf spring (or leveller channel) by its describing-function stiffness and an
  equivalent viscous dashpot dissipating the same energy per cycle,
  ``c_eq = W / (pi w A^2)``, for a sinusoidal deflection of the amplitude ``A`` and
  frequency ``w`` given in the vehicle file's ``[linearisation]`` table;
* an air spring by its tangent stiffness ``n p_abs A^2 / V`` at the static pressure;
* a tyre by its spring and damper, always in contact.

Eigenvalues of the first-order system come from :func:`scipy.linalg.eig`. For a pair
``lambda = -alpha +- i omega`` the natural frequency is ``omega_n = sqrt(omega^2 + alpha^2)``
and the damping ratio ``zeta = alpha / omega_n`` (Table 1, notes 1 and 2).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from roadviz.vehicle.leaf import describing_function


@dataclass(frozen=True)
class Mode:
    """One natural mode of the linearised vehicle (§4.3, Table 1).

    Attributes
    ----------
    frequency_hz : float
        ``omega_n / 2 pi``.
    damping_ratio : float
        ``zeta = alpha / omega_n``.
    description : str
        Which bodies move, in or out of phase.
    shape : ndarray of complex, `[n_q]`
        Eigenvector on the coordinates (``Vehicle.system.labels``), largest entry 1.
    """

    frequency_hz: float
    damping_ratio: float
    description: str
    shape: np.ndarray

    def as_dict(self) -> dict:
        return {
            "frequency_hz": self.frequency_hz,
            "damping_ratio": self.damping_ratio,
            "description": self.description,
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


def modes(vehicle) -> list[Mode]:
    """Natural modes of the linearised vehicle, highest frequency first (§4.3, Table 1).

    Oscillatory modes give one entry per complex pair; an overdamped (real) eigenvalue
    ``-alpha`` gives ``frequency_hz = alpha / 2 pi`` and ``damping_ratio = 1``.
    """
    m, c, k = linear_matrices(vehicle)
    n = m.shape[0]
    minv = np.diag(1.0 / np.diag(m))
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-minv @ k, -minv @ c]])
    lam, vec = scipy.linalg.eig(a)
    out = []
    for j in range(lam.size):
        ev = lam[j]
        if ev.imag < -1e-9 * abs(ev):
            continue
        wn = abs(ev)
        zeta = -ev.real / wn if wn > 0 else 1.0
        shape = vec[:n, j]
        shape = shape / shape[np.argmax(np.abs(shape))]
        out.append(
            Mode(
                frequency_hz=float(wn / (2 * np.pi)),
                damping_ratio=float(zeta),
                description=describe(vehicle, shape),
                shape=shape,
            )
        )
    out.sort(key=lambda md: -md.frequency_hz)
    return out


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
