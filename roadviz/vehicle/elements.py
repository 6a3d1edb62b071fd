"""The element types a vehicle file is built from (§4.1).

A vehicle is rigid bodies (bounce, and pitch where a pitch inertia is given), axles
(unsprung masses, bounce only) and elements joining them. Each element is a table in the
file's ``[[elements]]`` array with a ``type`` and the keys listed in :data:`ELEMENT_KEYS`;
parameters are ``{ value, unit, source }`` entries read with :func:`roadviz.params.take`.

A *node* is where an element end attaches: an axle's name, ``"ground"`` (a fixed point,
e.g. the tractor's fifth wheel under a semitrailer's kingpin), a body's name together with
the end's longitudinal position ``<end>_x_m`` on it, or (leaf-spring ends only) the name
of a load leveller.

Types:

``tyre``
    Linear spring with a light viscous damper between its axle and the road; a contact
    length for envelopment and a nominal contact area; the contact never pulls.
``leaf_spring``
    Fancher-type hysteretic spring (:mod:`roadviz.vehicle.leaf`) seated on an axle, its
    ``front`` and ``rear`` ends on a body (hangers) or on a leveller.
``spring``, ``damper``
    Linear spring or viscous damper between an ``upper`` and a ``lower`` node.
``air_spring``
    Polytropic gas spring between ``upper`` and ``lower``. A levelling valve sets its
    static pressure so that it stands at its design height (zero deflection); air springs
    sharing an optional ``group`` name share one valve: their mean deflection is zero and
    their static pressures are equal (load sharing). Dynamically each bag is closed.
``leveller``
    Massless, frictionless rocker pivoted on a body, linking the leaf springs of two axles.
    Limitation: only *load-sharing* pairs are supported, i.e. the rear axle's spring must
    be ``front_arm / rear_arm`` times the front one (both envelopes) with the same
    ``beta_m``; then the pair is exactly one hysteretic spring (:mod:`roadviz.vehicle.system`).
    Other pairs are refused: they would need the leveller angle as a state of its own.

Units: every parameter must state its ``unit``, and it must be the SI unit of
:data:`UNITS` (or a spelling listed in :data:`UNIT_SPELLINGS`); values are never
converted, so ``mass_kg = { value = 11000.0, unit = "lb", ... }`` is refused by name.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from roadviz.errors import InputError
from roadviz.params import check_keys, require_positive, take

#: The SI unit each parameter key must carry; ``<end>_x_m`` keys are in metres.
UNITS: dict[str, str] = {
    "mass_kg": "kg",
    "x_m": "m",
    "pitch_inertia_kg_m2": "kg m^2",
    "stiffness_n_per_m": "N/m",
    "damping_n_s_per_m": "N s/m",
    "contact_length_m": "m",
    "contact_area_m2": "m^2",
    "upper_stiffness_n_per_m": "N/m",
    "lower_stiffness_n_per_m": "N/m",
    "beta_m": "m",
    "effective_area_m2": "m^2",
    "volume_m3": "m^3",
    "polytropic_index": "1",
    "pivot_x_m": "m",
    "front_arm_m": "m",
    "rear_arm_m": "m",
    "amplitude_m": "m",
    "frequency_hz": "Hz",
}

#: Accepted spellings of each unit of :data:`UNITS` (after ``*`` and ``·`` become spaces
#: and runs of spaces one space).
UNIT_SPELLINGS: dict[str, frozenset[str]] = {
    "kg": frozenset({"kg"}),
    "m": frozenset({"m"}),
    "kg m^2": frozenset({"kg m^2", "kg m2"}),
    "N/m": frozenset({"N/m", "N m^-1"}),
    "N s/m": frozenset({"N s/m", "Ns/m", "N s m^-1"}),
    "m^2": frozenset({"m^2", "m2"}),
    "m^3": frozenset({"m^3", "m3"}),
    "1": frozenset({"1", "-", "dimensionless"}),
    "Hz": frozenset({"Hz", "1/s", "s^-1"}),
}

#: Bounds of the ``[linearisation]`` table (SI): 0.1 to 50 mm, 0.1 to 100 Hz.
LINEARISATION_BOUNDS = {"amplitude_m": (1e-4, 5e-2), "frequency_hz": (0.1, 100.0)}

#: Parameter keys (``{value, unit, source}``) and node keys of each element type.
ELEMENT_KEYS: dict[str, dict[str, tuple[str, ...]]] = {
    "tyre": {
        "nodes": ("axle",),
        "params": (
            "stiffness_n_per_m",
            "damping_n_s_per_m",
            "contact_length_m",
            "contact_area_m2",
        ),
    },
    "leaf_spring": {
        "nodes": ("axle", "front", "rear"),
        "params": ("upper_stiffness_n_per_m", "lower_stiffness_n_per_m", "beta_m"),
    },
    "spring": {"nodes": ("upper", "lower"), "params": ("stiffness_n_per_m",)},
    "damper": {"nodes": ("upper", "lower"), "params": ("damping_n_s_per_m",)},
    "air_spring": {
        "nodes": ("upper", "lower"),
        "params": ("effective_area_m2", "volume_m3", "polytropic_index"),
    },
    "leveller": {
        "nodes": ("name", "body", "front_axle", "rear_axle"),
        "params": ("pivot_x_m", "front_arm_m", "rear_arm_m"),
    },
}

#: Parameters that must be > 0 (others may be 0 where noted).
_POSITIVE = {
    "stiffness_n_per_m",
    "contact_area_m2",
    "upper_stiffness_n_per_m",
    "lower_stiffness_n_per_m",
    "beta_m",
    "effective_area_m2",
    "volume_m3",
    "polytropic_index",
    "front_arm_m",
    "rear_arm_m",
}
_NON_NEGATIVE = {"damping_n_s_per_m", "contact_length_m"}


@dataclass(frozen=True)
class ElementSpec:
    """One parsed element: its type, node names, end positions and parameter values."""

    type: str
    where: str
    nodes: dict[str, str]
    params: dict[str, float]


def expected_unit(key: str) -> str:
    """The SI unit a parameter ``key`` must carry (:data:`UNITS`)."""
    return UNITS.get(key, "m" if key.endswith("_x_m") else "")


def _normal_unit(unit: str) -> str:
    return " ".join(unit.replace("*", " ").replace("\u00b7", " ").split()).replace(" ^", "^")


def check_units(table: dict, *, where: str) -> None:
    """Refuse a parameter whose ``unit`` is missing or is not its key's SI unit.

    ``where`` names the file and table; the message names the key, the given unit and the
    allowed one. Call after :func:`roadviz.params.take` has checked the entries' shape.
    """
    for key, entry in table.items():
        want = expected_unit(key)
        if not want or not isinstance(entry, dict):
            continue
        if "unit" not in entry:
            raise InputError(f'{where}: {key} has no unit; allowed: unit = "{want}" (SI)')
        got = entry["unit"]
        if not isinstance(got, str) or _normal_unit(got) not in UNIT_SPELLINGS[want]:
            raise InputError(f'{where}: {key} has unit {got!r}; allowed: "{want}" (SI)')


def take_si(table: dict, *, where: str, required=(), optional=()) -> dict[str, float]:
    """:func:`roadviz.params.take` with the vehicle files' stricter checks: a missing key
    is named together with the full list of required keys, and units are checked
    (:func:`check_units`)."""
    required, optional = tuple(required), tuple(optional)
    allowed = set(required) | set(optional)
    for key in table:
        if key not in allowed:
            raise InputError(
                f"{where}: unknown key '{key}' (allowed: {', '.join(sorted(allowed)) or 'none'})"
            )
    _require(table, required, where=where)
    params = take(table, where=where, required=required, optional=optional)
    check_units({k: table[k] for k in params}, where=where)
    return params


def _require(table: dict, required: tuple[str, ...], *, where: str) -> None:
    for key in required:
        if key not in table:
            raise InputError(f"{where}: missing key '{key}' (required: {', '.join(required)})")


#: Which kind of node each node key may name: bodies, axles, levellers, ``ground``.
_NODE_KINDS: dict[str, dict[str, tuple[str, ...]]] = {
    "tyre": {"axle": ("axle",)},
    "leaf_spring": {
        "axle": ("axle",),
        "front": ("ground", "body", "leveller"),
        "rear": ("ground", "body", "leveller"),
    },
    "spring": {"upper": ("ground", "body", "axle"), "lower": ("ground", "body", "axle")},
    "damper": {"upper": ("ground", "body", "axle"), "lower": ("ground", "body", "axle")},
    "air_spring": {"upper": ("ground", "body", "axle"), "lower": ("ground", "body", "axle")},
    "leveller": {"body": ("body",), "front_axle": ("axle",), "rear_axle": ("axle",)},
}


def _check_node(kind, key, node, *, where, bodies, axles, levellers) -> None:
    kinds = _NODE_KINDS[kind].get(key)
    if kinds is None:
        return
    names = {"ground": ["ground"], "body": sorted(bodies), "axle": list(axles)}
    names["leveller"] = sorted(levellers)
    allowed = [n for k in kinds for n in names[k]]
    if node in allowed:
        return
    words = [k for k in kinds if k != "ground"] + (["'ground'"] if "ground" in kinds else [])
    what = words[0] if len(words) == 1 else f"{', '.join(words[:-1])} or {words[-1]}"
    raise InputError(
        f"{where}: {key} = {node!r} is not a known {what} (allowed: {', '.join(allowed)})"
    )


def parse_element(
    table: Any,
    *,
    where: str,
    bodies: set[str],
    axles: Any = None,
    levellers: Any = None,
) -> ElementSpec:
    """Check one ``[[elements]]`` table and return its :class:`ElementSpec`.

    End positions ``<end>_x_m`` are required exactly for ends that name a body. Given the
    file's ``axles`` (and ``levellers``, the names of its leveller elements), every node
    name is checked against the bodies, axles and levellers it may name before the
    parameters are read, so that an unknown body is reported as such.
    """
    if not isinstance(table, dict):
        raise InputError(f"{where}: expected a table, got {table!r}")
    kind = table.get("type")
    if kind not in ELEMENT_KEYS:
        raise InputError(
            f"{where}: unknown element type {kind!r} (allowed: {', '.join(sorted(ELEMENT_KEYS))})"
        )
    where = f"{where} ({kind})"
    spec = ELEMENT_KEYS[kind]
    node_keys = spec["nodes"]
    nodes: dict[str, str] = {}
    for key in node_keys:
        if key not in table:
            raise InputError(
                f"{where}: missing key '{key}' "
                f"(required: {', '.join((*node_keys, *spec['params']))})"
            )
        v = table[key]
        if not isinstance(v, str) or not v:
            raise InputError(f"{where}: '{key}' must be a name (a string), got {v!r}")
        nodes[key] = v
    if kind == "leveller" and nodes["front_axle"] == nodes["rear_axle"]:
        raise InputError(
            f"{where}: front_axle = rear_axle = {nodes['front_axle']!r}; "
            f"allowed: two different axles"
        )
    if axles is not None:
        for key in node_keys:
            _check_node(
                kind,
                key,
                nodes[key],
                where=where,
                bodies=bodies,
                axles=axles,
                levellers=levellers or (),
            )
    x_keys = []
    if kind != "leveller":
        x_keys = [f"{k}_x_m" for k in node_keys if nodes[k] in bodies]
    extra = {}
    if kind == "air_spring" and "group" in table:
        g = table["group"]
        if not isinstance(g, str) or not g:
            raise InputError(f"{where}: 'group' must be a name (a string), got {g!r}")
        extra["group"] = g
    param_table = {
        k: v for k, v in table.items() if k not in ("type", "group") and k not in node_keys
    }
    params = take_si(param_table, where=where, required=(*spec["params"], *x_keys))
    for key, value in params.items():
        if key in _POSITIVE:
            require_positive(key, value, where=where)
        elif key in _NON_NEGATIVE:
            require_positive(key, value, where=where, allow_zero=True)
    if (
        kind == "leaf_spring"
        and params["lower_stiffness_n_per_m"] > params["upper_stiffness_n_per_m"]
    ):
        raise InputError(
            f"{where}: lower_stiffness_n_per_m = {params['lower_stiffness_n_per_m']:g} exceeds "
            f"upper_stiffness_n_per_m = {params['upper_stiffness_n_per_m']:g}; "
            f"allowed: lower <= upper"
        )
    if kind == "air_spring" and params["polytropic_index"] < 1.0:
        raise InputError(
            f"{where}: polytropic_index = {params['polytropic_index']:g}; allowed: 1 to 1.4"
        )
    return ElementSpec(type=kind, where=where, nodes={**nodes, **extra}, params=params)


def parse_body(name: str, table: Any, *, where: str) -> dict[str, float]:
    """A ``[bodies.<name>]`` table: ``mass_kg``, ``x_m`` and optional ``pitch_inertia_kg_m2``."""
    if not isinstance(table, dict):
        raise InputError(f"{where}: expected a table, got {table!r}")
    p = take_si(table, where=where, required=("mass_kg", "x_m"), optional=("pitch_inertia_kg_m2",))
    require_positive("mass_kg", p["mass_kg"], where=where)
    if "pitch_inertia_kg_m2" in p:
        require_positive("pitch_inertia_kg_m2", p["pitch_inertia_kg_m2"], where=where)
    return p


def parse_axle(name: str, table: Any, *, where: str) -> dict[str, float]:
    """An ``[axles.<name>]`` table: ``mass_kg`` (unsprung mass) and ``x_m``."""
    if not isinstance(table, dict):
        raise InputError(f"{where}: expected a table, got {table!r}")
    p = take_si(table, where=where, required=("mass_kg", "x_m"))
    require_positive("mass_kg", p["mass_kg"], where=where)
    return p


def check_linearisation(table: Any, *, where: str) -> dict[str, float]:
    """The ``[linearisation]`` table: ``amplitude_m`` and ``frequency_hz`` (§4.3), within
    :data:`LINEARISATION_BOUNDS` (0.1 to 50 mm, 0.1 to 100 Hz)."""
    if not isinstance(table, dict):
        raise InputError(f"{where}: expected a table, got {table!r}")
    p = take_si(table, where=where, required=("amplitude_m", "frequency_hz"))
    for k, v in p.items():
        lo, hi = LINEARISATION_BOUNDS[k]
        if not lo <= v <= hi:
            shown = (
                f"{lo * 1e3:g} to {hi * 1e3:g} mm" if k == "amplitude_m" else f"{lo:g} to {hi:g} Hz"
            )
            raise InputError(f"{where}: {k} = {v:g}; allowed: {shown}")
    return p


__all__ = [
    "ELEMENT_KEYS",
    "LINEARISATION_BOUNDS",
    "UNITS",
    "UNIT_SPELLINGS",
    "ElementSpec",
    "check_keys",
    "check_units",
    "expected_unit",
    "parse_axle",
    "parse_body",
    "parse_element",
    "take_si",
]
