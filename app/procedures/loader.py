"""Loading a procedure file: structure first (keys, types), then meaning (`app.procedures.check`)."""

from __future__ import annotations

import hashlib
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import yaml

from app.engine.plan import PlanTooLong
from app.errors import NpoError
from app.procedures import decision
from app.procedures import fields as f
from app.procedures.check import check
from app.procedures.model import Parameter, Procedure, Step, Text
from app.procedures.nodes import Problems, ProcedureError, items, kind_name, mapping_document, read_text, scalar, where
from app.procedures.stand_limits import stand_limit_problems
from app.steps.registry import KINDS

SCHEMA = "npo-procedure/1"
TOP_LEVEL = {"schema", "id", "version", "title", "description", "decision_rule", "instruments", "parameters", "steps"}


def _step(node: yaml.Node, reader: f.Reader, seen_ids: set[str]) -> Step | None:
    if not isinstance(node, yaml.MappingNode):
        reader.bad(node, f"a step must be a mapping with id and kind, found {kind_name(node)}")
        return None
    raw = dict(items(node, reader.source, reader.problems))
    step_id = f.ident(reader, raw["id"]) if "id" in raw else reader.bad(node, "the step has no id")
    name = scalar(raw["kind"]) if "kind" in raw and isinstance(raw["kind"], yaml.ScalarNode) else None
    kind = KINDS.get(name) if isinstance(name, str) else None
    if kind is None:
        reader.bad(raw.get("kind", node), f"unknown step kind {name!r}; use one of {', '.join(KINDS)}")
        return None
    if isinstance(step_id, str):
        if step_id in seen_ids:
            reader.bad(raw["id"], f"the step id '{step_id}' is used twice at this level")
        seen_ids.add(step_id)
    spec: dict[str, Any] = dict(kind.defaults)
    children: tuple[Step, ...] = ()
    for key, value_node in raw.items():
        if key in ("id", "kind"):
            continue
        if key == "title":
            spec_title = f.text(reader, value_node)
            spec["title"] = spec_title
        elif key == "steps" and kind.body:
            children = _steps(value_node, reader)
        elif key in kind.fields:
            spec[key] = kind.fields[key](reader, value_node)
        else:
            reader.bad(
                value_node, f"unknown key '{key}' for a {kind.name} step; allowed: {', '.join(kind.allowed_keys())}"
            )
    for key in kind.required:
        if key not in raw:
            reader.bad(node, f"the {kind.name} step '{step_id}' lacks '{key}'")
    if kind.body and "steps" not in raw:
        reader.bad(node, f"the {kind.name} '{step_id}' lacks 'steps'")
    if kind.exactly_one and sum(key in raw for key in kind.exactly_one) != 1:
        reader.bad(
            node,
            f"the {kind.name} '{step_id}' needs exactly one of {' or '.join(repr(k) for k in kind.exactly_one)}",
        )
    if not isinstance(step_id, str):
        return None
    title = spec.pop("title", None)
    return Step(
        step_id, kind.name, where(node, reader.source), title if isinstance(title, Text) else None, spec, children
    )


def _steps(node: yaml.Node, reader: f.Reader) -> tuple[Step, ...]:
    if not isinstance(node, yaml.SequenceNode) or not node.value:
        reader.bad(node, f"'steps' must be a non-empty list of steps, found {kind_name(node)}")
        return ()
    seen: set[str] = set()
    steps = (_step(child, reader, seen) for child in node.value)
    return tuple(step for step in steps if step is not None)


def _parameter(name: str, node: yaml.Node, reader: f.Reader) -> Parameter:
    location = where(node, reader.source)
    if not isinstance(node, yaml.MappingNode):
        return Parameter(name, f.value(reader, node), "", None, location)
    raw = dict(items(node, reader.source, reader.problems))
    for key in raw:
        if key not in ("value", "unit", "title"):
            reader.bad(raw[key], f"unknown key '{key}' for parameter '{name}'; allowed: value, unit, title")
    if "value" not in raw:
        reader.bad(node, f"the parameter '{name}' has no value")
    value_node = raw.get("value")
    if isinstance(value_node, yaml.SequenceNode):
        default: Any = f.list_of(f.value)(reader, value_node)
    else:
        default = f.value(reader, value_node) if value_node is not None else None
    unit = f.string(reader, raw["unit"]) if "unit" in raw else ""
    title = f.text(reader, raw["title"]) if "title" in raw else None
    return Parameter(
        name, default, unit if isinstance(unit, str) else "", title if isinstance(title, Text) else None, location
    )


