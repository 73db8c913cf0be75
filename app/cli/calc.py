"""`npo calc`: the orientation mathematics on the command line (attitude, εN, gravity, reference)."""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

from app.cli.arguments import finite_number
from app.csvinput import Row, read_rows
from app.errors import InputError, NpoError
from app.maths import attitude, earth
from app.maths.eps_n import DIRECTIONS, SLOPES, EpsNError, Event, eps_n_from_events
from app.maths.reference import NOMINAL_MIRROR_OFFSET_DEG, reference_azimuth_deg


def register(commands: argparse._SubParsersAction) -> None:
    calc = commands.add_parser("calc", help="orientation mathematics: attitude, εN, gravity, reference")
    kinds = calc.add_subparsers(dest="calc_kind", metavar="KIND", required=True)

    att = kinds.add_parser("attitude", help="Ψ, Θ, Φ from a_x, a_y, εN and the latitude")
    att.add_argument("--input", metavar="FILE.csv", help="rows of lat_deg,a_x,a_y,eps_n_deg[,g] (m/s², degrees)")
    att.add_argument("--lat", type=float, metavar="DEG", help="latitude φ0 in degrees")
    att.add_argument("--ax", type=float, metavar="A", help="a_x in m/s²")
    att.add_argument("--ay", type=float, metavar="A", help="a_y in m/s²")
    att.add_argument("--eps-n", type=float, metavar="DEG", help="εN in degrees")
    att.add_argument("--g", type=float, metavar="G", help="gravity in m/s² (default: the seed's formula)")
    att.add_argument("--json", action="store_true", help="print JSON")
    att.set_defaults(handler=_attitude)

    eps = kinds.add_parser("eps-n", help="εN from the comparator events of a series")
    eps.add_argument(
        "--input",
        required=True,
        metavar="EVENTS.csv",
        help="rows of direction,slope,angle_deg (fwd|rev, up|down, degrees), in time order",
    )
    eps.add_argument("--json", action="store_true", help="print JSON")
    eps.set_defaults(handler=_eps_n)

    grav = kinds.add_parser("gravity", help="gravity at a latitude and height")
    grav.add_argument("--lat", type=float, required=True, metavar="DEG", help="latitude φ0 in degrees")
    grav.add_argument("--height", type=float, default=0.0, metavar="M", help="height in metres (wgs84 only)")
    grav.add_argument(
        "--model",
        choices=earth.GRAVITY_MODELS,
        default="seed",
        help="seed (the method's formula) or wgs84 (normal gravity with the height) (default seed)",
    )
    grav.add_argument("--json", action="store_true", help="print JSON")
    grav.set_defaults(handler=_gravity)

    ref = kinds.add_parser(
        "reference", help="the device's reference azimuth from the gyrocompass sighting the platform's mirror"
    )
    ref.add_argument(
        "--gyrocompass-deg", required=True, metavar="A", help="the gyrocompass azimuth of the mirror normal"
    )
    ref.add_argument("--platform-deg", required=True, metavar="E", help="the platform angle ε at the sighting")
    ref.add_argument(
        "--mirror-offset-deg",
        default=str(NOMINAL_MIRROR_OFFSET_DEG),
        metavar="D",
        help=f"the angle δ_m from the platform's X_П to the mirror normal (default {NOMINAL_MIRROR_OFFSET_DEG:g})",
    )
    ref.add_argument("--json", action="store_true", help="print JSON")
    ref.set_defaults(handler=_reference)


def _solve(lat_deg: float, a_x: float, a_y: float, eps_n_deg: float, g: float | None) -> dict[str, Any]:
    """One case as the JSON object `npo calc attitude` prints; bad input raises ValueError."""
    earth.check_latitude(lat_deg)
    g_ms2 = earth.gravity_ms2(lat_deg) if g is None else g
    tilt = attitude.tilt_from_accelerations(a_x, a_y, g_ms2)
    try:
        azimuth = attitude.azimuth_from(tilt.theta_deg, tilt.phi_deg, eps_n_deg, lat_deg)
    except attitude.AttitudeError as error:
        failed: dict[str, Any] = {
            "psi_deg": None,
            "theta_deg": tilt.theta_deg,
            "phi_deg": tilt.phi_deg,
            "error": str(error),
        }
        if error.candidates_deg:
            failed["candidates_deg"] = list(error.candidates_deg)
        return failed
    return {"psi_deg": azimuth.psi_deg, "theta_deg": tilt.theta_deg, "phi_deg": tilt.phi_deg}


def _row_case(row: Row) -> dict[str, Any]:
    fields = {name: row.number_field(name) for name in ("lat_deg", "a_x", "a_y", "eps_n_deg")}
    g = row.optional_number("g")
    if abs(fields["lat_deg"]) > 90.0:
        raise row.error(f"latitude {fields['lat_deg']}° is outside ±90°", "lat_deg")
    if g is not None and g <= 0.0:
        raise row.error(f"g = {g} m/s² must be positive", "g")
    try:
        return _solve(fields["lat_deg"], fields["a_x"], fields["a_y"], fields["eps_n_deg"], g)
    except attitude.ReadingError as error:
        raise row.error(str(error), error.field) from None


