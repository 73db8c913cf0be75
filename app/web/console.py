"""The console as one application object: what `npo serve` configured (the station, the database,
who must sign in), the station's run manager, the sessions, the templates and the shipped
procedures, with the helpers every router of `app.web.routes` shares."""

from __future__ import annotations

import datetime as dt
import re
import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import jinja2
from fastapi import HTTPException, Request
from fastapi.responses import HTMLResponse, RedirectResponse, Response
from starlette.datastructures import FormData

from app.errors import NpoError
from app.procedures.model import Procedure
from app.procedures.naming import path_name, step_name
from app.procedures.shipped import PROCEDURES_DIR
from app.reports.budgets import stage1_coverage
from app.reports.runs import StageRun, load_stage_run
from app.reports.sections.registry import load_reported
from app.reports.signing import Signer
from app.session import stored_procedure
from app.station import Station
from app.storage.store import Store, count_states
from app.web import i18n
from app.web.hosts import HostPolicy
from app.web.lab import Lab
from app.web.limits import FieldTooLong, check_fields
from app.web.pages import environment, fmt, fmt_seconds
from app.web.runs import Actor, RunManager
from app.web.security import LazyToken, Sessions, SessionsFull, WebSession, same_origin, token_ok
from app.web.throttle import SignInThrottle
from drivers import texts


class HeldLocally(NpoError):
    """The station's run is not all on the lab's server yet: its protocol is provisional, from the journal."""


