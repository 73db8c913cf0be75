"""What a `set` or an instrument `entry` step may ask of an instrument: a closed list, no eval.

Each action names its instrument (by station name), its argument fields and the values it
produces, so a procedure is checked before it runs and the engine calls only these methods.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from app.engine.plan import Occurrence
from app.maths.reference import reference_azimuth_deg
from app.procedures.model import Step
from app.steps.kind import Context, Outcome, Produced, text_of
from app.storage.store import Established, StepRecord, StoredState
from drivers.protocols import Conditions, DividingHead, Gyrocompass, Platform, Quadrant, Restorable, Stand, Switch
from drivers.texts import said_in
from drivers.vocabulary import POINTINGS, QUADRANT_PLANES, SA1_POSITIONS, SENSORS, SPINDLES, Sa1Position, Spindle


@dataclass(frozen=True)
class Action:
    instrument: str
    name: str
    kind: str
    """"set" (a command) or "entry" (a reading the operator takes on the instrument)."""
    call: Callable[[Any, Any, dict[str, Any]], dict[str, Any]]
    """(the instrument, the step's value, its arguments) → the outputs; the instrument is the driver
    of the station name, which fills its role's protocol (`drivers.protocols.ROLES`)."""
    value: tuple[str, ...] | str | None = None
    """The allowed words of the step's `value`, "number" for a number, None when there is none."""
    args: dict[str, str] | None = None
    """Argument name → "number", "text" or the allowed words joined by "|"; a trailing "?" makes it
    optional."""
    outputs: dict[str, str] | None = None
    main: str | None = None
    establishes: str | None = None
    """The key of the state it sets on the bench (`app.storage.store.Established`): a resumed run
    sets the last of each key again. None: it sets nothing later steps rely on (a reading)."""


def argument_words(spec: str) -> list[str]:
    """The words an argument of spec ``spec`` (``xz|yz?``) allows."""
    return spec.removesuffix("?").split("|")


def _sa1_position(driver: Switch, value: Sa1Position, args: dict[str, Any]) -> dict[str, Any]:
    driver.set_position(value)
    return {"position": value}


NOTE = "note"
"""An action's output that is not a value: what the record must say about the step, its note (a vernier
reading far from the setting that the operator confirmed: a deviation the protocol reports)."""


def _stand_position(driver: Stand, value: None, args: dict[str, Any]) -> dict[str, Any]:
    position = driver.set_position(args["psi_deg"], args["theta_deg"], args["phi_deg"])
    outputs: dict[str, Any] = {
        "psi_deg": position.psi_deg,
        "theta_deg": position.theta_deg,
        "phi_deg": position.phi_deg,
        "from_verniers": "yes" if position.from_verniers else "no",
    }
    if position.remarks:
        outputs[NOTE] = list(position.remarks)
    return outputs


def _head_spindle(driver: DividingHead, value: Spindle, args: dict[str, Any]) -> dict[str, Any]:
    driver.set_spindle(value)
    return {"spindle": value}


def _head_mount(driver: DividingHead, value: None, args: dict[str, Any]) -> dict[str, Any]:
    driver.mount(args["axis"], args["pointing"])
    return {"axis": args["axis"], "pointing": args["pointing"]}


def _head_angle(driver: DividingHead, value: float, args: dict[str, Any]) -> dict[str, Any]:
    return {"angle_deg": driver.set_angle(value)}


def _conditions(driver: Conditions, value: None, args: dict[str, Any]) -> dict[str, Any]:
    applied = driver.apply(delay_s=args["delay_s"], noise_v=args["noise_v"])
    return {"delay_s": applied["delay_s"], "noise_v": applied["noise_v"]}


def _platform_stop(driver: Platform, value: None, args: dict[str, Any]) -> dict[str, Any]:
    driver.stop()
    return {"angle_deg": driver.angle_deg()}


def _gyro_azimuth(driver: Gyrocompass, value: None, args: dict[str, Any]) -> dict[str, Any]:
    """The sighting of the mirror on the platform: the reading A, the platform angle ε it was taken at
    (read by the step before, the platform stopped) and the station's mirror offset δ_m, recorded
    with the device's azimuth they give, Ψ_ref = A − ε − δ_m (docs/conventions.md)."""
    reading = driver.read_azimuth_deg()
    platform, offset = float(args["platform_deg"]), float(driver.mirror_offset_deg)
    return {
        "reading_deg": reading,
        "platform_deg": platform,
        "mirror_offset_deg": offset,
        "x_azimuth_deg": reference_azimuth_deg(reading, platform, offset),
    }


def _quadrant_angle(driver: Quadrant, value: None, args: dict[str, Any]) -> dict[str, Any]:
    return {"angle_deg": driver.read_angle_deg(args.get("subject"), args.get("plane"))}


ACTIONS: dict[tuple[str, str], Action] = {
    (a.instrument, a.name): a
    for a in (
        Action(
            "sa1",
            "position",
            "set",
            _sa1_position,
            value=SA1_POSITIONS,
            outputs={"position": ""},
            main="position",
            establishes="sa1",
        ),
        Action(
            "stand",
            "position",
            "set",
            _stand_position,
            args={"psi_deg": "number", "theta_deg": "number", "phi_deg": "number"},
            outputs={"psi_deg": "deg", "theta_deg": "deg", "phi_deg": "deg", "from_verniers": ""},
            establishes="stand",
        ),
        Action(
            "dividing_head",
            "spindle",
            "set",
            _head_spindle,
            value=SPINDLES,
            outputs={"spindle": ""},
            main="spindle",
            establishes="dividing_head.spindle",
        ),
        Action(
            "dividing_head",
            "mount",
            "set",
            _head_mount,
            args={"axis": "|".join(SENSORS), "pointing": "|".join(POINTINGS)},
            outputs={"axis": "", "pointing": ""},
            establishes="dividing_head.mount",
        ),
        Action(
            "dividing_head",
            "angle",
            "set",
            _head_angle,
            value="number",
            outputs={"angle_deg": "deg"},
            main="angle_deg",
            establishes="dividing_head.angle",
        ),
        Action(
            "dus_conditions",
            "apply",
            "set",
            _conditions,
            args={"delay_s": "number", "noise_v": "number"},
            outputs={"delay_s": "s", "noise_v": "V"},
            establishes="dus_conditions",
        ),
        Action("platform", "stop", "set", _platform_stop, outputs={"angle_deg": "deg"}, main="angle_deg"),
        Action(
            "gyrocompass",
            "azimuth",
            "entry",
            _gyro_azimuth,
            args={"platform_deg": "number"},
            outputs={"reading_deg": "deg", "platform_deg": "deg", "mirror_offset_deg": "deg", "x_azimuth_deg": "deg"},
            main="x_azimuth_deg",
        ),
        Action(
            "quadrant",
            "angle",
            "entry",
            _quadrant_angle,
            args={"subject": "text?", "plane": "|".join(QUADRANT_PLANES) + "?"},
            outputs={"angle_deg": "deg"},
            main="angle_deg",
        ),
    )
}


def produced_by(step: Step) -> Produced | None:
    """What the action a `set` or instrument `entry` step names produces (None: no such action)."""
    action = ACTIONS.get((step.spec.get("instrument", ""), step.spec.get("action", "")))
    if action is None:
        return None
    return Produced(action.main is not None, frozenset(action.outputs or {}) - {action.main})


def established_by(step: Step) -> str | None:
    """The key of the state the action a step names sets (None: it sets none)."""
    action = ACTIONS.get((step.spec.get("instrument", ""), step.spec.get("action", "")))
    return action.establishes if action is not None else None


def run_action(occurrence: Occurrence, ctx: Context) -> Outcome:
    """Call the step's action on its instrument: its outputs are what the step produces, and the state
    it sets is recorded with how to set it again (and what a `Restorable` instrument reports of it)."""
    spec = occurrence.step.spec
    action = ACTIONS[(spec["instrument"], spec["action"])]
    if spec.get("text"):
        ctx.operator.show(text_of(spec["text"], occurrence, ctx))
    value = ctx.values.resolve(occurrence, spec.get("value"))
    args = ctx.values.resolve(occurrence, spec.get("args") or {})
    driver = ctx.instruments[action.instrument]
    outputs = action.call(driver, value, args)
    remarks = outputs.pop(NOTE, [])
    produced: dict[str, Any] = {}
    units: dict[str, str] = {}
    for key, output in outputs.items():
        slot = "" if key == action.main else key
        produced[slot] = output
        units[slot] = (action.outputs or {}).get(key, "")
    established = None
    if action.establishes is not None:
        data: dict[str, Any] = {"action": action.name, "value": value, "args": args}
        if isinstance(driver, Restorable):
            data["instrument"] = driver.established()
        established = Established(action.establishes, action.instrument, False, data)
    note, note_said = said_in(remarks, ctx.lang) if remarks else ("", "")
    return Outcome(StepRecord("passed", note=note, note_said=note_said), produced, units, established=established)


def reestablish_action(stored: StoredState, ctx: Context) -> str:
    """Set a recorded state again: a `Restorable` instrument from what it reported, else by the same
    action with the same value and arguments (a manual instrument asks the operator, who confirms)."""
    data = stored.state.data
    action = ACTIONS[(stored.state.instrument, data["action"])]
    driver = ctx.instruments[action.instrument]
    if "instrument" in data and isinstance(driver, Restorable):
        driver.reestablish(data["instrument"])
    else:
        action.call(driver, data["value"], data["args"])
    setting = data["value"] if data["value"] is not None else ", ".join(f"{k} {v}" for k, v in data["args"].items())
    return f"{action.instrument}.{action.name} {setting}".rstrip()
