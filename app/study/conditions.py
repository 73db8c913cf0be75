"""The conditions of the accuracy study: the simulator's factors, the default plan, and a YAML file of them.

A condition is one setting of every factor the study varies (the ДУС zero offset, delay and noise, the
comparator hysteresis, the platform speed and number of turns, the voltmeter's sampling rate) and of the
defects the bidirectional scheme does not cancel (an axis tilt, a reverse speed that differs, a drifting
bias). A plan is the list of conditions to run, each tagged with the groups it belongs to (the sweep of
one factor around the nominal, the full grid), and the noise-free defect sweeps (app.study.systematics).

The default plan is one-factor-at-a-time sweeps around a nominal condition (the simulator's default
engineering model: zero −55 mV, delay 0.2 s, noise 1 mV, hysteresis ±50 mV, 6 °/s, 2 turns, 10 samples/s) and a
small full grid of speed × turns × noise, so that each factor's effect is seen alone and two interactions
(speed with noise, turns with speed) are seen at all.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from app.errors import NpoError
from app.procedures.nodes import Problems, compose, kind_name, scalar, where

SWEPT_FACTORS = ("zero_v", "delay_s", "noise_v", "hysteresis_v", "speed_dps", "turns")
"""The factors of the issue, each swept alone around the nominal."""
DEFECTS = ("axis_tilt_deg", "rev_speed_ratio", "drift_v_per_s")
"""The defects the bidirectional scheme does not cancel (app.study.systematics)."""
DWELL_MARGIN_S = 0.1
"""How long past the delay the platform stands at each stop, so the delayed signal has settled."""


@dataclass(frozen=True)
class Condition:
    """One setting of the simulated bench for a series (units in the names).

    ``keep_trips_after_stop``: the drive reports every comparator trip, also those the delayed signal
    makes after the platform has stopped, at the stop angle; the study drops them unless told to keep
    them (to show what keeping them costs).
    """

    zero_v: float = -0.055
    delay_s: float = 0.2
    noise_v: float = 0.001
    hysteresis_v: float = 0.05
    speed_dps: float = 6.0
    turns: int = 2
    sample_rate_hz: float = 10.0
    latitude_deg: float = 55.75
    axis_tilt_deg: float = 0.0
    rev_speed_ratio: float = 1.0
    drift_v_per_s: float = 0.0
    keep_trips_after_stop: bool = False

    @property
    def dwell_s(self) -> float:
        """The stand at each stop: the delayed signal must settle before the platform reverses."""
        return self.delay_s + DWELL_MARGIN_S

    @property
    def series_time_s(self) -> float:
        """The duration of the whole series: both directions and the stands after each."""
        turn_deg = 360.0 * self.turns
        return turn_deg / self.speed_dps + turn_deg / (self.speed_dps * self.rev_speed_ratio) + 2.0 * self.dwell_s

    def problems(self) -> list[tuple[str, str]]:
        """(field, message) for every value the simulator cannot run; empty when it can."""
        found: list[tuple[str, str]] = []
        positive = ("speed_dps", "sample_rate_hz", "rev_speed_ratio")
        non_negative = ("delay_s", "noise_v", "hysteresis_v", "axis_tilt_deg")
        for name in positive:
            if not getattr(self, name) > 0.0:
                found.append((name, f"{name} must be positive, not {getattr(self, name)!r}"))
        for name in non_negative:
            if not getattr(self, name) >= 0.0:
                found.append((name, f"{name} must not be negative, not {getattr(self, name)!r}"))
        if self.turns < 1:
            found.append(("turns", f"turns must be at least 1, not {self.turns}"))
        if not abs(self.latitude_deg) < 89.0:
            found.append(("latitude_deg", f"latitude {self.latitude_deg}° leaves no horizontal Earth rate"))
        if self.axis_tilt_deg >= 10.0:
            found.append(("axis_tilt_deg", f"an axis tilt of {self.axis_tilt_deg}° is not a small defect"))
        return found


FIELD_TYPES: dict[str, type] = {
    f.name: {"int": int, "bool": bool, "float": float}[str(f.type)] for f in dataclasses.fields(Condition)
}
"""Each field's type, for reading a conditions file (dataclass field types are strings here)."""


@dataclass(frozen=True)
class Case:
    """A condition of the plan and the groups it is reported in (a factor's sweep, the grid, custom)."""

    condition: Condition
    groups: tuple[str, ...]


@dataclass(frozen=True)
class Plan:
    """What a study runs: the conditions (each once) and the values of each defect to sweep."""

    nominal: Condition
    cases: tuple[Case, ...]
    systematics: Mapping[str, tuple[float, ...]] = field(default_factory=dict)


