"""Beam on a damped Winkler foundation (§3.2, DESIGN §4): closed forms against
Hetényi's static solution and against quadrature of the wavenumber integral."""

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import quad

from roadviz.errors import InputError
from roadviz.pavement import (
    QUANTITIES,
    WinklerBeam,
    default_beam,
    hetenyi,
    moving_load_steady_state,
)

BEAM = default_beam()
KW = dict(  # the values of datasets/pavements/flexible.toml
    flexural_rigidity=1.5e7,
    mass_per_length=720.0,
    foundation_stiffness=6.4e7,
    foundation_damping=2.5e6,
    thickness=0.3,
    width=1.0,
)


def test_default_beam_matches_the_papers_scales():
    assert BEAM == WinklerBeam(**KW)
    w0 = BEAM.receptance("deflection", 0.0, 0.0).real
    assert w0 == pytest.approx(8e-9, rel=0.02)  # Figure 3's "0.008 mm/kN"
    assert 4e4 * BEAM.receptance("strain", 0.0, 0.0).real == pytest.approx(1e-4, rel=0.05)


def test_frozen_and_hashable():
    with pytest.raises(dataclasses.FrozenInstanceError):
        BEAM.thickness = 1.0
    assert hash(BEAM) == hash(WinklerBeam(**KW))
    assert WinklerBeam(**{**KW, "foundation_damping": 0.0}).foundation_damping == 0.0


@pytest.mark.parametrize("name", list(KW))
@pytest.mark.parametrize("bad", [-1.0, float("nan"), float("inf"), "x"])
def test_validation_names_the_argument(name, bad):
    with pytest.raises(InputError, match=name):
        WinklerBeam(**{**KW, name: bad})
    if name != "foundation_damping":
        with pytest.raises(InputError, match=name):
            WinklerBeam(**{**KW, name: 0.0})


def test_from_toml_rejects_unknown_and_missing(tmp_path):
    lines = [f'{k} = {{ value = {v}, unit = "SI", source = "test" }}' for k, v in KW.items()]
    good = tmp_path / "b.toml"
    good.write_text("[beam]\n" + "\n".join(lines))
    assert WinklerBeam.from_toml(good) == BEAM
    extra = tmp_path / "e.toml"
    extra.write_text("[beam]\n" + "\n".join(lines) + '\nfoo = { value = 1, source = "x" }')
    with pytest.raises(InputError, match="foo"):
        WinklerBeam.from_toml(extra)
    missing = tmp_path / "m.toml"
    missing.write_text("[beam]\n" + "\n".join(lines[1:]))
    with pytest.raises(InputError, match="flexural_rigidity"):
        WinklerBeam.from_toml(missing)


def test_unknown_quantity():
    with pytest.raises(InputError, match="deflection"):
        BEAM.receptance("stress", 0.0, 0.0)


@pytest.mark.parametrize("quantity", QUANTITIES)
def test_static_receptance_is_hetenyi(quantity):
    x = np.linspace(-6, 6, 41)
    h = BEAM.receptance(quantity, x, 0.0)
    ref = hetenyi(BEAM, x, quantity)
    np.testing.assert_allclose(h.real, ref, rtol=1e-10, atol=1e-12 * np.abs(ref).max())
    assert np.abs(h.imag).max() < 1e-12 * np.abs(ref).max()


def _quad_receptance(beam, quantity, x, omega):
    """(1/2π)∫ e^{iκx} G(κ) dκ with G = 1/(EIκ⁴ + k − mω² + icω) (even in κ)."""
    d = beam.foundation_stiffness - beam.mass_per_length * omega**2
    cw = beam.foundation_damping * omega
    mult = {"deflection": lambda kk: 1.0, "strain": lambda kk: 0.5 * beam.thickness * kk**2}
    if quantity == "subgrade_stress":
        base = _quad_receptance(beam, "deflection", x, omega)
        return base * (beam.foundation_stiffness + 1j * cw) / beam.width
    out = []
    s = abs(d + 1j * cw) + beam.foundation_stiffness  # scale the integrand to O(1)
    for part in (0, 1):
        def f(kk, part=part):
            a = beam.flexural_rigidity * kk**4 + d
            g = s * (a - 1j * cw) / (a * a + cw * cw) * mult[quantity](kk)
            return g.real if part == 0 else g.imag
        if x == 0:
            val = quad(f, 0, np.inf, limit=400, epsabs=1e-13, epsrel=1e-11)[0]
        else:
            val = quad(f, 0, np.inf, weight="cos", wvar=abs(x), limlst=200, epsabs=1e-13)[0]
        out.append(val / (math.pi * s))
    return out[0] + 1j * out[1]


