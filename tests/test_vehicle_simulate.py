"""Time simulation of the wheel forces (§4.1, §5): statics, accuracy, energy, lift-off."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from roadviz.errors import InputError
from roadviz.road import flat, from_spec, sinusoid, step
from roadviz.vehicle import (
    default_vehicle,
    envelope,
    load_vehicle,
    simulate,
    simulate_many,
    vehicle_path,
)
from roadviz.vehicle.simulate import initial_state, integrate, make_rhs, prepare
from roadviz.vehicle.statics import static_stiffness

TANDEM = vehicle_path("tandem-leaf").read_text()


@pytest.fixture(scope="module")
def tandem():
    return default_vehicle()


def test_flat_road_stays_static(tandem):
    sim = simulate(tandem, flat(length_m=60.0, dx_m=0.1), 15.0, dt_s=0.01)
    np.testing.assert_allclose(
        sim.forces_n, sim.static_n[:, None] * np.ones_like(sim.forces_n), rtol=1e-12
    )
    assert sim.liftoff == ()
    np.testing.assert_allclose(sim.dlc(), 0.0, atol=1e-12)


def test_time_grid_and_positions(tandem):
    prof = from_spec("paper-1", length_m=80.0, dx_m=0.05, seed=2)
    sim = simulate(tandem, prof, 20.0, dt_s=0.004)
    np.testing.assert_allclose(sim.t_s, 0.004 * np.arange(sim.t_s.size))
    assert sim.forces_n.shape == (2, sim.t_s.size)
    lc = tandem.tyre_contact_length_m
    rear_patch = sim.x_ref0_m + tandem.axle_offsets_m.min() - lc[1] / 2
    assert rear_patch == pytest.approx(prof.x0_m)
    lead_end = sim.axle_x_m()[0, -1] + lc[0] / 2
    assert prof.x_end_m - 20.0 * 0.004 <= lead_end <= prof.x_end_m + 1e-9
    # a profile stand-in with just x0_m, dx_m, z_m gives the same run
    stand_in = SimpleNamespace(x0_m=prof.x0_m, dx_m=prof.dx_m, z_m=np.asarray(prof.z_m))
    np.testing.assert_array_equal(
        simulate(tandem, stand_in, 20.0, dt_s=0.004).forces_n, sim.forces_n
    )


def test_batched_equals_single(tandem):
    prof = from_spec("paper-1", length_m=60.0, dx_m=0.05, seed=4)
    many = simulate_many(tandem, prof, [12.0, 27.0], dt_s=0.005)
    one = simulate(tandem, prof, 27.0, dt_s=0.005)
    np.testing.assert_allclose(many[1].forces_n, one.forces_n, rtol=1e-12)
    assert many[0].t_s.size > many[1].t_s.size


def test_rk4_against_solve_ivp(tandem):
    """The fixed-step batched integrator against DOP853 at rtol 1e-9 on the full
    nonlinear model (hysteretic leaf springs, leveller, tyres) on profile 1."""
    prof = from_spec("paper-1", length_m=18.0, dx_m=0.05, seed=3)
    rhs = make_rhs(tandem)
    errs = []
    for max_step in (2e-3, 1e-3):
        run = prepare(tandem, prof, [20.0], dt_s=2e-3, max_step_s=max_step)
        rec, _ = integrate(tandem, run)
        errs.append(rec[:: run.m, :, 0])
    t = 2e-3 * np.arange(errs[0].shape[0])
    _, r0 = run.inputs(np.zeros(1))

    def fun(tt, y):
        u, _ = run.inputs(np.array([tt]))
        return rhs(y[:, None], u[0])[0][:, 0]

    sol = solve_ivp(
        fun,
        (0, t[-1]),
        initial_state(tandem, r0[0])[:, 0],
        method="DOP853",
        rtol=1e-9,
        atol=1e-9,
        t_eval=t,
    )
    assert sol.success
    u_all, _ = run.inputs(t)
    ref = np.array([rhs(sol.y[:, i : i + 1], u_all[i])[1][:, 0] for i in range(t.size)])
    scale = ref.std()
    e2, e1 = (np.abs(r - ref).max() / scale for r in errs)
    assert e2 < 1e-2 and e1 < e2


def _energy_vehicle(tmp_path):
    """tandem-leaf without dampers and without hysteresis (k_up = k_lo)."""
    text = TANDEM
    for old in ("value = 4.93e3", "value = 1.6e3"):
        text = text.replace(old, "value = 0.0")
    text = text.replace("value = 0.74e6", "value = 0.63e6").replace(
        "value = 0.52e6", "value = 0.63e6"
    )
    p = tmp_path / "undamped.toml"
    p.write_text(text)
    return load_vehicle(p)


def _free_energy(v, dt_s, h_step=0.004):
    sys = v.system
    prof = step(length_m=60.0, dx_m=0.01, height_m=h_step, step_x_m=5.0)
    run = prepare(v, prof, [15.0], dt_s=dt_s)
    _, states = integrate(v, run, record_states=True)
    k = static_stiffness(sys, v.statics.air_stiffness_n_per_m)
    f = np.zeros(sys.n_q)
    f[sys.tyre_q] = sys.tyre_k * h_step
    y_eq = np.linalg.solve(k, f)
    t = run.h * np.arange(states.shape[0])
    # after both contact patches have passed the step the road is level: free vibration
    t_free = (5.0 + 0.1 - (run.x_ref0 + v.axle_offsets_m.min())) / 15.0
    y = states[t > t_free + 0.01, : sys.n_q, 0] - y_eq
    vel = states[t > t_free + 0.01, sys.n_q : 2 * sys.n_q, 0]
    return 0.5 * np.einsum("ti,i,ti->t", vel, sys.mass, vel) + 0.5 * np.einsum(
        "ti,ij,tj->t", y, k, y
    )


def test_free_vibration_conserves_energy(tmp_path):
    """No dampers, no hysteresis: energy is constant to RK4's O(h^5) error per unit time."""
    v = _energy_vehicle(tmp_path)
    e1, e2 = _free_energy(v, 1e-3), _free_energy(v, 5e-4)
    assert e1[0] > 1.0  # it does vibrate
    drift1, drift2 = np.ptp(e1) / e1[0], np.ptp(e2) / e2[0]
    assert drift1 < 1e-5
    assert drift1 / drift2 > 16.0  # at least fourth order


