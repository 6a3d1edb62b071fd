"""IRI (ASTM E1926): closed-form sinusoid response and independent formulations."""

import numpy as np
import pytest
import scipy.linalg
import scipy.signal

from roadviz.errors import InputError
from roadviz.iri import SPEED_MPS, iri, iri_segments, segment_edges_m, transition
from roadviz.paths import dataset
from roadviz.road import Profile, flat, from_spec, read_profile, sinusoid

K1, K2, C, MU = 653.0, 63.3, 6.0, 0.15


def _suspension_stroke_per_unit_road(omega):
    """(zs - zu) / y of the golden car at angular frequency omega, from its two equations
    of motion  -w² zs = -(k2 + iwc)(zs - zu),  -w² mu zu = (k2 + iwc)(zs - zu) - k1 (zu - y)."""
    s = K2 + 1j * omega * C
    M = np.array([[-(omega**2) + s, -s], [-s, -(omega**2) * MU + s + K1]])
    zs, zu = np.linalg.solve(M, np.array([0.0, K1]))
    return zs - zu


# At least 20 samples per wavelength: the IRI averages |z1 - z3| at the samples, and the
# sampled mean of |sin| is 2/pi only when a period holds many samples.
@pytest.mark.parametrize(
    "wavelength, dx",
    [(1.0, 0.05), (2.0, 0.05), (5.0, 0.05), (10.0, 0.05), (20.0, 0.05), (5.0, 0.25), (20.0, 0.25)],
)
def test_iri_of_a_sinusoid_is_the_steady_state_response(wavelength, dx):
    a = 0.003
    p = sinusoid(length_m=500.0, dx_m=dx, amplitude_m=a, wavelength_m=wavelength)
    omega = 2 * np.pi * SPEED_MPS / wavelength
    base = max(1, round(0.25 / dx)) * dx

    def sinc(u):
        return np.sin(u) / u

    # E1926 input: the slope averaged over the 250 mm base, held over each dx step (the
    # mean slope of a sinusoid over a length b has gain sin(pi b/lam)/(pi b/lam))
    gain = sinc(np.pi * base / wavelength) * sinc(np.pi * dx / wavelength)
    stroke_velocity = omega * abs(_suspension_stroke_per_unit_road(omega)) * a * gain
    expected = (2 / np.pi) * stroke_velocity / SPEED_MPS * 1e3  # mean |sin| = 2/pi, m/km
    seg = iri_segments(p, 100.0)
    assert seg[1:] == pytest.approx(expected, rel=0.01)


def _lsim_iri(profile):
    """IRI by an independent formulation: displacement-input state space (zs, żs, zu, żu)
    integrated by scipy.signal.lsim with first-order hold on the 250 mm-averaged elevation."""
    dx = profile.dx_m
    k = max(1, round(0.25 / dx))
    y = profile.z_m - profile.z_m[0]
    ys = np.convolve(y, np.ones(k) / k, mode="valid")
    t = np.arange(ys.size) * dx / SPEED_MPS
    i11 = round(11.0 / dx)
    v0 = SPEED_MPS * (y[i11] - y[0]) / 11.0  # E1926: initial slope over 11 m
    A = np.array(
        [[0, 1, 0, 0], [-K2, -C, K2, C], [0, 0, 0, 1], [K2 / MU, C / MU, -(K1 + K2) / MU, -C / MU]]
    )
    B = np.array([[0], [0], [0], [K1 / MU]])
    Cm = np.array([[0, 1, 0, -1]])
    _, out, _ = scipy.signal.lsim(
        (A, B, Cm, np.zeros((1, 1))), ys, t, X0=[ys[0], v0, ys[0], v0], interp=True
    )
    return float(np.mean(np.abs(out[1:])) / SPEED_MPS * 1e3)


def _golden_car_discrete(dx):
    """Zero-order-hold matrices ``S = e^{A dt}``, ``P = int_0^dt e^{A s} ds B`` of the golden
    car, built here from its own continuous A, B: the top row of ``expm`` of the augmented
    matrix ``[[A, B], [0, 0]] dt`` is ``[S, P]``."""
    A = np.array(
        [[0, 1, 0, 0], [-K2, -C, K2, C], [0, 0, 0, 1], [K2 / MU, C / MU, -(K1 + K2) / MU, -C / MU]],
        dtype=float,
    )
    B = np.array([0.0, 0.0, 0.0, K1 / MU])
    M = np.zeros((5, 5))
    M[:4, :4], M[:4, 4] = A, B
    E = scipy.linalg.expm(M * dx / (80.0 / 3.6))
    return E[:4, :4].tolist(), E[:4, 4].tolist()


def _sayers_loop_iri(profile):
    """The E1926 listing as written: a plain Python loop over the state-transition
    recursion, with matrices built in this test (not the implementation's)."""
    dx = profile.dx_m
    S, P = _golden_car_discrete(dx)
    k = max(1, round(0.25 / dx))
    y = [float(v) for v in profile.z_m]
    i11 = round(11.0 / dx)
    s0 = (y[i11] - y[0]) / 11.0
    z = [s0, 0.0, s0, 0.0]
    acc = 0.0
    for i in range(len(y) - k):
        u = (y[i + k] - y[i]) / (k * dx)
        z = [sum(S[r][c] * z[c] for c in range(4)) + P[r] * u for r in range(4)]
        acc += abs(z[0] - z[2])
    return acc / (len(y) - k) * 1e3


def test_augmented_matrices_match_the_closed_form():
    S, P = _golden_car_discrete(0.25)
    S_impl, P_impl = transition(0.25)
    assert np.allclose(S, S_impl, rtol=1e-12, atol=1e-14)
    assert np.allclose(P, P_impl, rtol=1e-10, atol=1e-14)


