"""Static equilibrium of a vehicle on a level road (§4.1): the static wheel loads.

Displacements are measured from the unloaded geometry with every spring at zero force
(leaf springs on the mid line of their envelopes, ``F = (k_up + k_lo) / 2 * d``, as after
settling; air springs at their design height, pressure set by the levelling valve). The
weight is carried elastically, so the equilibrium is the solution of ``K q = W`` with
each element's static stiffness; an air spring's stiffness ``n p_abs A^2 / V`` depends on
its static load, so that solve is iterated.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from roadviz.errors import InputError
from roadviz.vehicle.system import P_ATM_PA, System


@dataclass(frozen=True)
class Statics:
    """The static state.

    Attributes
    ----------
    q_m : ndarray, `[n_q]`
        Coordinates at equilibrium (from the unloaded geometry).
    wheel_n : ndarray, `[n_axles]`
        Static tyre forces.
    ch_force_n, ch_deflection_m : ndarray, `[n_ch]`
        Force and deflection of each leaf-spring channel.
    air_force_n, air_stiffness_n_per_m : ndarray, `[n_air]`
    spring_force_n : ndarray, `[n_springs]`
        Static forces of the linear springs (those to ``ground`` are support loads).
    """

    q_m: np.ndarray
    wheel_n: np.ndarray
    ch_force_n: np.ndarray
    ch_deflection_m: np.ndarray
    air_force_n: np.ndarray
    air_stiffness_n_per_m: np.ndarray
    spring_force_n: np.ndarray


def static_stiffness(sys: System, k_air: np.ndarray) -> np.ndarray:
    """Stiffness matrix ``[n_q, n_q]`` with tyres, mid-line leaf and air springs."""
    k = sys.k_lin.copy()
    k[sys.tyre_q, sys.tyre_q] += sys.tyre_k
    k_mid = 0.5 * (sys.ch_k_up + sys.ch_k_lo)
    k += (sys.ch_g.T * k_mid) @ sys.ch_d
    k += (sys.air_d.T * k_air) @ sys.air_d
    return k


def solve_statics(sys: System, *, where: str) -> Statics:
    """Static equilibrium of ``sys``; refuses a vehicle that cannot stand on its tyres.

    Tyres, springs and leaf springs (mid line) are elastic; each air spring's static
    force is an unknown fixed by its levelling valve: zero mean deflection per group and
    equal pressures within a group.
    """
    nq, na = sys.n_q, sys.n_air
    k = static_stiffness(sys, np.zeros(na))
    a = np.zeros((nq + na, nq + na))
    b = np.zeros(nq + na)
    a[:nq, :nq] = k
    a[:nq, nq:] = sys.air_d.T
    b[:nq] = sys.gravity_n
    row = nq
    for g in np.unique(sys.air_group):
        members = np.flatnonzero(sys.air_group == g)
        a[row, :nq] = sys.air_d[members].sum(axis=0)
        row += 1
        for j in members[1:]:
            a[row, nq + j] = 1.0 / sys.air_area[j]
            a[row, nq + members[0]] = -1.0 / sys.air_area[members[0]]
            row += 1
    if np.linalg.cond(a) > 1e12:
        raise InputError(
            f"{where}: the vehicle has no static equilibrium (a body or axle is free to "
            f"move: {', '.join(sys.labels)}); allowed: every body and axle supported"
        )
    sol = np.linalg.solve(a, b)
    q, f_air = sol[:nq], sol[nq:]
    k_air = sys.air_index * (f_air + P_ATM_PA * sys.air_area) * sys.air_area / sys.air_volume
    wheel = -sys.tyre_k * q[sys.tyre_q]
    ch_defl = sys.ch_d @ q
    ch_force = 0.5 * (sys.ch_k_up + sys.ch_k_lo) * ch_defl
    spring_force = sys.spring_k * (sys.spring_d @ q)
    for name, arr in (("tyre", wheel), ("leaf spring", ch_force), ("air spring", f_air)):
        bad = np.flatnonzero(arr <= 0)
        if bad.size:
            raise InputError(
                f"{where}: {name} {bad[0]} carries {arr[bad[0]]:.4g} N at static equilibrium; "
                f"allowed: a vehicle whose {name}s carry its weight in compression"
            )
    return Statics(
        q_m=q,
        wheel_n=wheel,
        ch_force_n=ch_force,
        ch_deflection_m=ch_defl,
        air_force_n=f_air,
        air_stiffness_n_per_m=k_air,
        spring_force_n=spring_force,
    )