def test_hysteresis_loop_dissipates_its_area(tmp_path):
    text = """
name = "leaf quarter car"
[linearisation]
amplitude_m = { value = 2.5e-3, unit = "m", source = "test" }
frequency_hz = { value = 18.0, unit = "Hz", source = "test" }
[bodies.body]
mass_kg = { value = 4812.5, unit = "kg", source = "test" }
x_m = { value = 0.0, unit = "m", source = "test" }
[axles.axle]
mass_kg = { value = 400.0, unit = "kg", source = "test" }
x_m = { value = 0.0, unit = "m", source = "test" }
[[elements]]
type = "tyre"
axle = "axle"
stiffness_n_per_m = { value = 1.52e6, unit = "N/m", source = "test" }
damping_n_s_per_m = { value = 0.0, unit = "N s/m", source = "test" }
contact_length_m = { value = 0.0, unit = "m", source = "test" }
contact_area_m2 = { value = 0.06, unit = "m^2", source = "test" }
[[elements]]
type = "leaf_spring"
axle = "axle"
front = "body"
front_x_m = { value = 0.5, unit = "m", source = "test" }
rear = "body"
rear_x_m = { value = -0.5, unit = "m", source = "test" }
upper_stiffness_n_per_m = { value = 0.74e6, unit = "N/m", source = "test" }
lower_stiffness_n_per_m = { value = 0.52e6, unit = "N/m", source = "test" }
beta_m = { value = 1.25e-3, unit = "m", source = "test" }
"""
    p = tmp_path / "leafqc.toml"
    p.write_text(text)
    v = load_vehicle(p)
    sys, st = v.system, v.statics
    speed, f_hz = 20.0, 3.0
    lam = speed / f_hz
    prof = sinusoid(length_m=speed * 8.0, dx_m=0.002, amplitude_m=4e-3, wavelength_m=lam)
    run = prepare(v, prof, [speed], dt_s=5e-4)
    dp, states = integrate(v, run, record_states=True)
    n_per = int(round(1.0 / f_hz / run.h))
    sl = slice(states.shape[0] - 1 - n_per, states.shape[0])
    y = states[sl, :, 0]
    t = run.h * np.arange(states.shape[0])[sl]
    x = run.x_ref0 + speed * t
    rdot = speed * run.road.enveloped(x, 0.0)[1]
    tyre = dp[sl, 0, 0] + st.wheel_n[0]
    w_in = np.trapezoid(tyre * rdot, t)
    q, qd, force = y[:, : sys.n_q], y[:, sys.n_q : 2 * sys.n_q], y[:, 2 * sys.n_q]
    defl = st.ch_deflection_m[0] + q @ sys.ch_d[0]
    mech = 0.5 * (qd**2) @ sys.mass - q @ sys.gravity_n + tyre**2 / (2 * sys.tyre_k[0])
    work_leaf = np.trapezoid(force, defl)
    xs, ys = defl - defl.mean(), force - force.mean()
    area = 0.5 * abs(np.sum(xs * np.roll(ys, -1) - np.roll(xs, -1) * ys))  # closed polygon
    assert abs(defl[-1] - defl[0]) < 0.02 * np.ptp(defl)  # a closed loop
    assert area > 10.0
    assert w_in - (mech[-1] - mech[0]) == pytest.approx(work_leaf, rel=3e-3)
    assert work_leaf == pytest.approx(area, rel=1e-2)


