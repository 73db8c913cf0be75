"""What a resumed run does before it goes on, so it gives the answer an uninterrupted run would.

* **The group is restarted.** Steps that must run together in one physical state form a group (a
  loop's iteration, a `group` step: `Occurrence.group`). A run interrupted in the middle of one
  restarts it from its first step; the attempts made in it so far stay in the record, superseded.
* **The state is set again.** Every state a step set (`Established`: SA1's position, the stand, the
  dividing head, the ДУС conditions, the trims) is recorded with it. Before it goes on, the run sets
  again the last of each key, in the order they were first set, through the kind of step that set it
  (`StepKind.reestablish`): an automatic instrument is set, a simulated one put back exactly where it
  was (`drivers.protocols.Restorable`), a manual one asked of the operator, who confirms. What holds:
  the states of this run, those of the campaign's earlier stages for an instrument this procedure
  uses and has not set itself yet, and the device's own (its trims) whichever stage set them. A state
  the next steps set themselves before anything else (a stand position's first steps set the stand
  and SA1) is left to them.
"""

from __future__ import annotations

from collections.abc import Collection, Iterable, Mapping, Sequence

from app.engine.plan import Occurrence
from app.steps.registry import KINDS
from app.storage.store import StoredState

TEXTS: Mapping[str, Mapping[str, str]] = {
    "en": {
        "restarted": "Resuming: {group} is run again from its first step (the run was interrupted at {path}).",
        "setting": "Resuming: setting again what the next steps rely on.",
        "set": "Set again: {what} (as {path} left it).",
    },
    "ru": {
        "restarted": "Продолжение прогона: {group} выполняется заново с первого шага (прогон был прерван на {path}).",
        "setting": "Продолжение прогона: восстанавливается то, на что опираются следующие шаги.",
        "set": "Восстановлено: {what} (как оставил шаг {path}).",
    },
}


def text(lang: str, key: str, **values: object) -> str:
    return TEXTS[lang if lang in TEXTS else "en"][key].format(**values)


def interrupted_group(
    plan: Sequence[Occurrence], finished: Collection[str], recorded: Collection[str]
) -> Occurrence | None:
    """The first occurrence not finished, when its group has steps recorded before it (the run was
    interrupted in the group's middle, which must then restart); None otherwise."""
    first = next((occurrence for occurrence in plan if occurrence.path not in finished), None)
    if first is None or not first.group:
        return None
    for occurrence in plan:
        if occurrence is first:
            return None
        if occurrence.group == first.group and occurrence.path in recorded:
            return first
    return None


def set_by_themselves(segment: Iterable[Occurrence]) -> set[str]:
    """The keys the steps from here set first, before any step that reads or asks anything."""
    keys = set()
    for occurrence in segment:
        kind = KINDS[occurrence.step.kind]
        key = kind.establishes(occurrence.step)
        if not kind.sets_only or key is None:
            break
        keys.add(key)
    return keys


def to_reestablish(
    states: Sequence[StoredState],
    run_id: int,
    instruments: Collection[str],
    own: Collection[str],
    open_names: Collection[str],
) -> list[StoredState]:
    """The last state of each key that still holds (the module doc), in the order they were set.

    ``states``: those of the campaign's runs, in order; ``run_id``: the run that goes on, whose
    procedure uses ``instruments``; ``own``: keys its next steps set themselves; ``open_names``: the
    instruments the bench has open. An earlier stage's state of the bench holds for an instrument
    this run uses but has not set itself yet (a stage that set up the dividing head again has left
    the one before's behind)."""
    set_here = {stored.state.instrument for stored in states if stored.run_id == run_id}
    latest: dict[str, StoredState] = {}
    for stored in states:
        state = stored.state
        holds = state.lasting or (
            state.instrument in instruments and (stored.run_id == run_id or state.instrument not in set_here)
        )
        if holds:
            latest[state.key] = stored
    return [
        stored
        for stored in sorted(latest.values(), key=lambda stored: stored.step_id)
        if stored.state.key not in own
        and stored.state.instrument in open_names
        and KINDS[stored.kind].reestablish is not None
    ]
