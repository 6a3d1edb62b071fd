"""Vehicle files, static equilibrium and the ``modes`` CLI (§4.1, Table 1)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from roadviz.cli import main
from roadviz.errors import InputError
from roadviz.vehicle import SHIPPED, default_vehicle, load_vehicle, vehicle_path
from roadviz.vehicle.system import GRAVITY_MPS2

TANDEM = vehicle_path("tandem-leaf").read_text()


def _write(tmp_path, text, name="bad.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_vehicles_load_and_carry_their_weight(name):
    v = load_vehicle(vehicle_path(name))
    loads = v.static_wheel_loads_n()
    assert loads.shape == (v.n_axles,)
    assert np.all(loads > 0)
    assert v.gross_weight_n == pytest.approx(loads.sum())
    # wheels plus fixed supports (the fifth wheel) carry the whole weight
    total = v.system.mass[[lab.endswith(".bounce") for lab in v.system.labels]].sum()
    assert loads.sum() + v.support_loads_n().sum() == pytest.approx(GRAVITY_MPS2 * total, rel=1e-12)
    assert v.total_weight_n == pytest.approx(GRAVITY_MPS2 * total)
    assert v.tyre_contact_length_m.shape == v.tyre_contact_area_m2.shape == (v.n_axles,)


def test_default_tandem_geometry_and_loads():
    v = default_vehicle()
    assert v.name == "tandem-leaf" and v.n_axles == 2
    assert v.axle_offsets_m[0] > v.axle_offsets_m[1]  # leading axle first
    assert v.axle_offsets_m[0] - v.axle_offsets_m[1] == pytest.approx(1.4)
    loads = v.static_wheel_loads_n()
    assert np.all((loads > 40e3) & (loads < 60e3))
    assert loads[0] == pytest.approx(loads[1])  # the load leveller shares the load equally
    assert v.system.mass[v.system.labels.index("sprung_mass.bounce")] == 11000.0


def test_same_axle_loads_across_shipped_vehicles():
    ref = default_vehicle().static_wheel_loads_n()
    air = load_vehicle(vehicle_path("tandem-air")).static_wheel_loads_n()
    qc = load_vehicle(vehicle_path("quarter-car")).static_wheel_loads_n()
    np.testing.assert_allclose(air, ref, rtol=1e-9)
    np.testing.assert_allclose(qc, ref[:1], rtol=1e-4)


def test_every_parameter_has_a_source():
    import tomllib

    for name in SHIPPED:
        doc = tomllib.loads(vehicle_path(name).read_text())
        entries = []

        def walk(node, entries=entries):
            if isinstance(node, dict):
                if "value" in node:
                    entries.append(node)
                else:
                    for v in node.values():
                        walk(v)
            elif isinstance(node, list):
                for v in node:
                    walk(v)

        walk(doc)
        assert entries and all(e.get("source", "").strip() for e in entries)


def test_air_tandem_sources_are_its_own():
    """tandem-air has no leaf springs, leveller or Table 1 tuning of its own: its header
    and sources must not describe tandem-leaf's as if they were its own."""
    import tomllib

    text = vehicle_path("tandem-air").read_text()
    header = text.split('name = "tandem-air"')[0].lower()
    assert "four-leaf suspension" not in header and "six degrees" not in header
    doc = tomllib.loads(text)
    sources = [
        e["source"]
        for part in (
            [doc["linearisation"]],
            doc["bodies"].values(),
            doc["axles"].values(),
            doc["elements"],
        )
        for table in part
        for e in table.values()
        if isinstance(e, dict)
    ]
    assert sources
    for src in sources:
        low = src.lower()
        assert not low.startswith("tuned") and "leveller" not in low, src
    assert all(s.startswith("unused") for s in (e["source"] for e in doc["linearisation"].values()))