def test_liftoff_on_a_large_step(tandem):
    run = prepare(
        tandem, step(length_m=40.0, dx_m=0.01, height_m=0.08, step_x_m=10.0), [20.0], dt_s=1e-3
    )
    dp, states = integrate(tandem, run, record_states=True)
    sys, st = tandem.system, tandem.statics
    t = run.h * np.arange(states.shape[0])
    _, r = run.inputs(t)
    force = dp[:, :, 0] + st.wheel_n
    spring = st.wheel_n + sys.tyre_k * (r[:, :, 0] - states[:, sys.tyre_q, 0])
    in_air = spring < 0
    assert in_air.any()
    assert np.all(force >= 0.0)
    assert np.all(force[in_air] == 0.0)
    sim = simulate(
        tandem, step(length_m=40.0, dx_m=0.01, height_m=0.08, step_x_m=10.0), 20.0, dt_s=1e-3
    )
    assert sim.liftoff and sim.forces_n.min() == 0.0
    for rec in sim.liftoff:
        assert rec.x_m > 10.0 - 0.2 and rec.duration_s > 0
        i0 = int(round((rec.x_m - sim.x_ref0_m - sim.axle_offsets_m[rec.axle]) / 20.0 / 1e-3))
        n = int(round(rec.duration_s / 1e-3))
        assert np.all(sim.forces_n[rec.axle, i0 : i0 + n] == 0.0)


def test_dlc_in_measured_range_and_rising_with_speed_and_roughness(tandem):
    speeds = [10.0, 20.0, 30.0]
    dlc = {}
    for spec in ("paper-1", "paper-2"):
        prof = from_spec(spec, length_m=300.0, dx_m=0.05, seed=11)
        dlc[spec] = np.array([s.dlc() for s in simulate_many(tandem, prof, speeds, dt_s=0.01)])
    assert np.all((dlc["paper-1"] > 0.05) & (dlc["paper-1"] < 0.3))
    assert np.all((dlc["paper-2"] > 0.02) & (dlc["paper-2"] < 0.3))
    assert np.all(dlc["paper-1"] > dlc["paper-2"])
    for d in dlc.values():
        assert np.all(d[-1] > d[0])


def test_air_tandem_is_road_friendlier(tandem):
    prof = from_spec("paper-1", length_m=200.0, dx_m=0.05, seed=5)
    air = load_vehicle(vehicle_path("tandem-air"))
    leaf_dlc = simulate(tandem, prof, 20.0, dt_s=0.01).dlc()
    sim = simulate(air, prof, 20.0, dt_s=0.01)
    assert np.all(sim.dlc() < 0.7 * leaf_dlc) and np.all(sim.dlc() > 0.01)
    np.testing.assert_allclose(sim.forces_n.mean(axis=1), sim.static_n, rtol=0.01)


@pytest.mark.parametrize("bad", [0.0, -5.0, float("nan"), float("inf")])
def test_bad_speed_and_step(tandem, bad):
    prof = flat(length_m=20.0, dx_m=0.1)
    with pytest.raises(InputError, match="speed_mps"):
        simulate(tandem, prof, bad, dt_s=0.01)
    with pytest.raises(InputError, match="dt_s"):
        simulate(tandem, prof, 10.0, dt_s=bad)


def test_profile_too_short(tandem):
    with pytest.raises(InputError, match="shorter than the vehicle"):
        simulate(tandem, flat(length_m=1.0, dx_m=0.1), 10.0, dt_s=0.01)


def test_envelope_is_the_contact_patch_mean():
    dx, lam, L = 0.01, 1.0, 0.2
    x = dx * np.arange(2001)
    e = envelope(np.sin(2 * np.pi * x / lam), dx, L)
    inner = (x > 0.2) & (x < 19.8)
    gain = np.sin(np.pi * L / lam) / (np.pi * L / lam)
    np.testing.assert_allclose(e[inner], gain * np.sin(2 * np.pi * x[inner] / lam), atol=1e-3)
    np.testing.assert_allclose(envelope(np.full(50, 3.0), 0.1, 0.4), 3.0)
    z = np.where(x >= 5.0, 1.0, 0.0)
    ramp = envelope(z, dx, L)
    np.testing.assert_allclose(
        ramp[np.abs(x - 5.0) < 0.05], 0.5 + (x[np.abs(x - 5.0) < 0.05] - 5.0) / L, atol=0.03
    )
