"""Linearisation, natural modes and frequency response (§4.3, Table 1)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import scipy.linalg

from roadviz.road import sinusoid
from roadviz.vehicle import default_vehicle, load_vehicle, simulate, vehicle_path
from roadviz.vehicle.leaf import describing_function, force_path, tangent_stiffness
from roadviz.vehicle.modes import linear_matrices, state_matrix, wheel_force_response

TABLE1 = [
    (18.0, 0.28, ("axles bouncing in phase", "sprung mass stationary")),
    (9.8, 0.10, ("axles bouncing in antiphase", "load-leveller pitch")),
    (2.3, 0.03, ("sprung mass and axles bouncing in phase",)),
]


def test_default_tandem_reproduces_table1():
    modes = default_vehicle().modes()
    for f, zeta, words in TABLE1:
        m = min(modes, key=lambda md: abs(md.frequency_hz - f))
        assert m.frequency_hz == pytest.approx(f, rel=0.03)
        assert abs(m.damping_ratio - zeta) <= 0.03
        for w in words:
            assert w in m.description.lower()


def test_modes_follow_table1_definitions():
    """omega_n = |lambda|, zeta = alpha / omega_n for lambda = -alpha + i omega."""
    v = load_vehicle(vehicle_path("quarter-car"))
    s = v.system
    ms, mu = s.mass
    ks, cs = s.k_lin[0, 0], s.c_lin[0, 0]
    kt, ct = s.tyre_k[0], s.tyre_c[0]
    # characteristic polynomial of the two-mass system, by hand
    poly = np.polymul([ms, cs, ks], [mu, cs + ct, ks + kt]) - np.concatenate(
        [[0, 0], np.polymul([cs, ks], [cs, ks])]
    )
    lam = np.roots(poly)
    lam = lam[lam.imag > 0]
    expect = sorted(((abs(x) / (2 * np.pi), -x.real / abs(x)) for x in lam), reverse=True)
    got = [(m.frequency_hz, m.damping_ratio) for m in v.modes()]
    np.testing.assert_allclose(got, expect, rtol=1e-9)


def test_fancher_law_limits():
    # no hysteresis band: a linear spring, no loop
    k, w = describing_function(1e6, 1e6, 1e-3, 0.05, 2e-3)
    assert k == pytest.approx(1e6, rel=1e-9) and w == pytest.approx(0.0, abs=1e-9)
    # amplitude >> beta: the loop fills the envelope parallelogram, area (k_up-k_lo) 2A d_s
    ku, kl, ds, a = 0.74e6, 0.52e6, 0.075, 0.02
    _, w = describing_function(ku, kl, 1e-4, ds, a)
    assert w == pytest.approx((ku - kl) * 2 * a * ds, rel=0.02)
    # the exact incremental map agrees with the rate law integrated finely
    d = 0.075 + 0.003 * np.sin(np.linspace(0, 4 * np.pi, 40001))
    f = force_path(d, 0.63e6 * 0.075, ku, kl, 1.25e-3)
    df = tangent_stiffness(f[:-1], d[:-1], np.diff(d), ku, kl, 1.25e-3) * np.diff(d)
    np.testing.assert_allclose(f[0] + np.cumsum(df), f[1:], rtol=1e-4)  # Euler vs exact
    assert np.all(f >= kl * d - 1e-6) and np.all(f <= ku * d + 1e-6)


def _steady_fit(sim, omega, axle, window_s):
    t = sim.t_s
    keep = t >= t[-1] - window_s
    a = np.column_stack([np.sin(omega * t[keep]), np.cos(omega * t[keep]), np.ones(keep.sum())])
    coef, *_ = np.linalg.lstsq(a, sim.forces_n[axle, keep], rcond=None)
    return coef[0], coef[1]


def _sine_run(vehicle, f_hz, *, speed=20.0, amp=1e-3, duration_s=6.0):
    lam = speed / f_hz
    length = speed * duration_s + 3.0
    dx = min(lam / 200.0, 0.01)
    prof = sinusoid(length_m=length, dx_m=dx, amplitude_m=amp, wavelength_m=lam)
    sim = simulate(vehicle, prof, speed, dt_s=1e-3)
    lc = vehicle.tyre_contact_length_m
    x = np.pi * lc / lam
    envelope = np.where(x > 0, np.sin(x) / np.where(x > 0, x, 1.0), 1.0)
    return sim, lam, envelope


@pytest.mark.parametrize("f_hz", [0.8, 1.3, 4.0, 10.8, 20.0])
def test_linear_quarter_car_against_closed_form(f_hz):
    v = load_vehicle(vehicle_path("quarter-car"))
    s = v.system
    ms, mu = s.mass
    w = 2 * np.pi * f_hz
    ks = s.k_lin[0, 0] + 1j * w * s.c_lin[0, 0]
    kt = s.tyre_k[0] + 1j * w * s.tyre_c[0]
    zu = kt * (ks - w**2 * ms) / ((ks - w**2 * ms) * (ks + kt - w**2 * mu) - ks**2)
    h = kt * (1 - zu)  # tyre force per unit road amplitude
    sim, lam, env = _sine_run(v, f_hz, duration_s=8.0)
    amp = 1e-3 * env[0]
    phase = 2 * np.pi * (sim.x_ref0_m + v.axle_offsets_m[0]) / lam
    hc = h * np.exp(1j * phase)
    a, b = _steady_fit(sim, w, 0, 3.0)
    np.testing.assert_allclose([a, b], [amp * hc.real, amp * hc.imag], atol=2e-3 * amp * abs(h))


def _modal_wheel_force_response(vehicle, omega, delays_s):
    """Tyre-force amplitudes `[n_axles]` by modal superposition from the eigen-analysis:
    ``X(i w) = sum_r phi_r psi_r^T b / (i w - lambda_r)`` with the right and left
    eigenvectors of the state matrix (``psi_r^T phi_r = 1``) and ``b = [0; M^-1 f]``."""
    a = state_matrix(vehicle)
    lam, left, right = scipy.linalg.eig(a, left=True, right=True)
    m, _, _ = linear_matrices(vehicle)
    sys = vehicle.system
    n = sys.n_q
    r = np.exp(-1j * omega * np.asarray(delays_s, dtype=float))
    ktc = sys.tyre_k + 1j * omega * sys.tyre_c
    f = np.zeros(n, dtype=complex)
    np.add.at(f, sys.tyre_q, ktc * r)
    b = np.concatenate([np.zeros(n), f / np.diag(m)])
    x = np.zeros(2 * n, dtype=complex)
    for j in range(lam.size):
        psi = left[:, j].conj()
        psi = psi / (psi @ right[:, j])
        x += right[:, j] * (psi @ b) / (1j * omega - lam[j])
    return ktc * (r - x[sys.tyre_q]), lam


@pytest.mark.parametrize("f_hz", [2.3, 6.0, 9.8, 18.0])
def test_linearised_tandem_against_its_eigen_analysis(f_hz):
    """Small sine inputs: the time simulation of the linearised tandem against the modal
    superposition of its eigenvectors (the eigen-analysis that gives its modes), and that
    against a direct solve of ``(K - w^2 M + i w C) z = f``."""
    v = default_vehicle().linearised()
    assert v.system.n_ch == 0
    sim, lam, env = _sine_run(v, f_hz, amp=5e-4, duration_s=16.0)
    w = 2 * np.pi * f_hz
    delays = -(sim.x_ref0_m + v.axle_offsets_m) / 20.0
    h_modal, eig = _modal_wheel_force_response(v, w, delays)
    # the modes reported are these eigenvalues
    osc = eig[eig.imag > 0]
    got = sorted(md.frequency_hz for md in v.modes())
    np.testing.assert_allclose(got, sorted(np.abs(osc) / (2 * np.pi)), rtol=1e-10)
    np.testing.assert_allclose(h_modal, wheel_force_response(v, w, delays), rtol=1e-8)
    for i in range(v.n_axles):
        a, b = _steady_fit(sim, w, i, 4.0)
        expect = 5e-4 * env[i] * h_modal[i]
        assert abs((a + 1j * b) - expect) <= 5e-3 * abs(expect)


def test_antiphase_mode_is_the_axles_on_their_tyres():
    """With equal arms, equal axles and equal tyres the leveller turns so that the channel
    deflection ``d_c`` stays zero when the axles bounce in antiphase: the leaf springs and
    the sprung mass stay still and each axle vibrates on its tyre alone, so this mode is
    exactly ``sqrt(k_t / m_u) / 2 pi`` with ``zeta = c_t / (2 sqrt(k_t m_u))`` (checked
    here to round-off, not assumed)."""
    full = default_vehicle()
    sys = full.system
    mu = sys.mass[sys.tyre_q]
    assert mu[0] == mu[1] and sys.tyre_k[0] == sys.tyre_k[1] and sys.tyre_c[0] == sys.tyre_c[1]
    kt, ct, m_u = sys.tyre_k[0], sys.tyre_c[0], mu[0]
    mode = min(full.modes(), key=lambda md: abs(md.frequency_hz - 9.8))
    assert mode.frequency_hz == pytest.approx(np.sqrt(kt / m_u) / (2 * np.pi), rel=1e-9)
    assert mode.damping_ratio == pytest.approx(ct / (2 * np.sqrt(kt * m_u)), rel=1e-9)
    shape = mode.shape
    body = [i for i, lab in enumerate(sys.labels) if lab.startswith("sprung_mass")]
    assert np.abs(shape[body]).max() < 1e-9
    assert shape[sys.tyre_q[0]] == pytest.approx(-shape[sys.tyre_q[1]], rel=1e-9)
    # the leaf-spring channel is undeflected: no leaf force, whatever its linearisation
    assert abs(sys.ch_d[0] @ shape) < 1e-9
    # so the frequency and damping ratio do not depend on the leaf linearisation at all
    other = replace(full, linearisation={"amplitude_m": 1e-3, "frequency_hz": 3.0})
    again = min(other.modes(), key=lambda md: abs(md.frequency_hz - 9.8))
    assert again.frequency_hz == pytest.approx(mode.frequency_hz, rel=1e-9)
    assert again.damping_ratio == pytest.approx(mode.damping_ratio, rel=1e-9)


def test_overdamped_eigenvalues_are_reported_as_such(tmp_path):
    """A quarter car with a very stiff damper has real eigenvalues: they are listed after
    the oscillatory modes as overdamped, with their decay rate, not as modes with zeta 1."""
    text = vehicle_path("quarter-car").read_text().replace("value = 25.0e3", "value = 400.0e3")
    p = tmp_path / "overdamped.toml"
    p.write_text(text)
    v = load_vehicle(p)
    modes = v.modes()
    lam = scipy.linalg.eigvals(state_matrix(v))
    real = np.sort(-lam[np.abs(lam.imag) < 1e-9 * np.abs(lam)].real)[::-1]
    over = [md for md in modes if md.overdamped]
    assert real.size >= 1 and len(over) == real.size
    assert modes[-len(over) :] == over  # listed last
    np.testing.assert_allclose([md.decay_rate_per_s for md in over], real, rtol=1e-9)
    for md in over:
        assert np.isnan(md.frequency_hz) and np.isnan(md.damping_ratio)
        assert md.description.startswith("Overdamped")
        d = md.as_dict()
        assert d["overdamped"] is True and d["frequency_hz"] is None and d["damping_ratio"] is None
    for md in modes:
        if not md.overdamped:
            assert 0 < md.damping_ratio < 1


def test_linearisation_bounds_guard_the_modes_too():
    from roadviz.errors import InputError

    v = replace(default_vehicle(), linearisation={"amplitude_m": 2.5e-3, "frequency_hz": 500.0})
    with pytest.raises(InputError, match="frequency_hz = 500; allowed: 0.1 to 100"):
        v.modes()
