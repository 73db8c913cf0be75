"""The values a run has produced so far, scoped by loop iteration, and their stored form."""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from typing import Any

from app.engine.plan import Occurrence
from app.errors import NpoError
from app.procedures.model import Ref
from app.storage.store import Measurement
from drivers.texts import Said, render, said

_ITERATION = re.compile(r"\[\d+\]")
_PLAIN = (str, int, float, bool)
"""Values that resolve to themselves (exactly these types: a subclass may be a `Ref` or a mapping)."""


class MissingValue(NpoError):
    """A step needs a value an earlier step did not produce (it failed or was skipped); ``said``, why, as
    the catalogue says it (the message is its English)."""

    def __init__(self, what: Said) -> None:
        super().__init__(render(what, "en"))
        self.said = what


class Values:
    """Scope → name → {"" (the main value) or field: value}."""

    def __init__(
        self,
        parameters: Mapping[str, Any],
        site: Mapping[str, float],
        calibration: Mapping[str, float] | None = None,
        accuracy: Mapping[str, float] | None = None,
        uncertainty: Mapping[str, float] | None = None,
    ) -> None:
        self._scopes: dict[str, dict[str, dict[str, Any]]] = {
            "": {name: {"": value} for name, value in parameters.items()}
        }
        self._scopes[""]["site"] = dict(site)
        self._scopes[""]["calibration"] = dict(calibration or {})
        self._scopes[""]["accuracy"] = dict(accuracy or {})
        self._scopes[""]["uncertainty"] = dict(uncertainty or {})

    def bind(self, occurrence: Occurrence) -> None:
        for loop in occurrence.loops:
            scope = self._scopes.setdefault(loop.scope, {})
            for name, value in loop.bindings.items():
                if name not in scope:  # bound once an iteration, asked again by each of its steps
                    scope[name] = {"": value}

    def put(self, occurrence: Occurrence, name: str, produced: Mapping[str, Any]) -> None:
        self._scopes.setdefault(occurrence.scopes[-1], {})[name] = dict(produced)

    def lookup(self, occurrence: Occurrence, name: str) -> dict[str, Any] | None:
        for scope in reversed(occurrence.scopes):
            names = self._scopes.get(scope)
            found = names.get(name) if names is not None else None
            if found is not None:
                return found
        return None

    def earlier(self, occurrence: Occurrence, name: str, same_condition: bool) -> list[dict[str, Any]]:
        """What ``name`` produced in the earlier iterations of the occurrence's innermost loop, in the
        order they ran (a resumed run restored them in that order); with ``same_condition`` only those
        whose loop variables, but the repeat's number, are the occurrence's."""
        if not occurrence.loops:
            return []
        current = occurrence.scopes[-1]
        pattern = _ITERATION.sub("[]", current)
        variables = [v for v in occurrence.loops[-1].bindings if v != "repeat"] if same_condition else []
        own = self._scopes.get(current, {})
        found = []
        for scope, names in self._scopes.items():
            if scope == current:
                break
            if _ITERATION.sub("[]", scope) != pattern or name not in names:
                continue
            if all(names.get(v, {}).get("") == own.get(v, {}).get("") for v in variables):
                found.append(names[name])
        return found

    def resolve(self, occurrence: Occurrence, value: Any) -> Any:
        if value is None or type(value) in _PLAIN:  # most of a step's fields: no abstract Mapping check for them
            return value
        if isinstance(value, Ref):
            found = self.lookup(occurrence, value.name)
            key = value.field or ""
            if found is None or key not in found or found[key] is None:
                raise MissingValue(said("engine.missing_value", ref=str(value)))
            return found[key]
        if isinstance(value, Mapping):
            return {k: self.resolve(occurrence, v) for k, v in value.items()}
        if isinstance(value, list):
            return [self.resolve(occurrence, v) for v in value]
        return value

    def text_mapping(self, occurrence: Occurrence) -> dict[str, Any]:
        """Main values visible at the occurrence, for `{name}` placeholders in operator texts."""
        visible: dict[str, Any] = {}
        for scope in occurrence.scopes:
            for name, produced in self._scopes.get(scope, {}).items():
                if "" in produced:
                    visible[name] = _display(produced[""])
        return visible


def _display(value: Any) -> Any:
    if isinstance(value, float) and math.isfinite(value):
        return f"{value:.6g}"
    return value


def to_measurements(name: str, produced: Mapping[str, Any], units: Mapping[str, str]) -> list[Measurement]:
    """The stored form: the main value under `name`, each field under `name.field`."""
    stored = []
    for key, value in produced.items():
        if value is None:
            continue
        label = name if key == "" else f"{name}.{key}"
        unit = units.get(key, "")
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            stored.append(Measurement(label, text=str(value), unit=unit))
        else:
            stored.append(Measurement(label, value=float(value), unit=unit))
    return stored


def from_measurements(name: str, rows: list[Any]) -> dict[str, Any]:
    produced: dict[str, Any] = {}
    for row in rows:
        label = row["name"]
        if label == name:
            key = ""
        elif label.startswith(name + "."):
            key = label[len(name) + 1 :]
        else:
            continue
        produced[key] = row["value"] if row["value"] is not None else row["text"]
    return produced