BAD = [
    ("mass_kg = { value = 11000.0", "mass_kg = { value = -11000.0", "mass_kg", "> 0"),
    ("mass_kg = { value = 400.0", "mass_kg = { value = 0.0", "mass_kg", "> 0"),
    (
        'stiffness_n_per_m = { value = 1.52e6, unit = "N/m", source = "dual',
        'stiffness_n_per_m = { value = 0.0, unit = "N/m", source = "dual',
        "stiffness_n_per_m",
        "> 0",
    ),
    (
        "upper_stiffness_n_per_m = { value = 0.74e6",
        "upper_stiffness_n_per_m = { value = -1.0",
        "upper_stiffness_n_per_m",
        "> 0",
    ),
    ('type = "leveller"', 'type = "magic"', "type", "allowed: air_spring, damper"),
    ("[bodies.sprung_mass]\n", '[bodies.sprung_mass]\ncolour = "red"\n', "colour", "allowed:"),
    ('front_axle = "front"', 'front_axle = "middle"', "front_axle", "allowed: front, rear"),
    ('rear_axle = "rear"', 'rear_axle = "fifth"', "rear_axle", "allowed: front, rear"),
    ('axle = "front"\nstiffness', 'axle = "nowhere"\nstiffness', "axle", "allowed: front, rear"),
    ("[linearisation]\n", "[linearisation]\nwobble = 1\n", "wobble", "allowed:"),
]


@pytest.mark.parametrize(("old", "new", "key", "allowed"), BAD)
def test_bad_vehicle_files_are_refused_in_one_line(tmp_path, old, new, key, allowed):
    assert old in TANDEM
    p = _write(tmp_path, TANDEM.replace(old, new, 1))
    with pytest.raises(InputError) as exc:
        load_vehicle(p)
    msg = str(exc.value)
    assert "\n" not in msg
    assert str(p) in msg and key in msg and allowed in msg


UNIT_BAD = [
    (
        'mass_kg = { value = 11000.0, unit = "kg"',
        'mass_kg = { value = 11000.0, unit = "lb"',
        "bodies.sprung_mass",
        "mass_kg",
        "'lb'",
        '"kg"',
    ),
    (
        'beta_m = { value = 1.25e-3, unit = "m"',
        'beta_m = { value = 1.25e-3, unit = "mm"',
        "elements[3] (leaf_spring)",
        "beta_m",
        "'mm'",
        '"m"',
    ),
    (
        'stiffness_n_per_m = { value = 1.52e6, unit = "N/m"',
        'stiffness_n_per_m = { value = 1.52e6, unit = "kN/m"',
        "elements[0] (tyre)",
        "stiffness_n_per_m",
        "'kN/m'",
        '"N/m"',
    ),
    (
        'frequency_hz = { value = 18.0, unit = "Hz"',
        'frequency_hz = { value = 18.0, unit = "rad/s"',
        "linearisation",
        "frequency_hz",
        "'rad/s'",
        '"Hz"',
    ),
    (
        'pitch_inertia_kg_m2 = { value = 134750.0, unit = "kg m^2"',
        'pitch_inertia_kg_m2 = { value = 134750.0, unit = "kg"',
        "bodies.sprung_mass",
        "pitch_inertia_kg_m2",
        "'kg'",
        '"kg m^2"',
    ),
    (
        'front_x_m = { value = 1.2, unit = "m"',
        'front_x_m = { value = 1.2, unit = "in"',
        "elements[3] (leaf_spring)",
        "front_x_m",
        "'in'",
        '"m"',
    ),
]


@pytest.mark.parametrize(("old", "new", "table", "key", "given", "allowed"), UNIT_BAD)
def test_wrong_units_are_refused_by_name(tmp_path, old, new, table, key, given, allowed):
    """Values are never converted: a unit other than the key's SI unit is an error naming
    the file, the table, the key, the given unit and the allowed one."""
    assert old in TANDEM
    p = _write(tmp_path, TANDEM.replace(old, new, 1))
    with pytest.raises(InputError) as exc:
        load_vehicle(p)
    msg = str(exc.value)
    assert "\n" not in msg
    for part in (str(p), table, key, given, f"allowed: {allowed}"):
        assert part in msg


