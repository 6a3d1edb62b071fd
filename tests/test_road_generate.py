"""Random profiles have their target PSD and RMS, and one seed gives one profile (§4.2)."""

import numpy as np
import pytest
import scipy.signal

from roadviz.errors import InputError
from roadviz.paths import dataset
from roadviz.road import (
    ISO_CLASSES,
    TwoIndexPSD,
    bump,
    flat,
    from_spec,
    iso8608,
    load_psd,
    random_profile,
    sinusoid,
    step,
)

LONG_M, DX_M = 20_000.0, 0.05


def _octave_errors(profile, psd):
    """Welch (one-sided) over target, averaged in octave bands from 0.05 to 2 cycle/m."""
    f, g = scipy.signal.welch(profile.z_m, fs=1.0 / profile.dx_m, nperseg=8192)
    edges = [0.05, 0.1, 0.2, 0.4, 0.8, 1.6, 2.0]
    errs = []
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        m = (f >= a) & (f < b)
        errs.append(g[m].mean() / psd(f[m]).mean() - 1.0)
    return np.array(errs)


@pytest.fixture(scope="module")
def long_profiles():
    return {
        "iso:C": (from_spec("iso:C", length_m=LONG_M, dx_m=DX_M, seed=7), iso8608("C")),
        "paper-1": (
            from_spec("paper-1", length_m=LONG_M, dx_m=DX_M, seed=7),
            load_psd(dataset("roads", "paper-1.toml")),
        ),
    }


@pytest.mark.parametrize("spec", ["iso:C", "paper-1"])
def test_welch_psd_matches_target_in_octave_bands(long_profiles, spec):
    prof, psd = long_profiles[spec]
    errs = _octave_errors(prof, psd)
    assert np.all(np.abs(errs) < 0.10), errs


@pytest.mark.parametrize("spec", ["iso:C", "paper-1"])
def test_rms_is_the_integral_of_the_psd_over_the_band(long_profiles, spec):
    prof, psd = long_profiles[spec]
    lo, hi = prof.provenance.band_cycle_per_m
    assert (lo, hi) == (0.01, 0.5 / DX_M)
    expected = np.sqrt(psd.variance_m2(lo, hi))
    assert prof.z_m.std() == pytest.approx(expected, rel=0.01)


def test_variance_closed_form_against_quadrature():
    psd = TwoIndexPSD(16e-6, 1 / (2 * np.pi), 2.0, 1.5)
    n = np.geomspace(0.01, 10.0, 200_001)
    g = psd(n)
    quad = float(np.sum(0.5 * (g[1:] + g[:-1]) * np.diff(n)))
    assert psd.variance_m2(0.01, 10.0) == pytest.approx(quad, rel=1e-6)


def test_iso_classes_differ_by_factor_four_in_density():
    g = [iso8608(c).g_n0_m3 for c in ISO_CLASSES]
    assert g[0] == pytest.approx(16e-6)
    assert np.allclose(np.diff(np.log(g)), np.log(4.0))
    assert iso8608("b").n0_cycle_per_m == 0.1 and iso8608("B").w1 == iso8608("B").w2 == 2.0


def test_paper_profiles_are_data_with_sources():
    p1 = load_psd(dataset("roads", "paper-1.toml"))
    p2 = load_psd(dataset("roads", "paper-2.toml"))
    assert (p1.w1, p1.w2) == (2.0, 1.5)
    assert p1.g_n0_m3 == pytest.approx(16e-6) and p2.g_n0_m3 == pytest.approx(4e-6)
    assert p1.n0_cycle_per_m == pytest.approx(1 / (2 * np.pi))


def test_same_seed_same_profile_bit_for_bit():
    a = from_spec("paper-2", length_m=300.0, dx_m=0.05, seed=42)
    b = from_spec("paper-2", length_m=300.0, dx_m=0.05, seed=42)
    assert a.z_m.tobytes() == b.z_m.tobytes()
    c = from_spec("paper-2", length_m=300.0, dx_m=0.05, seed=43)
    assert not np.array_equal(a.z_m, c.z_m)
    assert a.provenance.seed == 42 and a.provenance.spec == "paper-2"


#: sha256 of ``from_spec("paper-2", length_m=300, dx_m=0.05, seed=42).z_m.tobytes()``
#: (6001 float64 values), recorded with numpy 2.4.6 / scipy 1.17.1 on x86-64.
PAPER2_SEED42_SHA256 = "8caff24308aa8c3050296209a2c13ce5097aa00ea031bcdbcc7bbbdef47b5d06"
#: A few of its values, to full precision.
PAPER2_SEED42_Z = {
    0: 0.0029438508628565566,
    1: 0.002453808378899363,
    1000: 0.002901463788272524,
    3000: -0.002791787095776722,
    6000: 0.0011784999037329233,
}