@dataclass
class Console:
    """What `npo serve` configured, and what the routers share (``request.app.state.console``)."""

    db_path: Path | str
    """A SQLite file, or a lab server's postgresql:// URL."""
    station: Station
    require_sign_in: bool
    operator_sim: bool = False
    lang: str = "ru"
    procedures_dir: Path = PROCEDURES_DIR
    hosts: HostPolicy = field(default_factory=lambda: HostPolicy.serving("127.0.0.1", 8000))
    """The Host names it answers to (`npo serve` gives its address, port and --allowed-host)."""
    throttle: SignInThrottle = field(default_factory=SignInThrottle)
    signer: Signer | None = None
    """Signs the protocols the console issues (the station's signing: section; None: unsigned)."""
    journal: Path | None = None
    """With a lab server's URL: the station's journal, its runs written through it (`app.web.lab`)."""
    closing: threading.Event = field(init=False, default_factory=threading.Event)
    """Set when the server shuts down: the event streams end."""
    lab: Lab = field(init=False)
    manager: RunManager = field(init=False)
    sessions: Sessions = field(init=False)
    env: jinja2.Environment = field(init=False)
    _procedures: dict[str, Procedure] = field(init=False, default_factory=dict)

    def __post_init__(self) -> None:
        self.lab = Lab(self.db_path, self.station.station_id, self.journal)
        self.manager = RunManager(self.db_path, self.station, operator_sim=self.operator_sim, lab=self.lab)
        self.sessions = Sessions(self.lang)
        self.env = environment()

    @property
    def simulator(self) -> bool:
        """The station is a simulator's (`npo serve --sim`, or the file `npo sim` wrote)."""
        return self.manager.simulated

    # ------------------------------------------------------------------ requests
    def context(self, request: Request, **values: Any) -> dict[str, Any]:
        session = current_session(request)
        lang = lang_of(request)

        def t(key: str, **shown: object) -> str:
            return i18n.text(key, lang, **shown)

        active = self.manager.active
        return {
            "request": request,
            "t": t,
            "lang": lang,
            "csrf": LazyToken(lambda: session_of(request).csrf),
            "user": session.user if session is not None else None,
            "console": self,
            "active_run": active.run_id if active else None,
            "held": self.lab.held(),
            "fmt_seconds": lambda s: fmt_seconds(s, lang),
            "term": lambda kind, key: texts.term(kind, key, lang),
            "said": lambda stored, stored_said: texts.rendered(stored, stored_said, lang),
            "qty": lambda value, unit: texts.quantity(value, unit, lang, "\u00a0"),
            "value_of": lambda value, unit: texts.number(value, unit, lang),
            "dec": lambda value, digits: texts.decimal(value, digits, lang),
            "num": lambda value: fmt(value, lang),
            "lim": lambda low, high, unit="": texts.limits(low, high, unit, lang),
            "binding": lambda name, value: texts.binding(name, value, lang),
            "step_name": lambda procedure, path: path_name(procedure, path, lang),
            "path": request.url.path,
            "query": request.url.query,
            **values,
        }

    def page(self, request: Request, template: str, status: int = 200, **values: Any) -> HTMLResponse:
        html = self.fragment(request, template, **values)
        return HTMLResponse(html, status_code=status, headers={"Cache-Control": "no-store"})

    def fragment(self, request: Request, template: str, **values: Any) -> str:
        return self.env.get_template(template).render(self.context(request, **values))

    # ------------------------------------------------------------------ procedures
    def shipped(self) -> list[Procedure]:
        """The shipped procedures that load and match their protocol sections, by file name."""
        found = []
        for path in sorted(self.procedures_dir.glob("*.yaml")):
            if path.stem not in self._procedures:
                try:
                    self._procedures[path.stem] = load_reported(path)
                except NpoError:
                    continue
            found.append(self._procedures[path.stem])
        return found

    def procedure_named(self, name: str) -> Procedure:
        for procedure in self.shipped():
            if procedure.id == name or Path(procedure.source).stem == name:
                return procedure
        raise NpoError(f"no shipped procedure {name!r}")

    # ------------------------------------------------------------------ the station and its runs
    def station_rows(self) -> list[dict[str, Any]]:
        today = dt.date.today()
        return [
            {
                "name": config.name,
                "driver": config.driver,
                "connection": config.connection,
                "serial": config.serial,
                "due": config.calibration_due.isoformat() if config.calibration_due else None,
                "overdue": config.calibration_due is not None and config.calibration_due < today,
            }
            for config in self.station.instruments.values()
        ]

    def run_info(self, run_id: int, *, lab: bool = False) -> dict[str, Any]:
        """A stored run with its stages (a campaign's), their final states and who did each step: one
        of the station's, or with ``lab`` one of the laboratory's by the server's id (`app.web.lab`)."""
        with Store(self.lab.server if lab else self.lab.records) as store:
            info = store.show_run(run_id)
            info["children"] = [store.show_run(child) for child in info["child_runs"]]
            info["final_states"] = {r: store.final_states(r) for r in [run_id, *info["child_runs"]]}
            for run in [info, *info["children"]]:
                run["followed"] = _followed(store, run["run_id"])
        info["lab"] = lab
        info["who"] = {} if lab else self.manager.accounts.step_users(run_id)
        for child in [] if lab else info["children"]:
            info["who"].update(self.manager.accounts.step_users(child["run_id"]))
        return info

    def where_of(self, info: dict[str, Any]) -> Path | str:
        """The database a run's page was read from."""
        return self.lab.server if info.get("lab") else self.lab.records

    def results_of(self, info: dict[str, Any], lang: str | None = None) -> dict[str, Any]:
        """The run's checks and its steps' counts; with ``lang`` (a finished run's page) also the
        calibration constants it found and its checks grouped by stage and by condition (a loop's
        iteration), in that language."""
        runs = [info] + info["children"]
        checks = [dict(m, run_id=r["run_id"]) for r in runs for m in r["measurements"] if m["verdict"] is not None]
        counts = count_states(state for states in info["final_states"].values() for state in states.values())
        return {
            "checks": checks,
            "counts": counts,
            "failed": sum(1 for c in checks if c["verdict"] == "fail"),
            "conditional": sum(1 for c in checks if c["verdict"] == "conditional"),
            "constants": self._constants(runs, self.where_of(info)) if lang else [],
            "stages": [self._stage(r, lang, self.where_of(info)) for r in (info["children"] or [info])] if lang else [],
        }

    def _constants(self, runs: list[dict[str, Any]], db: Path | str) -> list[dict[str, Any]]:
        """The calibration constants found (stage 1): each sensor's zero and scale before and after
        trimming, with U = k·u from the stored standard uncertainty, k = t_p(ν) as the protocols take it
        (app.reports.budgets.stage1_coverage)."""
        found: dict[tuple[str, str], dict[str, Any]] = {}
        with Store(db) as store:
            coverage = stage1_coverage(store, [run["run_id"] for run in runs])
            for run in runs:
                for record in store.calibration_records(run["run_id"]):
                    row = found.setdefault(
                        (record["sensor"], record["quantity"]),
                        {"sensor": record["sensor"], "quantity": record["quantity"], "unit": record["unit"]},
                    )
                    u = record["uncertainty"]
                    k, _ = coverage[(run["run_id"], record["sensor"], record["quantity"], record["phase"])]
                    row[record["phase"]] = (record["value"], None if u is None else k * u)
        return list(found.values())

    def _stage(self, run: dict[str, Any], lang: str, db: Path | str) -> dict[str, Any]:
        """A stage's checks by condition: the checks of each iteration of its innermost loop together
        (stage 2's ``azimuths[2].conditions[3]``), labelled with the values of its loops, the steps
        outside a loop first."""
        with Store(db) as store:
            stage = load_stage_run(store, run["run_id"])
        steps = {step.id: step for step in (stage.procedure.walk() if stage.procedure else ())}
        groups: dict[str, dict[str, Any]] = {}
        for m in run["measurements"]:
            if m["verdict"] is None:
                continue
            scope = _iteration(m["step_path"])
            group = groups.setdefault(
                scope,
                {
                    "scope": scope,
                    "number": ".".join(str(n) for n in _scope_number(scope)),
                    "bindings": _bindings(stage, scope),
                    "checks": [],
                },
            )
            step_id = m["step_path"].rsplit(".", 1)[-1]
            step = steps.get(step_id)
            check = m["name"].rsplit(".", 1)[-1]
            if step is not None and (step.title is not None or check not in texts.terms("check", lang)):
                label = step_name(step, lang)
            else:
                label = texts.term("check", check, lang)
            group["checks"].append(dict(m, run_id=run["run_id"], label=label))
        listed = sorted(groups.values(), key=lambda g: (g["scope"] != "", _scope_number(g["scope"])))
        for group in listed:
            group["failed"] = sum(1 for c in group["checks"] if c["verdict"] == "fail")
            group["conditional"] = sum(1 for c in group["checks"] if c["verdict"] == "conditional")
        return {
            "run_id": run["run_id"],
            "title": stage.title(lang),
            "status": run["status"],
            "groups": listed,
            "checks": sum(len(g["checks"]) for g in listed),
            "failed": sum(g["failed"] for g in listed),
        }

    def protocol_of(self, run_id: int, lang: str, *, lab: bool = False) -> tuple[Path | str, int]:
        """Where the protocol of a run is issued and read, and the run's id there: the server's, of
        the station's run once the server holds every record of it and its stages (`app.web.lab`);
        `HeldLocally` before."""
        if lab or not self.lab.journaled:
            return self.lab.server, run_id
        with Store(self.lab.records) as store:
            runs = store.campaign_runs(run_id)
        held = self.lab.held_of(runs)
        on_server = self.lab.on_server(run_id)
        if held or on_server is None:
            raise HeldLocally(i18n.text("lab.run_held", lang, run_id=run_id, count=held))
        return self.lab.server, on_server

    def live_of(self, run_id: int) -> dict[str, Any] | None:
        """The live run's snapshot, if it is ``run_id``."""
        snap = self.manager.snapshot()
        if snap is None or snap["run_id"] != run_id:
            return None
        return snap