def test_units_are_required_and_spellings_accepted(tmp_path):
    """A missing unit is refused (the loader requires every parameter to state it);
    equivalent spellings of the SI unit load to the same vehicle."""
    p = _write(
        tmp_path,
        TANDEM.replace(
            'mass_kg = { value = 400.0, unit = "kg", ', "mass_kg = { value = 400.0, ", 1
        ),
    )
    with pytest.raises(
        InputError, match=r"axles.front: mass_kg has no unit; allowed: unit = \"kg\""
    ):
        load_vehicle(p)
    text = (
        TANDEM.replace('unit = "N s/m"', 'unit = "N*s/m"')
        .replace('unit = "N/m"', 'unit = "N m^-1"')
        .replace('unit = "kg m^2"', 'unit = "kg m2"')
    )
    assert text != TANDEM
    alt = load_vehicle(_write(tmp_path, text, "alt.toml"))
    np.testing.assert_array_equal(
        alt.static_wheel_loads_n(), default_vehicle().static_wheel_loads_n()
    )


@pytest.mark.parametrize(
    ("old", "new", "allowed"),
    [
        ("amplitude_m = { value = 2.5e-3", "amplitude_m = { value = 2.5e-5", "0.1 to 50 mm"),
        ("amplitude_m = { value = 2.5e-3", "amplitude_m = { value = 0.2", "0.1 to 50 mm"),
        ("frequency_hz = { value = 18.0", "frequency_hz = { value = 0.01", "0.1 to 100 Hz"),
        ("frequency_hz = { value = 18.0", "frequency_hz = { value = 180.0", "0.1 to 100 Hz"),
    ],
)
def test_linearisation_is_bounded(tmp_path, old, new, allowed):
    p = _write(tmp_path, TANDEM.replace(old, new, 1))
    with pytest.raises(InputError, match=f"linearisation: .*allowed: {allowed}") as exc:
        load_vehicle(p)
    assert str(p) in str(exc.value)


def test_unknown_nodes_and_same_axles_are_named(tmp_path):
    # a two-node element whose body does not exist: the body is reported, not its x key
    p = _write(
        tmp_path,
        TANDEM.replace(
            'type = "spring"\nupper = "sprung_mass"', 'type = "spring"\nupper = "chassis"', 1
        ),
    )
    with pytest.raises(InputError) as exc:
        load_vehicle(p)
    msg = str(exc.value)
    assert "upper = 'chassis' is not a known body, axle or 'ground'" in msg
    assert "allowed: ground, sprung_mass, front, rear" in msg and "upper_x_m" not in msg
    # a leaf-spring end naming nothing known
    p = _write(tmp_path, TANDEM.replace('rear = "rocker"', 'rear = "rockr"', 1), "leaf.toml")
    with pytest.raises(
        InputError,
        match="rear = 'rockr' is not a known body, leveller or 'ground' "
        r"\(allowed: ground, sprung_mass, rocker\)",
    ):
        load_vehicle(p)
    # a leveller on one axle twice: said first, before its springs are looked for
    p = _write(
        tmp_path, TANDEM.replace('rear_axle = "rear"', 'rear_axle = "front"', 1), "same.toml"
    )
    with pytest.raises(
        InputError, match="front_axle = rear_axle = 'front'; allowed: two different axles"
    ):
        load_vehicle(p)
    # a leveller named like a body
    p = _write(tmp_path, TANDEM.replace('"rocker"', '"front"'), "clash.toml")
    with pytest.raises(InputError, match="leveller name 'front' is already used"):
        load_vehicle(p)


