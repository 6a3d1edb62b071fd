"""``roadviz profile`` and ``roadviz iri``: outputs, help, and one-line errors."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from roadviz.cli import main
from roadviz.paths import dataset
from roadviz.road import read_profile

MEASURED = str(dataset("measured", "profile_1.txt"))


@pytest.mark.parametrize("spec", ["paper-1", "paper-2", "step-12mm", "flat", "iso:A", "iso:H"])
def test_profile_writes_csv(tmp_path, capsys, spec):
    out = tmp_path / "p.csv"
    assert (
        main(
            ["profile", spec, "--length-m", "60", "--dx-m", "0.1", "--seed", "4", "--out", str(out)]
        )
        == 0
    )
    lines = out.read_text().splitlines()
    assert lines[0] == "x_m,z_m" and len(lines) == 602
    p = read_profile(out)
    assert p.n == 601 and p.dx_m == pytest.approx(0.1)
    assert "wrote" in capsys.readouterr().out


def test_profile_is_reproducible_and_writes_erd(tmp_path):
    a, b = tmp_path / "a.csv", tmp_path / "b.erd"
    for f in (a, b):
        assert main(["profile", "paper-1", "--length-m", "50", "--seed", "9", "--out", str(f)]) == 0
    assert np.array_equal(read_profile(a).z_m, read_profile(b).z_m)


def test_profile_of_a_measured_file(tmp_path):
    out = tmp_path / "m.csv"
    assert main(["profile", MEASURED, "--out", str(out)]) == 0
    assert read_profile(out).n == 2177
    assert main(["profile", MEASURED, "--length-m", "100", "--out", str(out)]) == 0
    assert read_profile(out).length_m == pytest.approx(100.0)


def test_iri_text_and_json(capsys):
    assert main(["iri", MEASURED]) == 0
    text = capsys.readouterr().out
    assert text.startswith("IRI ") and "m/km" in text
    assert main(["iri", MEASURED, "--segment-m", "100", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert 1.0 < doc["iri_m_per_km"] < 10.0 and len(doc["segments"]) == 6
    assert doc["segments"][0]["start_m"] == 478.0 and doc["segments"][-1]["stop_m"] == 1022.0


@pytest.mark.parametrize(
    "argv, match",
    [
        (["profile", "iso:Z", "--out", "{tmp}/x.csv"], "iso:Z"),
        (["profile", "cobbles", "--out", "{tmp}/x.csv"], "unknown"),
        (["profile", "flat", "--length-m", "-3", "--out", "{tmp}/x.csv"], "length_m"),
        (["profile", "flat", "--dx-m", "-0.1", "--out", "{tmp}/x.csv"], "dx_m"),
        (["profile", "flat", "--out", "{tmp}/no/such/dir/x.csv"], "does not exist"),
        (["iri", "{tmp}/short.csv"], "11 m"),
        (["iri", "{tmp}/nan.csv"], "line 3"),
        (["iri", "{tmp}/missing.csv"], "no such file"),
        (["iri", MEASURED, "--segment-m", "0"], "segment_m"),
    ],
)
def test_errors_are_one_line_on_stderr(tmp_path, capsys, argv, match):
    (tmp_path / "short.csv").write_text("x_m,z_m\n" + "".join(f"{i * 0.5},0\n" for i in range(10)))
    (tmp_path / "nan.csv").write_text("0,0\n1,0\n2,nan\n")
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("roadviz: error: ") and match in err
    assert err.count("\n") == 1 and "Traceback" not in err


@pytest.mark.parametrize("cmd", ["profile", "iri"])
def test_help(capsys, cmd):
    with pytest.raises(SystemExit) as exc:
        main([cmd, "--help"])
    assert exc.value.code == 0 and "usage:" in capsys.readouterr().out


def test_subprocess_error_has_no_traceback(tmp_path):
    env = dict(os.environ, TI_SKIP_VERSION_CHECK="ON")
    root = Path(__file__).resolve().parents[1]
    r = subprocess.run(
        [sys.executable, "-m", "roadviz", "iri", str(tmp_path / "none.erd")],
        capture_output=True, text=True, cwd=root, env=env, timeout=60,
    )  # fmt: skip
    assert r.returncode == 2 and r.stderr.count("\n") == 1
    assert r.stderr.startswith("roadviz: error:") and "Traceback" not in r.stderr