def parse(text: str, source: str) -> Procedure:
    """The procedure's structure, every structural problem reported at once."""
    problems = Problems()
    reader = f.Reader(source, problems)
    root, raw = mapping_document(text, source, "a procedure", problems)
    for key, node in raw.items():
        if key not in TOP_LEVEL:
            reader.bad(node, f"unknown key '{key}'; allowed: {', '.join(sorted(TOP_LEVEL))}")
    for key in ("id", "version", "title", "steps"):
        if key not in raw:
            reader.bad(root, f"the procedure lacks '{key}'")
    if "schema" in raw and scalar(raw["schema"]) != SCHEMA:
        reader.bad(raw["schema"], f"unknown schema {scalar(raw['schema'])!r}; this software reads {SCHEMA}")
    version_node = raw.get("version")
    version = str(scalar(version_node)) if isinstance(version_node, yaml.ScalarNode) else ""
    if version_node is not None and not isinstance(version_node, yaml.ScalarNode):
        reader.bad(version_node, "the version must be a single value such as 1.2")
    parameters = {}
    if "parameters" in raw:
        parameter_map = raw["parameters"]
        if isinstance(parameter_map, yaml.MappingNode):
            for name, node in items(parameter_map, source, problems):
                if not f.IDENT.match(name):
                    reader.bad(node, f"'{name}' is not a name of lower-case letters, digits and _")
                parameters[name] = _parameter(name, node, reader)
        else:
            reader.bad(parameter_map, f"'parameters' must be a mapping, found {kind_name(parameter_map)}")
    instruments = f.list_of(f.ident, non_empty=False)(reader, raw["instruments"]) if "instruments" in raw else []
    procedure_id = f.ident(reader, raw["id"]) if "id" in raw else ""
    title = f.text(reader, raw["title"]) if "title" in raw else Text("", "")
    description = f.text(reader, raw["description"]) if "description" in raw else None
    steps = _steps(raw["steps"], reader) if "steps" in raw else ()
    decision_rule = decision.rule(reader, raw["decision_rule"]) if "decision_rule" in raw else None
    problems.raise_if_any()
    return Procedure(
        id=procedure_id,
        version=version,
        title=title,
        description=description if isinstance(description, Text) else None,
        instruments=tuple(instruments),
        parameters=parameters,
        steps=steps,
        source=source,
        text=text,
        sha256=hashlib.sha256(text.encode("utf-8")).hexdigest(),
        decision_rule=decision_rule if isinstance(decision_rule, str) else None,
    )


def load(path: str | Path, text: str | None = None, *, includes: Mapping[str, str] | None = None) -> Procedure:
    """Parse and check a procedure (and the procedures a campaign includes) before anything runs.

    ``text`` stands in for the file's content, and ``includes`` (the including step's id → text;
    ``stage1/sub`` for an include of an include) for the included files': a resumed run reloads
    exactly what it started with and reads no file at all.
    """
    path = Path(path)
    procedure = parse(read_text(path, "procedure file") if text is None else text, str(path))
    children = {}
    for step in procedure.walk():
        if KINDS[step.kind].includes:
            child_path = path.parent / step.spec["file"]
            if includes is not None:
                if step.id not in includes:
                    raise ProcedureError(
                        [(step.where, f"the run's record holds no text of {step.spec['file']}, which this step runs")]
                    )
                inner = {
                    key.partition("/")[2]: value for key, value in includes.items() if key.startswith(f"{step.id}/")
                }
                children[step.id] = load(child_path, includes[step.id], includes=inner)
                continue
            if not child_path.is_file():
                raise ProcedureError([(step.where, f"the procedure file {child_path} does not exist")])
            children[step.id] = load(child_path)
    procedure = Procedure(**{**procedure.__dict__, "children": children})
    check(procedure)
    defaults = {name: parameter.default for name, parameter in procedure.parameters.items()}
    try:
        problems = stand_limit_problems(procedure, defaults)
    except PlanTooLong as error:
        raise ProcedureError([(error.where, error.detail)]) from None
    except NpoError:
        problems = []  # a plan that the defaults cannot make is reported by the run that is given its parameters
    if problems:
        raise ProcedureError(problems)
    return procedure


def included(procedure: Procedure, prefix: str = "") -> Iterator[tuple[str, Procedure]]:
    """The procedures ``procedure`` includes, deepest last, each with its key for `load`'s ``includes``."""
    for step_id, child in procedure.children.items():
        key = f"{prefix}{step_id}"
        yield key, child
        yield from included(child, f"{key}/")