def test_profile_is_pinned_to_literal_values():
    """A change of generator, phase draw, PSD or FFT layout changes these literals. The
    values are checked to 1e-12 (a generator/algorithm change moves them by far more); the
    hash pins the bit-for-bit promise of the issue ("same profile on any machine")."""
    import hashlib

    a = from_spec("paper-2", length_m=300.0, dx_m=0.05, seed=42)
    assert a.n == 6001
    for i, v in PAPER2_SEED42_Z.items():
        assert a.z_m[i] == pytest.approx(v, rel=1e-12, abs=0)
    assert hashlib.sha256(a.z_m.tobytes()).hexdigest() == PAPER2_SEED42_SHA256


def test_phases_are_pinned_to_pcg64():
    # The phases are the first draws of PCG64(seed), as the direct cosine sum below assumes.
    p = from_spec("iso:A", length_m=10.0, dx_m=0.5, seed=5)  # 21 points: next_fast_len 24
    q = random_profile(iso8608("A"), length_m=10.0, dx_m=0.5, seed=5)
    assert p.z_m.tobytes() == q.z_m.tobytes()
    # direct sum of the cosines the method promises
    nfft, dx = 24, 0.5
    k = np.arange(nfft // 2 + 1)
    ph = np.random.Generator(np.random.PCG64(5)).uniform(0, 2 * np.pi, k.size)
    f = k / (nfft * dx)
    sel = (f >= 0.01) & (f <= 1.0) & (k > 0) & (k < nfft // 2)
    amp = np.sqrt(2 * iso8608("A")(f[sel]) / (nfft * dx))
    x = dx * np.arange(21)
    z = (amp[:, None] * np.cos(2 * np.pi * f[sel][:, None] * x + ph[sel][:, None])).sum(0)
    assert p.z_m == pytest.approx(z, abs=1e-15)


def test_band_is_respected_and_recorded():
    # 20000 points, an FFT-friendly length: no cut, so the spectrum is exactly band-limited
    p = random_profile(iso8608("D"), length_m=1999.9, dx_m=0.1, seed=1, band_cycle_per_m=(0.1, 1.0))
    assert p.n == 20000
    f, g = scipy.signal.periodogram(p.z_m, fs=10.0)
    assert g[(f > 1.2) & (f < 4.0)].max() < 1e-12 * g.max()
    assert p.provenance.band_cycle_per_m == (0.1, 1.0)


def test_step_flat_sinusoid_bump():
    s = step(length_m=50.0, dx_m=0.1)
    assert s.provenance.step_x_m == 25.0 and s.provenance.kind == "step"
    assert s.elevation(24.9) == 0.0 and s.elevation(25.0) == pytest.approx(0.012)
    assert from_spec("step-12mm", length_m=50.0, dx_m=0.1, seed=0).provenance["step_x_m"] == 25.0
    assert np.all(flat(length_m=10.0, dx_m=0.5).z_m == 0) and flat(length_m=10.0, dx_m=0.5).n == 21
    w = sinusoid(length_m=10.0, dx_m=0.01, amplitude_m=0.002, wavelength_m=4.0)
    assert w.elevation(1.0) == pytest.approx(0.002)
    b = bump(length_m=10.0, dx_m=0.01, height_m=0.05, bump_length_m=2.0, bump_x_m=3.0)
    assert b.elevation(4.0) == pytest.approx(0.05) and b.elevation(2.9) == 0.0


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: from_spec("iso:Q", length_m=10, dx_m=0.1), "iso:Q"),
        (lambda: from_spec("paper-9", length_m=10, dx_m=0.1), "paper-9"),
        (lambda: from_spec("flat", length_m=-5, dx_m=0.1), "length_m"),
        (lambda: from_spec("flat", length_m=5, dx_m=0.0), "dx_m"),
        (lambda: from_spec("paper-1", length_m=5, dx_m=0.1, seed=-1), "seed"),
        (lambda: from_spec("step-12mm", length_m=20, dx_m=0.1), "step_x_m"),
    ],
)
def test_bad_specs_are_one_line_input_errors(call, match):
    with pytest.raises(InputError, match=match) as exc:
        call()
    assert "\n" not in str(exc.value)


def test_road_spec_toml_with_bad_unit_is_refused(tmp_path):
    text = dataset("roads", "paper-1.toml").read_text().replace('unit = "m^3"', 'unit = "cm^3"')
    f = tmp_path / "mine.toml"
    f.write_text(text)
    with pytest.raises(InputError, match="cm\\^3"):
        from_spec(str(f), length_m=100, dx_m=0.1)
    f.write_text(dataset("roads", "paper-1.toml").read_text())
    assert from_spec(str(f), length_m=100, dx_m=0.1).provenance.spec == "mine"


def test_spec_kind_checks_without_generating():
    from roadviz.road import spec_kind

    assert spec_kind("paper-1") == spec_kind("iso:h") == "random"
    assert spec_kind("step-12mm") == spec_kind("flat") == "deterministic"
    assert spec_kind(str(dataset("measured", "profile_1.txt"))) == "measured"
    for bad in ("iso:Q", "cobbles"):
        with pytest.raises(InputError):
            spec_kind(bad)
