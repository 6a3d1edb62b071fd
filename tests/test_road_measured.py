"""Measured profiles: text/CSV and ERD readers and writers, units, resampling, errors."""

import numpy as np
import pytest

from roadviz.errors import InputError
from roadviz.paths import dataset
from roadviz.road import (
    Profile,
    from_spec,
    read_erd,
    read_profile,
    write_csv,
    write_erd,
)

MEASURED = dataset("measured", "profile_1.txt")


def test_shipped_profile_reads_with_absolute_elevations():
    p = read_profile(MEASURED)
    assert (p.n, p.dx_m, p.x0_m, p.x_end_m) == (2177, 0.25, 478.0, 1022.0)
    assert 582 < p.z_m.mean() < 584
    assert p.provenance.kind == "measured" and p.provenance.source.endswith("profile_1.txt")


@pytest.mark.parametrize("writer, suffix", [(write_csv, ".csv"), (write_erd, ".erd")])
def test_round_trip(tmp_path, writer, suffix):
    p = from_spec("paper-1", length_m=200.0, dx_m=0.05, seed=3)
    p = Profile(p.z_m + 583.0, p.dx_m, 478.0, p.provenance)
    f = tmp_path / f"p{suffix}"
    writer(p, f)
    q = read_profile(f)
    assert q.z_m.tobytes() == p.z_m.tobytes()
    assert q.dx_m == pytest.approx(p.dx_m, rel=1e-12) and q.x0_m == pytest.approx(478.0, abs=1e-9)
    assert q.n == p.n


def test_round_trip_of_the_measured_profile_through_erd(tmp_path):
    p = read_profile(MEASURED)
    write_erd(p, tmp_path / "m.erd")
    q = read_erd(tmp_path / "m.erd")
    assert np.array_equal(q.z_m, p.z_m) and q.x0_m == 478.0 and q.dx_m == 0.25


def test_units_in_the_header(tmp_path):
    f = tmp_path / "mm.csv"
    f.write_text("x_mm,z_mm\n0,1.5\n250,2.5\n500,-1\n")
    p = read_profile(f)
    assert p.dx_m == pytest.approx(0.25) and p.z_m == pytest.approx([1.5e-3, 2.5e-3, -1e-3])
    g = tmp_path / "ft.txt"
    g.write_text("# feet and inches\ndistance (ft)  elevation [in]\n0 12\n1 24\n")
    q = read_profile(g)
    assert q.dx_m == pytest.approx(0.3048) and q.z_m == pytest.approx([0.3048, 0.6096])
    h = tmp_path / "three.csv"
    h.write_text("lane,x_m,z_m\n1,0,0.1\n1,0.5,0.2\n1,1.0,0.3\n")
    assert read_profile(h).z_m.tolist() == [0.1, 0.2, 0.3]


def test_erd_with_several_channels_and_units(tmp_path):
    f = tmp_path / "two.erd"
    f.write_text(
        "ERDFILEV2.00\n"
        "      2,      4,     -1,      1,      5,       0.0250,     -1,\n"
        "TITLE   LTPP-like two-track file\n"
        "SHORTNAMLeft    Right\n"
        "UNITSNAMmm      mm\n"
        "XUNITS  m\n"
        "END\n"
        " 1.0 10.0\n 2.0 20.0\n 3.0 30.0\n 4.0 40.0\n"
    )
    left = read_erd(f)
    right = read_profile(f, channel="Right")
    assert left.z_m == pytest.approx([1e-3, 2e-3, 3e-3, 4e-3]) and left.dx_m == 0.025
    assert right.z_m == pytest.approx([0.01, 0.02, 0.03, 0.04])
    assert right.provenance["channel"] == "Right" and right.provenance["title"].startswith("LTPP")


def test_irregular_spacing_is_resampled(tmp_path):
    f = tmp_path / "irr.csv"
    f.write_text("0,0\n0.1,1\n0.3,3\n0.4,4\n0.5,5\n")
    p = read_profile(f)
    assert p.dx_m == pytest.approx(0.1) and p.z_m == pytest.approx([0, 1, 2, 3, 4, 5])
    assert "resampled" in p.provenance.as_dict()