def test_missing_keys_are_named(tmp_path):
    text = TANDEM.replace(
        'beta_m = { value = 1.25e-3, unit = "m", source = "tuned (Table 1); Fancher relaxation '
        'length, of the order of the few-millimetre values measured on truck leaf springs" }\n',
        "",
    )
    assert text != TANDEM
    p = _write(tmp_path, text)
    with pytest.raises(InputError, match="missing key 'beta_m'") as exc:
        load_vehicle(p)
    assert str(p) in str(exc.value)
    # the message lists every required key
    assert "(required: upper_stiffness_n_per_m, lower_stiffness_n_per_m, beta_m, front_x_m)" in str(
        exc.value
    )
    p1 = _write(
        tmp_path,
        TANDEM.replace('x_m = { value = 1.0, unit = "m"', 'x_n = { value = 1.0, unit = "m"', 1),
        "b1.toml",
    )
    with pytest.raises(InputError, match="unknown key 'x_n'"):
        load_vehicle(p1)
    p1 = _write(
        tmp_path, TANDEM.replace("[axles.front]\nmass_kg", "[axles.front]\nmass", 1), "b1.toml"
    )
    with pytest.raises(InputError, match=r"axles.front: .*mass.*"):
        load_vehicle(p1)
    p1 = _write(
        tmp_path, TANDEM.replace('type = "tyre"\naxle = "front"\n', 'type = "tyre"\n', 1), "b3.toml"
    )
    with pytest.raises(
        InputError,
        match=r"missing key 'axle' \(required: axle, stiffness_n_per_m, damping_n_s_per_m, "
        r"contact_length_m, contact_area_m2\)",
    ):
        load_vehicle(p1)
    p2 = _write(tmp_path, TANDEM.replace("[linearisation]", "[linearisatio]"), "b2.toml")
    with pytest.raises(InputError, match="linearisatio"):
        load_vehicle(p2)


def test_missing_source_and_unsupported_vehicle(tmp_path):
    p = _write(
        tmp_path, TANDEM.replace('source = "§4.1: rigid 11 tonne', 'sauce = "§4.1: rigid 11 tonne')
    )
    with pytest.raises(InputError, match="sauce"):
        load_vehicle(p)
    # no fifth wheel: a body on a rocker tandem has no pitch stiffness
    cut = TANDEM.split('[[elements]]\ntype = "spring"')[0]
    with pytest.raises(InputError, match="no static equilibrium"):
        load_vehicle(_write(tmp_path, cut, "free.toml"))


def test_leveller_needs_load_sharing_springs(tmp_path):
    text = TANDEM.replace("rear_arm_m = { value = 0.2", "rear_arm_m = { value = 0.25")
    with pytest.raises(InputError, match="front_arm/rear_arm"):
        load_vehicle(_write(tmp_path, text))


def test_unknown_shipped_name():
    with pytest.raises(InputError, match="allowed: tandem-leaf, tandem-air, quarter-car"):
        vehicle_path("bicycle")


def test_cli_modes_table_and_json(capsys):
    assert main(["modes"]) == 0
    out = capsys.readouterr().out
    assert "18.0" in out and "Axles bouncing in phase" in out
    assert main(["modes", "--vehicle", "quarter-car", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert isinstance(data, list) and len(data) == 2
    assert {"frequency_hz", "damping_ratio", "description"} <= set(data[0])
    assert data[0]["overdamped"] is False and data[0]["decay_rate_per_s"] > 0
    assert main(["modes"]) == 0
    assert "linearised at one amplitude and frequency for all modes" in capsys.readouterr().out


def test_cli_errors_are_one_line(tmp_path, capsys):
    p = _write(tmp_path, TANDEM.replace("mass_kg = { value = 11000.0", "mass_kg = { value = -1.0"))
    assert main(["modes", "--vehicle", str(p)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("roadviz: error: ")
    assert "Traceback" not in err and "mass_kg" in err
    assert main(["modes", "--vehicle", str(tmp_path / "none.toml")]) == 2
    assert "no such file" in capsys.readouterr().err