DEFAULT_SWEEPS: dict[str, tuple[float, ...]] = {
    "zero_v": (-0.3, -0.055, 0.0, 0.1, 0.3),
    "delay_s": (0.0, 0.1, 0.2, 0.5, 1.0),
    "noise_v": (3e-5, 1e-4, 3e-4, 1e-3, 3e-3, 1e-2),
    "hysteresis_v": (0.01, 0.02, 0.05, 0.1, 0.2),
    "speed_dps": (2.0, 3.0, 6.0, 12.0, 24.0),
    "turns": (1, 2, 4, 8),
}
DEFAULT_GRID: dict[str, tuple[float, ...]] = {"speed_dps": (3.0, 12.0), "turns": (1, 4), "noise_v": (1e-4, 1e-3)}
DEFAULT_EXTRA: tuple[dict[str, Any], ...] = (
    {"speed_dps": 24.0, "keep_trips_after_stop": True},
    {"hysteresis_v": 0.02, "noise_v": 1e-2},
)
"""Two conditions at the comparator method's edge: the trips made after a stop kept (at 24 °/s, those
of the last 4.8° of each direction), and noise half the hysteresis, whose chatter the debouncing of
app.maths.eps_n must absorb."""
DEFAULT_SYSTEMATICS: dict[str, tuple[float, ...]] = {
    "axis_tilt_deg": (0.0, 0.05, 0.1, 0.2, 0.5, 1.0),
    "rev_speed_ratio": (0.9, 0.95, 0.98, 1.0, 1.02, 1.05, 1.1),
    "drift_v_per_s": (-2e-4, -1e-4, -5e-5, 0.0, 5e-5, 1e-4, 2e-4),
}


def build_plan(
    nominal: Condition,
    sweeps: Mapping[str, Sequence[Any]],
    grid: Mapping[str, Sequence[Any]],
    extra: Iterable[Mapping[str, Any]],
    systematics: Mapping[str, Sequence[float]],
) -> Plan:
    """The cases in a stable order, each condition once with every group it belongs to."""
    groups: dict[Condition, list[str]] = {nominal: ["nominal"]}

    def add(condition: Condition, group: str) -> None:
        tags = groups.setdefault(condition, [])
        if group not in tags:
            tags.append(group)

    for factor, values in sweeps.items():
        for value in values:
            add(dataclasses.replace(nominal, **{factor: value}), factor)
    if grid:
        names = list(grid)
        for combination in itertools.product(*(grid[name] for name in names)):
            add(dataclasses.replace(nominal, **dict(zip(names, combination))), "grid")
    for overrides in extra:
        add(dataclasses.replace(nominal, **overrides), "custom")
    cases = tuple(Case(condition, tuple(tags)) for condition, tags in groups.items())
    return Plan(nominal, cases, {name: tuple(float(v) for v in values) for name, values in systematics.items()})


def default_plan() -> Plan:
    return build_plan(Condition(), DEFAULT_SWEEPS, DEFAULT_GRID, DEFAULT_EXTRA, DEFAULT_SYSTEMATICS)


# ---------------------------------------------------------------- the conditions file
SECTIONS = ("nominal", "sweeps", "grid", "conditions", "systematics")


def _yaml11_number(text: str) -> float | str:
    """YAML 1.1 reads ``1e-3`` (no dot) as a string; a study's noise levels are written so, so take it."""
    try:
        return float(text)
    except ValueError:
        return text


