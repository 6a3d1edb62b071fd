"""Impulse responses by the windowed inverse DFT of eq. 13 (§3.1.2)."""

import numpy as np
import pytest

from roadviz.errors import InputError
from roadviz.impulse import default_grid, gaussian_window, impulse_response, impulse_table
from roadviz.pavement import default_beam

BEAM = default_beam()
PERIOD_S = 1.0


def _h(x, dt, quantity="deflection"):
    n = int(round(PERIOD_S / dt))
    return impulse_response(BEAM, quantity, [x], dt=dt, n_fft=n)[0]


def test_window_is_one_at_zero_and_small_at_nyquist():
    dt = 1e-3
    assert gaussian_window(0.0, dt) == 1.0
    assert gaussian_window(np.pi / dt, dt) == pytest.approx(1e-3)
    with pytest.raises(InputError, match="window_at_nyquist"):
        gaussian_window(1.0, dt, 1.5)


def test_window_orders():
    """p = 2 is the Gaussian of §3.1.2; the default p = 4 keeps the lower half of the band
    nearly flat (the moving-load peaks live there) with the same value at Nyquist."""
    dt, wn = 1e-3, 1e-3
    w = np.linspace(0.0, np.pi / dt, 101)
    np.testing.assert_allclose(gaussian_window(w, dt, wn, 2),
                               np.exp(-np.log(1 / wn) * (w * dt / np.pi) ** 2), rtol=1e-14)
    assert gaussian_window(np.pi / dt, dt, wn, 4) == pytest.approx(wn)
    assert gaussian_window(0.4 * np.pi / dt, dt, wn, 4) > 0.8 > gaussian_window(0.4 * np.pi / dt, dt, wn, 2) > 0.3
    for bad in (3, 0, 2.0, True):
        with pytest.raises(InputError, match="window order"):
            gaussian_window(1.0, dt, wn, bad)


@pytest.mark.parametrize("x", [0.0, 0.5, 2.0])
def test_area_is_the_static_receptance(x):
    dt = 1e-3
    static = BEAM.receptance("deflection", x, 0.0).real
    assert _h(x, dt).sum() * dt == pytest.approx(static, rel=1e-9)


def test_causal_and_leak_shrinks_with_dt():
    """The window smears h over ~Δt, so what leaks to t < 0 (the periodic tail) → 0 as Δt → 0,
    at least at first order (measured log-log slope 0.97 with the Gaussian, p = 2; 1.26 with
    the default p = 4)."""
    dts = np.array([4e-3, 2e-3, 1e-3, 5e-4, 2.5e-4])
    leak = []
    for dt in dts:
        h = _h(0.0, dt)
        n = h.size
        leak.append(np.abs(h[n // 2 + 1 :]).sum() / np.abs(h).sum())
    leak = np.array(leak)
    assert leak[2] < 0.01 and leak[-1] < 0.001
    slope = np.polyfit(np.log(dts), np.log(leak), 1)[0]
    assert 0.9 < slope < 1.6


@pytest.mark.parametrize("x", [0.0, 1.0])
def test_step_response_converges_at_first_order(x):
    """Error of ∫_0^t h (the response to a stationary unit step load) against a Δt/128 run.

    The window is tied to Δt (W(π/Δt) = 1e-3), so refining Δt refines both. Measured
    log-log slope 0.91 (x = 0) and 0.98 (x = 1 m) with the default window (0.88 and 1.05
    with the Gaussian): the rectangle rule and the ~Δt-wide smoothing are both O(Δt).
    """
    ref_dt = 3.125e-5
    sref = np.cumsum(_h(x, ref_dt)) * ref_dt
    dts = np.array([4e-3, 2e-3, 1e-3, 5e-4, 2.5e-4])
    errs = []
    for dt in dts:
        s = np.cumsum(_h(x, dt)) * dt
        m, stride = int(round(0.2 / dt)), int(round(dt / ref_dt))
        err = np.abs(s[:m] - sref[stride - 1 : m * stride : stride]).max()
        errs.append(err / np.abs(sref).max())
    slope = np.polyfit(np.log(dts), np.log(errs), 1)[0]
    assert 0.8 < slope < 1.3, (slope, errs)
    assert errs[-1] < 0.02


def test_impulse_table_is_cached_and_read_only():
    t1, g1 = impulse_table(BEAM, "strain", dt=2e-3, contact_length_m=0.2)
    t2, g2 = impulse_table(BEAM, "strain", dt=2e-3, contact_length_m=0.2)
    assert t1 is t2 and g1 == g2
    assert not t1.flags.writeable
    assert t1.shape == (g1.n_offsets, g1.n_taps)
    t3, _ = impulse_table(BEAM, "strain", dt=2e-3, contact_length_m=0.3)
    assert t3 is not t1


def test_grid_covers_the_decay():
    dt = 1e-3
    grid = default_grid(BEAM, "deflection", dt)
    table, _ = impulse_table(BEAM, "deflection", dt=dt, grid=grid)
    peak = np.abs(table).max()
    assert np.abs(table[:, -1]).max() < 1e-5 * peak
    assert np.abs(table[-1, :]).max() < 1e-5 * peak


def test_bad_arguments():
    with pytest.raises(InputError, match="dt"):
        impulse_table(BEAM, "deflection", dt=0.0)
    with pytest.raises(InputError, match="quantity"):
        impulse_table(BEAM, "moment", dt=1e-3)
    with pytest.raises(InputError, match="n_fft"):
        impulse_response(BEAM, "deflection", [0.0], dt=1e-3, n_fft=2)


@pytest.mark.parametrize("quantity", ["deflection", "strain", "subgrade_stress"])
@pytest.mark.parametrize("contact", [None, 0.2, 0.3])
def test_uniform_grid_receptance_is_the_closed_form(quantity, contact):
    """The recurrence used for impulse tables equals the closed form to rounding."""
    from roadviz.impulse import uniform_receptance

    omega = np.linspace(0.0, 2 * np.pi * 800.0, 513)
    dx, n = 0.0246, 420
    x = dx * np.arange(n)
    ref = BEAM.receptance(quantity, x[:, None], omega[None, :], contact_length_m=contact)
    got = uniform_receptance(BEAM, quantity, 0.0, dx, n, omega, contact_length_m=contact)
    scale = np.abs(ref).max(axis=0, keepdims=True)
    assert np.max(np.abs(got - ref) / scale) < 1e-12
