"""The solver's refusals as the catalogue says them: `app.maths` depends on nothing, so its exceptions
(`AttitudeError`, `ReadingError`, `EpsNError`) carry a code and the figures of their message, and a step
that catches one says it here, by key, in the run's language and, recorded, in a protocol's."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from app.maths.attitude import AttitudeError, ReadingError
from app.maths.earth import EARTH_RATE_DPH
from app.maths.eps_n import EpsNError
from drivers.errors import said_of
from drivers.texts import Said, said, said_decimal, said_significant, said_term

Figures = Mapping[str, Any]


def _angle(value: float) -> Said:
    return said_decimal(value, 4)


def _projection_low(v: Figures) -> Said:
    return said(
        "solver.projection_low",
        measured=said_decimal(v["measured"], 4),
        measured_dph=said_decimal(v["measured"] * EARTH_RATE_DPH, 4),
        threshold=said_significant(v["threshold"]),
        threshold_dph=said_decimal(v["threshold"] * EARTH_RATE_DPH, 4),
    )


def _root_projection_low(v: Figures) -> Said:
    return said(
        "solver.root_projection_low",
        psi=_angle(v["psi_deg"]),
        projection=said_decimal(v["projection"], 4),
        projection_dph=said_decimal(v["projection"] * EARTH_RATE_DPH, 4),
        threshold=said_significant(v["threshold"]),
        threshold_dph=said_decimal(v["threshold"] * EARTH_RATE_DPH, 4),
    )


SAID: dict[tuple[type[ValueError], str], Callable[[Figures], Said]] = {
    (AttitudeError, "measured_projection_low"): _projection_low,
    (AttitudeError, "pole"): lambda v: said("solver.pole"),
    (AttitudeError, "no_root"): lambda v: said(
        "solver.no_root",
        theta=_angle(v["theta_deg"]),
        phi=_angle(v["phi_deg"]),
        eps_n=_angle(v["eps_n_deg"]),
        lat=_angle(v["lat_deg"]),
    ),
    (AttitudeError, "opposite"): lambda v: said("solver.opposite"),
    (AttitudeError, "ill_conditioned"): lambda v: said(
        "solver.ill_conditioned", gain=said_significant(v["gain"], 3), max_gain=said_significant(v["max_gain"])
    ),
    (AttitudeError, "ambiguous"): lambda v: said(
        "solver.ambiguous", first=said_decimal(v["first_deg"], 6), second=said_decimal(v["second_deg"], 6)
    ),
    (AttitudeError, "root_projection_low"): _root_projection_low,
    (AttitudeError, "projection_mismatch"): lambda v: said(
        "solver.projection_mismatch",
        psi=_angle(v["psi_deg"]),
        projection=said_decimal(v["projection"], 4),
        measured=said_decimal(v["measured"], 4),
    ),
    (AttitudeError, "monte_carlo_invalid"): lambda v: said(
        "solver.monte_carlo_invalid", invalid=v["invalid"], trials=v["trials"]
    ),
    (AttitudeError, "not_simple_root"): lambda v: said("solver.not_simple_root"),
    (AttitudeError, "no_xy_projection"): lambda v: said("solver.no_xy_projection"),
    (ReadingError, "not_finite"): lambda v: said("solver.reading_not_finite", name=v["name"]),
    (ReadingError, "g_not_positive"): lambda v: said("solver.g_not_positive", g=said_significant(v["g"])),
    (ReadingError, "a_x_beyond_g"): lambda v: said(
        "solver.a_x_beyond_g", a_x=said_significant(v["a_x"]), g=said_significant(v["g"])
    ),
    (ReadingError, "tilt_beyond_g"): lambda v: said(
        "solver.tilt_beyond_g", total=said_significant(v["total"]), g=said_significant(v["g"])
    ),
    (EpsNError, "bad_direction"): lambda v: said("eps_n.bad_direction", index=v["index"], word=v["word"]),
    (EpsNError, "bad_slope"): lambda v: said("eps_n.bad_slope", index=v["index"], word=v["word"]),
    (EpsNError, "angle_not_finite"): lambda v: said("eps_n.angle_not_finite", index=v["index"]),
    (EpsNError, "no_pair"): lambda v: said("eps_n.no_pair", direction=said_term("direction", v["direction"])),
}
"""(exception, code) → what it says, its figures to the decimals its message gives them."""


def reason_of(error: BaseException) -> Said:
    """What an error a step caught says: the solver's by its code (`SAID`), any other as `said_of` says it."""
    for kind in (AttitudeError, ReadingError, EpsNError):
        if isinstance(error, kind) and (kind, error.code) in SAID:
            return SAID[kind, error.code](error.values)
    return said_of(error)