@pytest.mark.parametrize(
    "text, match",
    [
        ("0,0\n1,1\n1,2\n", r"line 3: x = 1 is repeated"),
        ("0,0\n2,1\n1,2\n", r"line 3: x = 1 is smaller"),
        ("0,0\n1,nan\n2,2\n", r"line 2: z is nan"),
        ("0,0\n1,abc\n", r"line 2: '1,abc' is not numbers"),
        ("0,0\n1\n", r"line 2: 1 value"),
        ("0,0\n", r"1 data point"),
        ("x_furlong,z_m\n0,0\n", r"unknown"),
    ],
)
def test_text_errors_name_file_and_line(tmp_path, text, match):
    f = tmp_path / "bad.csv"
    f.write_text(text)
    with pytest.raises(InputError, match=match) as exc:
        read_profile(f)
    assert "bad.csv" in str(exc.value) and "\n" not in str(exc.value)


@pytest.mark.parametrize(
    "text, match",
    [
        ("ERDFILEV2.00\n", "line 2: missing"),
        ("ERDFILEV2.00\n  1, x, 1\nEND\n", "line 2: .* is malformed"),
        ("ERDFILEV2.00\n  1, 3, -1, 1, 5, 0.25, -1,\nTITLE t\n", "no END line"),
        (
            "ERDFILEV2.00\n  1, 3, -1, 1, 5, 0.25, -1,\n** junk\nEND\n1\n2\n3\n",
            "line 3: .* keyword",
        ),
        ("ERDFILEV2.00\n  1, 3, -1, 1, 5, 0.25, -1,\nEND\n1\n2\n", "2 data values"),
        ("ERDFILEV2.00\n  1, 3, -1, 1, 5, -0.25, -1,\nEND\n1\n2\n3\n", "DELTA"),
        ("ERDFILEV2.00\n  1, 3, -1, 1, 5, 0.25, -1,\nXUNITS  furlong\nEND\n1\n2\n3\n", "furlong"),
        ("PROFILE\n1 2\n", "line 1: .* not an ERD header"),
    ],
)
def test_malformed_erd_headers(tmp_path, text, match):
    f = tmp_path / "bad.erd"
    f.write_text(text)
    with pytest.raises(InputError, match=match) as exc:
        read_profile(f)
    assert "bad.erd" in str(exc.value) and "\n" not in str(exc.value)


def test_measured_spec_is_cropped_to_length():
    p = from_spec(str(MEASURED), length_m=100.0, dx_m=0.05)
    assert p.dx_m == 0.25 and p.x0_m == 478.0 and p.length_m == pytest.approx(100.0)


def test_missing_file(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        read_profile(tmp_path / "nope.csv")


def test_erd_channel_out_of_range_names_file_channel_and_count(tmp_path):
    f = tmp_path / "two.erd"
    f.write_text(
        "ERDFILEV2.00\n      2,      3,     -1,      1,      5,       0.0250,     -1,\n"
        "SHORTNAMLeft    Right\nEND\n 1 2\n 3 4\n 5 6\n"
    )
    assert read_profile(f, channel=1).provenance["channel_index"] == 1
    assert read_profile(f, channel=1).provenance["n_channels"] == 2
    for ch in (2, -1):
        with pytest.raises(
            InputError, match=rf"two.erd: channel {ch} does not exist; the file has 2"
        ):
            read_profile(f, channel=ch)
    t = tmp_path / "one.csv"
    t.write_text("0,0\n1,1\n")
    with pytest.raises(InputError, match="one.csv: channel 1 does not exist; a text profile has 1"):
        read_profile(t, channel=1)


def test_directory_is_reported_as_a_directory(tmp_path):
    with pytest.raises(InputError, match="is a directory"):
        read_profile(tmp_path)
    with pytest.raises(InputError, match="is a directory"):
        from_spec(str(tmp_path), length_m=10.0, dx_m=0.1)


@pytest.mark.parametrize("length", [0.0, -3.0, float("nan"), float("-inf")])
def test_bad_crop_length_of_a_measured_spec(length):
    with pytest.raises(InputError, match=r"length_m \(--length-m\) = .*allowed: a number > 0"):
        from_spec(str(dataset("measured", "profile_1.txt")), length_m=length, dx_m=0.1)


def test_channel_is_refused_for_generated_specs():
    with pytest.raises(InputError, match="channel"):
        from_spec("flat", length_m=10.0, dx_m=0.1, channel=1)