def _scope_number(scope: str) -> tuple[int, ...]:
    """``positions[12]`` → (12,), ``azimuths[2].conditions[3]`` → (2, 3): the conditions in the order they ran."""
    return tuple(int(number) for number in re.findall(r"\[(\d+)\]", scope))


def _iteration(path: str) -> str:
    """The innermost loop iteration a step ran in: ``azimuths[2].conditions[3].series`` →
    ``azimuths[2].conditions[3]``; "" outside a loop."""
    return path[: path.rindex("]") + 1] if "]" in path else ""


def _bindings(stage: StageRun, scope: str) -> dict[str, Any]:
    """The values of every loop around ``scope``, the outer first (an inner loop's ``repeat`` wins)."""
    values: dict[str, Any] = {}
    for end in (i + 1 for i, character in enumerate(scope) if character == "]"):
        values.update(stage.bindings.get(scope[:end], {}))
    return values


def console_of(request: Request) -> Console:
    return request.app.state.console  # type: ignore[no-any-return]


def current_session(request: Request) -> WebSession | None:
    """The request's session, None when it has none (and needs none yet)."""
    return request.state.web_session  # type: ignore[no-any-return]


def session_of(request: Request) -> WebSession:
    """The request's session, made now if it has none (the response sets its cookie)."""
    session = current_session(request)
    if session is None:
        try:
            session = console_of(request).sessions.new()
        except SessionsFull:
            raise HTTPException(503, i18n.text("sessions.full", console_of(request).lang)) from None
        request.state.web_session = session
    return session


def lang_of(request: Request) -> str:
    session = current_session(request)
    return session.lang if session is not None else console_of(request).lang


def actor_of(request: Request, operator_name: str | None = None) -> Actor:
    session = current_session(request)
    if session is not None and session.user is not None:
        return Actor(session.user, True)
    return Actor(operator_name or "console", False)


def is_htmx(request: Request) -> bool:
    return request.headers.get("hx-request") == "true"


def see_other(url: str, request: Request | None = None) -> Response:
    if request is not None and is_htmx(request):
        return Response(status_code=204, headers={"HX-Redirect": url})
    return RedirectResponse(url, status_code=303)


async def checked_form(request: Request) -> FormData:
    """The POSTed form, refused (403) without this session's CSRF token or from another origin, and
    (400) with a field beyond its length (`app.web.limits`)."""
    form = await request.form()
    token = form.get("csrf_token") or request.headers.get("x-csrf-token")
    origin_ok = same_origin(request.headers, request.url.scheme, console_of(request).hosts.accepts)
    if not origin_ok or not token_ok(current_session(request), str(token or "")):
        raise HTTPException(403, i18n.text("csrf.bad", lang_of(request)))
    try:
        check_fields(form, lang_of(request))
    except FieldTooLong as error:
        raise HTTPException(400, str(error)) from None
    return form


def _followed(store: Store, run_id: int) -> Procedure | None:
    """The procedure a stored run followed, to name its steps; None when this software cannot read it."""
    try:
        return stored_procedure(store, run_id)
    except NpoError:
        return None