class _Reader:
    """Turns the located YAML of a conditions file into values, collecting every problem with its place."""

    def __init__(self, source: str) -> None:
        self.source = source
        self.problems = Problems()

    def bad(self, node: yaml.Node, message: str) -> None:
        self.problems.add(where(node, self.source), message)

    def entries(self, node: yaml.Node, allowed: Sequence[str], what: str) -> Iterator[tuple[str, yaml.Node]]:
        """The mapping's known keys, each once, with their value nodes; the others are problems."""
        seen: set[str] = set()
        for key_node, value_node in node.value:
            key = scalar(key_node) if isinstance(key_node, yaml.ScalarNode) else None
            if not isinstance(key, str):
                self.bad(key_node, f"{what}: a key must be a word")
            elif key in seen:
                self.bad(key_node, f"{what}: the key '{key}' appears twice")
            elif key not in allowed:
                self.bad(key_node, f"{what}: unknown key '{key}'; the keys are {', '.join(allowed)}")
            else:
                seen.add(key)
                yield key, value_node

    def value(self, name: str, node: yaml.Node) -> Any:
        kind = FIELD_TYPES[name]
        value = scalar(node) if isinstance(node, yaml.ScalarNode) else None
        if kind is bool:
            if isinstance(value, bool):
                return value
            self.bad(node, f"{name} must be true or false, not {kind_name(node)}")
            return None
        if isinstance(value, str):
            value = _yaml11_number(value)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            self.bad(node, f"{name} must be a number, not {kind_name(node)}")
            return None
        if kind is int and value != int(value):
            self.bad(node, f"{name} must be a whole number, not {value!r}")
            return None
        return kind(value)

    def checked(
        self, base: Condition, overrides: dict[str, Any], node: yaml.Node, nodes: Mapping[str, yaml.Node] | None = None
    ) -> Condition:
        """The base with the overrides; every value of theirs the simulator cannot run is reported at its
        own node (from ``nodes``, by field) or else at ``node`` (the base's own problems are its own)."""
        condition = dataclasses.replace(base, **overrides)
        for name, message in condition.problems():
            if name in overrides:
                self.bad((nodes or {}).get(name, node), message)
        return condition

    def overrides(self, node: yaml.Node, what: str) -> tuple[dict[str, Any], dict[str, yaml.Node]]:
        """The fields a mapping sets, and the node of each (to point at a value the simulator refuses)."""
        if not isinstance(node, yaml.MappingNode):
            self.bad(node, f"{what} must be a mapping of fields, not {kind_name(node)}")
            return {}, {}
        found: dict[str, Any] = {}
        nodes: dict[str, yaml.Node] = {}
        for key, value_node in self.entries(node, list(FIELD_TYPES), what):
            value = self.value(key, value_node)
            if value is not None:
                found[key], nodes[key] = value, value_node
        return found, nodes

    def lists(self, node: yaml.Node, what: str, allowed: Sequence[str], nominal: Condition) -> dict[str, list[Any]]:
        if not isinstance(node, yaml.MappingNode):
            self.bad(node, f"{what} must map field names to lists of values, not {kind_name(node)}")
            return {}
        found: dict[str, list[Any]] = {}
        for key, value_node in self.entries(node, allowed, what):
            if not isinstance(value_node, yaml.SequenceNode) or not value_node.value:
                self.bad(value_node, f"{what}: {key} must be a non-empty list of values, not {kind_name(value_node)}")
                continue
            values = []
            for item in value_node.value:
                value = self.value(key, item)
                if value is not None:
                    self.checked(nominal, {key: value}, item)
                    values.append(value)
            found[key] = values
        return found


def parse_plan(text: str, source: str) -> Plan:
    """A plan from the text of a conditions file; every problem is named with file:line:column.

    Sections (all optional; a file with only ``nominal`` runs just that condition):
    ``nominal`` (fields over the defaults), ``sweeps`` (field → values, one factor at a time),
    ``grid`` (field → values, every combination), ``conditions`` (a list of field mappings over the
    nominal), ``systematics`` (defect → values, run noise-free).
    """
    root = compose(text, source)
    reader = _Reader(source)
    if not isinstance(root, yaml.MappingNode):
        reader.bad(root, f"a conditions file is a mapping of {', '.join(SECTIONS)}, not {kind_name(root)}")
        reader.problems.raise_if_any()
    sections = dict(reader.entries(root, SECTIONS, "conditions file"))
    nominal = Condition()
    if "nominal" in sections:
        overrides, nodes = reader.overrides(sections["nominal"], "nominal")
        nominal = reader.checked(nominal, overrides, sections["nominal"], nodes)
    sweeps = reader.lists(sections["sweeps"], "sweeps", list(FIELD_TYPES), nominal) if "sweeps" in sections else {}
    grid = reader.lists(sections["grid"], "grid", list(FIELD_TYPES), nominal) if "grid" in sections else {}
    extra: list[dict[str, Any]] = []
    if "conditions" in sections:
        node = sections["conditions"]
        if isinstance(node, yaml.SequenceNode):
            for item in node.value:
                overrides, nodes = reader.overrides(item, "each of conditions")
                reader.checked(nominal, overrides, item, nodes)
                extra.append(overrides)
        else:
            reader.bad(node, f"conditions must be a list of field mappings, not {kind_name(node)}")
    systematics = (
        {} if "systematics" not in sections else reader.lists(sections["systematics"], "systematics", DEFECTS, nominal)
    )
    reader.problems.raise_if_any()
    return build_plan(nominal, sweeps, grid, extra, systematics)


def load_plan(path: str | Path) -> Plan:
    """A plan from a conditions file (see parse_plan); an unreadable file is an NpoError too."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as error:
        raise NpoError(f"{path}: cannot read the conditions file: {error}") from None
    return parse_plan(text, str(path))