@pytest.mark.filterwarnings("ignore::scipy.integrate.IntegrationWarning")
@pytest.mark.parametrize("quantity", QUANTITIES)
@pytest.mark.parametrize("omega", [0.0, 2 * math.pi * 10, 2 * math.pi * 47, 2 * math.pi * 150])
def test_receptance_matches_wavenumber_quadrature(quantity, omega):
    scale = abs(BEAM.receptance(quantity, 0.0, omega))
    for x in (0.0, 0.3, -1.2, 3.0):
        got = BEAM.receptance(quantity, x, omega)
        ref = _quad_receptance(BEAM, quantity, x, omega)
        assert abs(got - ref) < 1e-7 * scale, (x, got, ref)


@pytest.mark.parametrize("quantity", QUANTITIES)
def test_contact_length_average_is_the_mean_of_point_receptances(quantity):
    a = 0.25
    for omega in (0.0, 300.0):
        for x in (0.0, 0.1, 0.6, -2.0):
            s = np.linspace(-a / 2, a / 2, 20001)
            vals = BEAM.receptance(quantity, x - s, omega)
            ref = np.trapezoid(vals, s) / a
            got = BEAM.receptance(quantity, x, omega, contact_length_m=a)
            assert abs(got - ref) < 1e-6 * abs(ref) + 1e-12 * abs(vals).max()


def _quad_moving(beam, quantity, speed, xi):
    """Moving frame: w(ξ) = (1/2π)∫ e^{iκξ}/(EIκ⁴ − mV²κ² + k − icVκ) dκ."""
    ei, m, c, k = (beam.flexural_rigidity, beam.mass_per_length,
                   beam.foundation_damping, beam.foundation_stiffness)

    def g(kk):  # scaled by k to O(1)
        den = ei * kk**4 - m * speed**2 * kk**2 + k - 1j * c * speed * kk
        if quantity == "deflection":
            return k / den
        return k * 0.5 * beam.thickness * kk**2 / den

    # ∫_{-∞}^{∞} e^{iκξ} g dκ = 2∫_0^∞ Re[g] cos κξ − Im[g] sin κξ dκ (g(−κ) = conj g(κ))
    opts = dict(wvar=abs(xi), limlst=200, epsabs=1e-13)
    fc = quad(lambda kk: g(kk).real, 0, np.inf, weight="cos", **opts)[0]
    fs = quad(lambda kk: g(kk).imag, 0, np.inf, weight="sin", **opts)[0]
    return (fc - math.copysign(1.0, xi) * fs) / (math.pi * k)


@pytest.mark.filterwarnings("ignore::scipy.integrate.IntegrationWarning")
@pytest.mark.parametrize("quantity", ["deflection", "strain"])
@pytest.mark.parametrize("speed", [5.0, 25.0, 40.0])
def test_moving_load_matches_wavenumber_quadrature(quantity, speed):
    scale = abs(moving_load_steady_state(BEAM, quantity, 0.0, 0.0))
    for xi in (-2.0, -0.4, 0.5, 1.5):
        got = moving_load_steady_state(BEAM, quantity, speed, xi)
        ref = _quad_moving(BEAM, quantity, speed, xi)
        assert abs(got - ref) < 1e-7 * scale, (xi, got, ref)


@pytest.mark.parametrize("quantity", QUANTITIES)
def test_moving_load_tends_to_hetenyi(quantity):
    xi = np.linspace(-5, 5, 101)
    ref = hetenyi(BEAM, xi, quantity)
    errs = [
        np.abs(moving_load_steady_state(BEAM, quantity, v, xi) - ref).max() / np.abs(ref).max()
        for v in (1.0, 0.1, 0.01)
    ]
    assert errs[-1] < 1e-3
    assert errs[0] / errs[1] > 8 and errs[1] / errs[2] > 8  # O(V)


def test_moving_load_falls_with_speed():
    xi = np.linspace(-6, 6, 2001)
    peaks = [moving_load_steady_state(BEAM, "deflection", v, xi).max() for v in (0, 10, 20, 30, 40)]
    assert np.all(np.diff(peaks) < 0)
    assert peaks[-1] / peaks[0] == pytest.approx(0.70, abs=0.02)


def test_figures_write_pngs(tmp_path):
    from roadviz.figures.pavement import (
        figure3_transfer_functions,
        figure4_impulse_responses,
        figure16_speed_effect,
    )

    for fn, name in ((figure3_transfer_functions, "f3.png"), (figure4_impulse_responses, "f4.png"),
                     (figure16_speed_effect, "f16.png")):
        out = fn(BEAM, tmp_path / name)
        assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f16.png", "f3.png", "f4.png"]
