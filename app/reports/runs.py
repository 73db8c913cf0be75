"""The runs a protocol covers, read back with what is needed to interpret them.

A protocol is about stage runs: a campaign's parent run stands for its stages. Each stage run comes
with its stored procedure (parsed again from the stored text, so the report reads the procedure the
run really followed, in both languages), its station file, the loop bindings of every iteration
(the conditions of stage 2 are loop variables, not measurements) and its measurements keyed by step
path, the last attempt of a step winning.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from app.engine.plan import expand
from app.errors import NpoError
from app.procedures.loader import parse
from app.procedures.model import Procedure
from app.procedures.naming import path_name
from app.procedures.nodes import ProcedureError
from app.station import Station, parse_station
from app.storage.store import Store


@dataclass(frozen=True)
class StageRun:
    info: dict[str, Any]
    """`Store.show_run`."""
    procedure: Procedure | None
    """None when the stored text cannot be parsed by this software."""
    station: Station | None
    bindings: Mapping[str, Mapping[str, Any]]
    """Loop scope (``conditions[3]``) → its variables (``speed_dps``, ``repeat``, …)."""
    measured: Mapping[str, Mapping[str, dict[str, Any]]]
    """Step path → measurement name → the stored row."""
    final_states: Mapping[str, str]
    """Step path → the state of its last attempt."""

    @property
    def run_id(self) -> int:
        return int(self.info["run_id"])

    @property
    def name(self) -> str:
        return str(self.info["procedure"])

    def value(self, path: str, name: str) -> float | None:
        row = self.measured.get(path, {}).get(name)
        return None if row is None else row["value"]

    def row(self, path: str, name: str) -> dict[str, Any] | None:
        return self.measured.get(path, {}).get(name)

    def text(self, path: str, name: str) -> str | None:
        """A value stored as text (a word: which estimate, which sampling)."""
        row = self.measured.get(path, {}).get(name)
        return None if row is None or row.get("text") is None else str(row["text"])

    def loop_scopes(self, loop_id: str, within: str = "") -> list[str]:
        """The iterations of a loop, in order: of a top-level one ``positions[1]``, ``positions[2]``, …;
        of one inside the iteration ``within`` (``azimuths[2]``) ``azimuths[2].conditions[1]``, …"""
        prefix = f"{within}.{loop_id}[" if within else f"{loop_id}["
        return sorted(
            (scope for scope in self.bindings if scope.startswith(prefix) and "." not in scope[len(prefix) :]),
            key=lambda scope: int(scope[len(prefix) : -1]),
        )

    def title(self, lang: str) -> str:
        if self.procedure is not None:
            return self.procedure.title.get(lang)
        return str(self.info["procedure"])

    def step_name(self, path: str, lang: str) -> str:
        """The name of the step recorded at ``path`` (`app.procedures.naming`)."""
        return path_name(self.procedure, path, lang)


def stage_run_ids(store: Store, run_ids: Sequence[int]) -> list[int]:
    """The stage runs meant: a run with stages of its own (a campaign) stands for them. All must be
    of one device: a protocol is about one item."""
    if not run_ids:
        raise NpoError("give at least one run id")
    stages: list[int] = []
    devices: dict[str, int] = {}
    for run_id in run_ids:
        row = store.run_row(run_id)
        children = store.child_runs(run_id)
        devices.setdefault(row["device"], run_id)
        stages.extend(children or [run_id])
    if len(devices) > 1:
        listed = ", ".join(f"{device} (run {run})" for device, run in devices.items())
        raise NpoError(f"the runs are of different devices: {listed}; a protocol covers one device")
    return sorted(set(stages))


def _station(text: str, run_id: int) -> Station | None:
    if not text.strip():
        return None
    try:
        return parse_station(text, f"station file of run {run_id}")
    except NpoError:
        return None


def _bindings(procedure: Procedure | None, parameters: Mapping[str, Any]) -> dict[str, Mapping[str, Any]]:
    if procedure is None:
        return {}
    try:
        plan = expand(procedure, parameters)
    except NpoError:
        return {}
    return {loop.scope: loop.bindings for occurrence in plan for loop in occurrence.loops}


def load_stage_run(store: Store, run_id: int) -> StageRun:
    info = store.show_run(run_id)
    row = store.run_row(run_id)
    try:
        procedure: Procedure | None = parse(row["procedure_text"], row["procedure_path"] or info["procedure"])
    except ProcedureError:
        procedure = None
    return StageRun(
        info,
        procedure,
        _station(row["station_text"], run_id),
        _bindings(procedure, info["parameters"]),
        store.final_measurements(run_id),
        store.final_states(run_id),
    )
