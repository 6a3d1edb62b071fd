"""The four criteria of §2.4 on hand-computable inputs."""

import numpy as np
import pytest

from roadviz import damage
from roadviz.damage import DamageConstants, load_damage_constants
from roadviz.errors import InputError

C = DamageConstants()


def test_shipped_constants_are_the_papers():
    c = load_damage_constants()
    assert (c.k1, c.n1, c.k2, c.n2, c.k3, c.n3) == (2.8e19, 4.8, 1.3e-14, 5.1, 3.6, 1.08)
    assert c.stress_unit_pa == 1000.0


def test_two_constant_axles_by_hand():
    # Two wheels of 40 kN and 60 kN on 0.05 m^2 each, at three stations.
    forces = np.array([[40e3, 60e3]] * 3)
    area = np.array([0.05, 0.05])
    np.testing.assert_allclose(damage.aggregate_force_n(forces), 100e3)
    # sigma = 800 kPa and 1200 kPa: 100 * (800**4.8 + 1200**4.8) / 2.8e19 %
    by_hand = 100 * (800.0**4.8 + 1200.0**4.8) / 2.8e19
    np.testing.assert_allclose(damage.fatigue_stress_pct(forces, area, C), by_hand, rtol=1e-12)


def test_strain_miner_sum_by_hand_ignores_compression():
    peaks = np.array([[1e-4, 2e-4, -5e-5, 0.0, 1.5e-4, 1e-6]])
    by_hand = 100 * ((1e-4) ** 5.1 + (2e-4) ** 5.1 + (1.5e-4) ** 5.1 + (1e-6) ** 5.1) / 1.3e-14
    np.testing.assert_allclose(damage.strain_fatigue_pct(peaks, C), by_hand, rtol=1e-12)


def test_permanent_deformation_by_hand():
    stress = np.array([[50e3, 80e3], [0.0, -10.0]])
    d = 0.2
    expected = 3.6 * d * ((50e3 / 2e9) ** 1.08 + (80e3 / 2e9) ** 1.08)
    got = damage.permanent_deformation_m(stress, d, C)
    np.testing.assert_allclose(got, [expected, 0.0], rtol=1e-12)


def test_wheel_in_the_air_does_no_stress_damage():
    forces = np.array([[-1.0, 0.0]])
    assert damage.fatigue_stress_pct(forces, np.array([0.05, 0.05]), C)[0] == 0.0


def test_bad_constant_file_names_the_key(tmp_path):
    f = tmp_path / "d.toml"
    f.write_text(
        "[fatigue_stress]\nk1 = { value = -1.0, source = 's' }\nn1 = { value = 4.8, source = 's' }\n"
        "stress_unit = { value = 1000.0, source = 's' }\n"
        "[strain_fatigue]\nk2 = { value = 1.0, source = 's' }\nn2 = { value = 5.1, source = 's' }\n"
        "[permanent_deformation]\nk3 = { value = 1.0, source = 's' }\nn3 = { value = 1.0, source = 's' }\n"
        "effective_modulus = { value = 1.0, source = 's' }\n"
    )
    with pytest.raises(InputError, match="k1"):
        load_damage_constants(f)
    f.write_text(f.read_text().replace("[strain_fatigue]", "[strain_fatigue]\nbogus = 1"))
    with pytest.raises(InputError, match="unknown key 'bogus'"):
        load_damage_constants(f)
