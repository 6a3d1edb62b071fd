"""The Profile type: immutable grid, interpolation, segments, tyre envelopment (§4.1)."""

import numpy as np
import pytest

from roadviz.errors import InputError
from roadviz.road import Profile, Provenance, envelope, sinusoid, step


def test_profile_is_immutable_and_copies_its_input():
    z = np.arange(5.0)
    p = Profile(z, 0.5, 10.0, {"kind": "array", "source": "test", "lane": "left"})
    z[0] = 99.0
    assert p.z_m[0] == 0.0
    with pytest.raises(ValueError):
        p.z_m[1] = 3.0
    with pytest.raises(AttributeError):
        p.dx_m = 1.0
    assert p.x_m.tolist() == [10.0, 10.5, 11.0, 11.5, 12.0]
    assert (p.n, p.length_m, p.x_end_m) == (5, 2.0, 12.0)
    assert isinstance(p.provenance, Provenance) and p.provenance["lane"] == "left"
    assert p.provenance.get("seed") is None and p.provenance.kind == "array"


@pytest.mark.parametrize(
    "args, match",
    [(([1.0], 0.1), "at least 2"), (([0.0, np.nan], 0.1), "finite"), (([0.0, 1.0], -0.1), "dx_m")],
)
def test_bad_profiles(args, match):
    with pytest.raises(InputError, match=match):
        Profile(*args)


def test_elevation_interpolates_and_refuses_outside_unless_clamped():
    p = Profile([0.0, 1.0, 4.0], 1.0, 2.0)
    assert p.elevation(2.5) == 0.5
    assert p.elevation(np.array([[3.0, 3.25]])).tolist() == [[1.0, 1.75]]
    with pytest.raises(InputError, match="outside"):
        p.elevation(5.0)
    assert p.elevation([1.0, 9.0], clamp=True).tolist() == [0.0, 4.0]


def test_segment_keeps_the_grid():
    p = Profile(np.arange(11.0), 0.5, 1.0)
    s = p.segment(2.0, 3.2)
    assert s.x_m.tolist() == [2.0, 2.5, 3.0] and s.z_m.tolist() == [2.0, 3.0, 4.0]
    with pytest.raises(InputError, match="fewer than 2"):
        p.segment(2.1, 2.3)


def test_envelopment_leaves_a_grade_unchanged_even_at_the_ends():
    x = np.arange(101) * 0.01
    p = Profile(583.0 + 0.02 * x, 0.01)
    for L in (0.1, 0.25):  # odd and even window counts
        e = p.enveloped(L)
        assert e.z_m == pytest.approx(p.z_m, abs=1e-12)
        assert e.provenance.contact_length_m == L


@pytest.mark.parametrize("L", [0.2, 0.25, 0.3])
def test_envelopment_of_a_sinusoid_is_the_box_filter_gain(L):
    lam = 2.0
    p = sinusoid(length_m=40.0, dx_m=0.005, amplitude_m=0.01, wavelength_m=lam)
    e = p.enveloped(L)
    inner = (p.x_m > 5) & (p.x_m < 35)
    m = round(L / p.dx_m)
    # discrete window of m dx (trapezoid for even m): gain of the sampled box filter
    h = m // 2
    w = np.ones(2 * h + 1)
    if m % 2 == 0:
        w[0] = w[-1] = 0.5
    gain = np.sum(w * np.cos(2 * np.pi * np.arange(-h, h + 1) * p.dx_m / lam)) / w.sum()
    assert e.z_m[inner] == pytest.approx(gain * p.z_m[inner], abs=1e-12)
    u = np.pi * L / lam
    assert gain == pytest.approx(np.sin(u) / u, rel=2e-3)


def test_envelopment_smears_a_step_over_the_contact_length():
    p = step(length_m=50.0, dx_m=0.01, height_m=0.012, step_x_m=25.0)
    e = p.enveloped(0.2)
    ramp = (e.z_m > 1e-12) & (e.z_m < 0.012 - 1e-12)
    assert ramp.sum() * p.dx_m == pytest.approx(0.2, abs=0.011)
    assert e.provenance.step_x_m == 25.0 and e.n == p.n


def test_relative_and_detrended():
    p = Profile(583.0 + 0.01 * np.arange(50) + np.sin(np.arange(50.0)), 0.25)
    assert p.relative().z_m[0] == 0.0
    d = p.detrended().z_m
    u = np.arange(50.0)
    assert abs(d.mean()) < 1e-12 and abs(np.dot(d, u - u.mean())) < 1e-9


def test_resampled():
    p = Profile([0.0, 1.0, 2.0], 1.0)
    r = p.resampled(0.5)
    assert (
        r.z_m.tolist() == [0.0, 0.5, 1.0, 1.5, 2.0] and r.provenance["resampled_from_dx_m"] == 1.0
    )


def test_provenance_is_a_read_only_mapping_and_hashable():
    p = step(length_m=30.0, dx_m=0.1)
    d = dict(p.provenance)
    assert d["kind"] == "step" and d["step_x_m"] == 25.0 and d["height_m"] == 0.012
    assert "seed" not in p.provenance and p.provenance.get("seed", 7) == 7
    assert hash(p.provenance) == hash(step(length_m=30.0, dx_m=0.1).provenance)
    assert p.provenance == step(length_m=30.0, dx_m=0.1).provenance


def test_envelope_is_the_array_form_of_enveloped():
    p = sinusoid(length_m=10.0, dx_m=0.01, amplitude_m=0.01, wavelength_m=0.7)
    for L in (0.0, 0.01, 0.15, 0.2, 0.25):
        e = envelope(p.z_m, p.dx_m, L)
        assert isinstance(e, np.ndarray) and e.shape == (p.n,)
        assert e.tobytes() == p.enveloped(L).z_m.tobytes()
    assert envelope([0.0, 1.0, 2.0], 1.0, 0.0).tolist() == [0.0, 1.0, 2.0]  # point contact
    # the trapezoid of an even window is the exact mean of the linear interpolant
    z = np.array([0.0, 0.0, 0.0, 1.0, 1.0, 1.0])
    assert envelope(z, 0.1, 0.2)[2:4].tolist() == pytest.approx([0.25, 0.75], abs=1e-15)
    with pytest.raises(InputError, match="contact_length_m"):
        envelope(z, 0.1, -0.2)
    with pytest.raises(InputError, match="longer than the profile"):
        envelope(z, 0.1, 5.0)
