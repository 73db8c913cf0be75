"""The method's own limits on the KPA-5 stand's positions, enforced before a run.

The stand sets Ψ within 0…360°, Θ within ±40° and Φ within ±50°; beyond the method's tilt limit
(±20° by default: the seed keeps Θ and Φ within ±(15…20)°) the seed's system may admit two azimuths
and its εN loses the accuracy the method relies on. A procedure states its own tilt limit as the
parameter ``tilt_limit_deg``. Every position a ``stand`` ``position`` step would be given — its loop's
values laid out with the parameters — is checked, and a position beyond a limit is reported at the
parameter that gives the value (its file:line:col), else at the step's argument.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from app.engine.plan import expand
from app.procedures.model import Procedure, Ref, Step, Where

TILT_LIMIT_DEG = 20.0
"""The method's limit on |Θ| and |Φ| unless the procedure's ``tilt_limit_deg`` says otherwise."""
TILT_LIMIT_PARAMETER = "tilt_limit_deg"
KPA5_RANGES_DEG = {"psi_deg": (0.0, 360.0), "theta_deg": (-40.0, 40.0), "phi_deg": (-50.0, 50.0)}
"""The stand's ranges: Ψ 0…360° (360 itself is 0), Θ ±40°, Φ ±50°."""
_SYMBOLS = {"psi_deg": "Ψ", "theta_deg": "Θ", "phi_deg": "Φ"}


def _loops_by_id(procedure: Procedure) -> dict[str, Step]:
    return {step.id: step for step in procedure.walk() if step.kind == "loop"}


def _where(procedure: Procedure, step: Step, arg: str, loops: Mapping[str, Step], loop_ids: list[str]) -> Where:
    """The parameter that gives the argument's values, else the argument itself, else the step."""
    given = step.spec.get("args", {}).get(arg)
    if isinstance(given, Ref):
        for loop_id in reversed(loop_ids):
            matrix = loops[loop_id].spec.get("matrix") or {}
            source = matrix.get(given.name)
            if isinstance(source, Ref) and source.name in procedure.parameters:
                return procedure.parameters[source.name].where
            if given.name in matrix:
                return loops[loop_id].where
        return given.where
    return step.where


def stand_limit_problems(procedure: Procedure, parameters: Mapping[str, Any]) -> list[tuple[Where, str]]:
    """Each position beyond the stand's ranges or the tilt limit, once per value and where it comes from."""
    limit = parameters.get(TILT_LIMIT_PARAMETER, TILT_LIMIT_DEG)
    if isinstance(limit, bool) or not isinstance(limit, (int, float)) or not 0 < limit <= 90:
        where = (
            procedure.parameters[TILT_LIMIT_PARAMETER].where if TILT_LIMIT_PARAMETER in procedure.parameters else None
        )
        return [
            (where or Where(procedure.source, 1, 1), f"{TILT_LIMIT_PARAMETER} must be a number of degrees in (0, 90]")
        ]
    loops = _loops_by_id(procedure)
    problems: dict[tuple[Where, str], None] = {}
    for occurrence in expand(procedure, parameters):
        step = occurrence.step
        if step.kind != "set" or (step.spec.get("instrument"), step.spec.get("action")) != ("stand", "position"):
            continue
        bindings: dict[str, Any] = {}
        for loop in occurrence.loops:
            bindings.update(loop.bindings)
        loop_ids = [loop.loop_id for loop in occurrence.loops]
        for arg, (low, high) in KPA5_RANGES_DEG.items():
            given = step.spec.get("args", {}).get(arg)
            value = bindings.get(given.name) if isinstance(given, Ref) else given
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                continue  # a value the run computes, or one the step's own check refuses
            symbol = _SYMBOLS[arg]
            message = None
            if not low <= value <= high:
                message = f"the stand position {symbol} = {value:g}° is outside the KPA-5 range {low:g}…{high:g}°"
            elif arg != "psi_deg" and abs(value) > limit:
                message = (
                    f"the stand position {symbol} = {value:g}° is beyond the method's tilt limit ±{limit:g}° "
                    f"({TILT_LIMIT_PARAMETER}): the seed's system may admit two azimuths there"
                )
            if message is not None:
                problems[(_where(procedure, step, arg, loops, loop_ids), message)] = None
    return list(problems)