def _format_angle(value: float | None) -> str:
    return "—" if value is None else f"{value:12.6f}"


def _print_table(results: list[dict[str, Any]]) -> None:
    print(f"{'row':>4} {'psi_deg':>12} {'theta_deg':>12} {'phi_deg':>12}  note")
    for number, result in enumerate(results, start=1):
        note = result.get("error", "")
        print(
            f"{number:>4} {_format_angle(result['psi_deg'])} {_format_angle(result.get('theta_deg'))} "
            f"{_format_angle(result.get('phi_deg'))}  {note}"
        )


def _attitude(args: argparse.Namespace) -> int:
    single = [args.lat, args.ax, args.ay, args.eps_n]
    if args.input:
        if any(value is not None for value in single + [args.g]):
            raise NpoError("give either --input FILE or --lat/--ax/--ay/--eps-n, not both")
        results = [_row_case(row) for row in read_rows(args.input, ("lat_deg", "a_x", "a_y", "eps_n_deg"))]
        if args.json:
            print(json.dumps(results, ensure_ascii=False, indent=1))
        else:
            _print_table(results)
        return 0
    if any(value is None for value in single):
        raise NpoError("give --input FILE, or all of --lat, --ax, --ay and --eps-n")
    for name, value in zip(("--lat", "--ax", "--ay", "--eps-n", "--g"), single + [args.g]):
        if value is not None and not math.isfinite(value):
            raise NpoError(f"{name} {value} is not a finite number")
    try:
        result = _solve(args.lat, args.ax, args.ay, args.eps_n, args.g)
    except ValueError as error:
        raise NpoError(str(error)) from None
    if args.json:
        print(json.dumps(result, ensure_ascii=False))
    else:
        _print_table([result])
    if result["psi_deg"] is None:
        print(f"npo: {result['error']}", file=sys.stderr)
        return 2
    return 0


def _row_event(row: Row) -> Event:
    direction, slope = row.text("direction").lower(), row.text("slope").lower()
    if direction not in DIRECTIONS:
        raise row.error(f"{direction!r} is not a direction; use fwd or rev", "direction")
    if slope not in SLOPES:
        raise row.error(f"{slope!r} is not a slope; use up or down", "slope")
    return Event(direction, slope, row.number_field("angle_deg"))


def _eps_n(args: argparse.Namespace) -> int:
    events = [_row_event(row) for row in read_rows(args.input, ("direction", "slope", "angle_deg"))]
    if not events:
        raise InputError("has a header but no events", source=args.input)
    try:
        result = eps_n_from_events(events)
    except EpsNError as error:
        raise InputError(str(error), source=args.input) from None
    payload = {
        "eps_n_deg": result.eps_n_deg,
        "pairs_used": result.pairs_used,
        "std_deg": result.std_deg,
        "u_deg": result.u_deg,
        "lag_deg": result.lag_deg,
        "per_pair_deg": list(result.per_pair_deg),
        "pairs_available": result.pairs_available,
        "chatter_removed": result.chatter_removed,
        "events_ignored": result.events_ignored,
    }
    if args.json:
        print(json.dumps(payload, ensure_ascii=False))
        return 0
    print(f"εN = {result.eps_n_deg:.6f}°  ({result.pairs_used} pairs each way)")
    if result.std_deg is not None:
        print(f"per-pair standard deviation {result.std_deg:.6f}°, standard uncertainty {result.u_deg:.6f}°")
    print(f"lag (delay and hysteresis, each way) {result.lag_deg:.6f}°")
    if result.chatter_removed or result.events_ignored:
        print(f"chatter trips removed: {result.chatter_removed}; unpaired trips ignored: {result.events_ignored}")
    return 0


def _gravity(args: argparse.Namespace) -> int:
    if not math.isfinite(args.lat) or abs(args.lat) > 90.0:
        raise NpoError(f"--lat {args.lat}: latitude is outside ±90°")
    if args.model == "seed" and args.height:
        print("npo: note: the seed's formula ignores the height; use --model wgs84 to include it", file=sys.stderr)
    try:
        g = earth.gravity_ms2(args.lat, args.height, args.model)
    except ValueError as error:
        raise NpoError(str(error)) from None
    if args.json:
        print(json.dumps({"g_ms2": g, "lat_deg": args.lat, "height_m": args.height, "model": args.model}))
    else:
        print(f"g = {g:.6f} m/s²  ({args.model}, φ0 = {args.lat}°, h = {args.height} m)")
    return 0


def _reference(args: argparse.Namespace) -> int:
    reading = finite_number("--gyrocompass-deg", args.gyrocompass_deg)
    platform = finite_number("--platform-deg", args.platform_deg)
    offset = finite_number("--mirror-offset-deg", args.mirror_offset_deg)
    psi_ref = reference_azimuth_deg(reading, platform, offset)
    if args.json:
        print(json.dumps({"psi_ref_deg": psi_ref}))
    else:
        print(f"Ψ_ref = {psi_ref:.6f}°  (A = {reading:g}°, ε = {platform:g}°, δ_m = {offset:g}°)")
    return 0