@pytest.fixture(scope="module")
def measured():
    return read_profile(dataset("measured", "profile_1.txt"))


def test_measured_profile_iri_agrees_with_independent_formulations(measured):
    value = iri(measured)
    assert 1.0 < value < 10.0
    assert value == pytest.approx(_lsim_iri(measured), rel=1e-6)
    assert value == pytest.approx(_sayers_loop_iri(measured), rel=1e-10)


def test_fine_random_profile_with_moving_average_agrees_with_lsim():
    p = from_spec("paper-1", length_m=300.0, dx_m=0.05, seed=2)
    assert iri(p) == pytest.approx(_lsim_iri(p), rel=1e-6)


def test_iri_ignores_offset_and_grade_and_is_linear(measured):
    z = measured.z_m
    base = iri(Profile(z - z.mean(), measured.dx_m))
    assert iri(measured) == pytest.approx(base, rel=1e-9)
    graded = Profile(z + 0.03 * measured.x_m, measured.dx_m, measured.x0_m)
    assert iri(graded) == pytest.approx(base, rel=1e-9)  # the 11 m initial slope absorbs it
    assert iri(Profile(2 * (z - z[0]), measured.dx_m)) == pytest.approx(2 * base, rel=1e-9)
    assert iri(flat(length_m=20.0, dx_m=0.1)) == 0.0


def test_segments_average_to_the_whole(measured):
    seg = iri_segments(measured, 100.0)
    edges = segment_edges_m(measured, 100.0)
    assert edges[0] == 478.0 and edges[-1] == 1022.0 and seg.size == edges.size - 1 == 6
    # equal segments: the whole-profile IRI is the step-count-weighted mean of segments
    w = np.diff(edges)
    assert np.sum(seg * w) / w.sum() == pytest.approx(iri(measured), rel=2e-3)


def test_iri_needs_eleven_metres():
    with pytest.raises(InputError, match="11 m"):
        iri(flat(length_m=10.0, dx_m=0.25))
    with pytest.raises(InputError, match="segment_m"):
        iri_segments(flat(length_m=20.0, dx_m=0.25), -1.0)


def test_iri_of_a_random_road_is_the_gaussian_closed_form():
    """Mean |stroke velocity| of a Gaussian input is sqrt(2/pi) sigma, with sigma² the
    integral of the one-sided road PSD times |w H(w)|² and the E1926 averaging gains."""
    from roadviz.road import iso8608

    psd = iso8608("A")
    n = np.linspace(0.01, 10.0, 20_001)
    omega = 2 * np.pi * SPEED_MPS * n
    h = np.array([_suspension_stroke_per_unit_road(w) for w in omega])
    gain = np.sinc(0.25 * n) * np.sinc(0.05 * n)  # np.sinc(u) = sin(pi u)/(pi u)
    sigma = np.sqrt(np.trapezoid(psd(n) * np.abs(omega * h * gain) ** 2, n))
    expected = np.sqrt(2 / np.pi) * sigma / SPEED_MPS * 1e3
    p = from_spec("iso:A", length_m=20_000.0, dx_m=0.05, seed=1)
    assert iri(p) == pytest.approx(expected, rel=0.03)


def test_segment_longer_than_the_profile_is_one_segment(measured):
    for L in (544.0, 1e12):
        edges = segment_edges_m(measured, L)
        assert edges.tolist() == [478.0, 1022.0]
        assert iri_segments(measured, L) == pytest.approx([iri(measured)], rel=1e-12)
    # an edge a hair before the end is the end, not an empty last segment
    assert segment_edges_m(measured, 544.0 - 1e-9).tolist() == [478.0, 1022.0]


def test_coarse_spacing_is_refused_with_the_allowed_range():
    from roadviz.iri import MAX_DX_M

    assert MAX_DX_M == 0.305
    iri(flat(length_m=30.0, dx_m=0.3048))  # 1 ft spacing is accepted
    p = Profile(np.zeros(40), 0.5, provenance={"kind": "measured", "source": "road.csv"})
    with pytest.raises(InputError, match=r"road.csv: sample spacing 0.5 m .*\(0, 0.305\] m"):
        iri(p)
    with pytest.raises(InputError, match="sample spacing 25 m"):  # once divided by zero
        iri(flat(length_m=100.0, dx_m=25.0))


def test_initial_slope_is_taken_over_exactly_eleven_metres():
    # dx = 0.3 m: the 11 m sample is i11 = 37 (11.1 m); E1926 divides by 11 m regardless
    from roadviz.iri import _inputs

    p = Profile(0.01 * np.arange(100) * 0.3, 0.3)
    _, z0, _ = _inputs(p)
    assert z0[0] == z0[2] == pytest.approx(0.01 * 37 * 0.3 / 11.0, rel=1e-14)


@pytest.mark.parametrize("spec, measured_iri", [("paper-1", 4.27), ("paper-2", 2.13)])
def test_paper_profiles_iri_is_the_one_recorded_in_their_notes(spec, measured_iri):
    import tomllib

    doc = tomllib.loads(dataset("roads", f"{spec}.toml").read_text(encoding="utf-8"))
    assert f"Measured IRI {measured_iri:.2f} m/km" in doc["road"]["note"]
    assert "per rad/m" in doc["road"]["note"] and "two-sided" in doc["road"]["note"]
    v = np.mean([iri(from_spec(spec, length_m=2000.0, dx_m=0.05, seed=s)) for s in range(2)])
    assert v == pytest.approx(measured_iri, rel=0.03)
