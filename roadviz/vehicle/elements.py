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
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from roadviz.errors import InputError
from roadviz.params import check_keys, require_positive, take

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


def parse_element(table: Any, *, where: str, bodies: set[str]) -> ElementSpec:
    """Check one ``[[elements]]`` table and return its :class:`ElementSpec`.

    End positions ``<end>_x_m`` are required exactly for ends that name a body.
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
            raise InputError(f"{where}: missing key '{key}'")
        v = table[key]
        if not isinstance(v, str) or not v:
            raise InputError(f"{where}: '{key}' must be a name (a string), got {v!r}")
        nodes[key] = v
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
    params = take(param_table, where=where, required=(*spec["params"], *x_keys), optional=())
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
    p = take(table, where=where, required=("mass_kg", "x_m"), optional=("pitch_inertia_kg_m2",))
    require_positive("mass_kg", p["mass_kg"], where=where)
    if "pitch_inertia_kg_m2" in p:
        require_positive("pitch_inertia_kg_m2", p["pitch_inertia_kg_m2"], where=where)
    return p


def parse_axle(name: str, table: Any, *, where: str) -> dict[str, float]:
    """An ``[axles.<name>]`` table: ``mass_kg`` (unsprung mass) and ``x_m``."""
    if not isinstance(table, dict):
        raise InputError(f"{where}: expected a table, got {table!r}")
    p = take(table, where=where, required=("mass_kg", "x_m"))
    require_positive("mass_kg", p["mass_kg"], where=where)
    return p


def check_linearisation(table: Any, *, where: str) -> dict[str, float]:
    """The ``[linearisation]`` table: ``amplitude_m`` and ``frequency_hz`` (§4.3)."""
    if not isinstance(table, dict):
        raise InputError(f"{where}: expected a table, got {table!r}")
    p = take(table, where=where, required=("amplitude_m", "frequency_hz"))
    for k, v in p.items():
        require_positive(k, v, where=where)
    return p


__all__ = ["ELEMENT_KEYS", "ElementSpec", "check_keys", "parse_axle", "parse_body", "parse_element"]
