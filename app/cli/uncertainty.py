"""`npo uncertainty`: the uncertainty of a computed angle, by the GUM's linear budget or Monte Carlo."""

from __future__ import annotations

import argparse
import json
import math
from typing import Any

from app.cli.arguments import finite_number
from app.errors import NpoError
from app.maths.psi_uncertainty import DEFAULT_TRIALS, PsiInputs, psi_budget, psi_monte_carlo
from app.maths.uncertainty import COVERAGE_PCT, Contribution

COVERAGE_LABEL = COVERAGE_PCT / 100.0
"""The coverage the output names, 0.9545 (computed as erf(√2) = 0.95449974…)."""


def register(commands: argparse._SubParsersAction) -> None:
    uncertainty = commands.add_parser("uncertainty", help="uncertainty of a computed angle (GUM or Monte Carlo)")
    kinds = uncertainty.add_subparsers(dest="uncertainty_kind", metavar="KIND", required=True)
    psi = kinds.add_parser(
        "psi",
        help="the uncertainty of Ψ from those of Θ, Φ, εN and the latitude",
        description="Angles and standard uncertainties in degrees; the inputs are normal, εN with finite "
        "--nu-eps-n a scaled and shifted t (JCGM 101 §6.4.9). The GUM method gives u_c, ν_eff by "
        "Welch–Satterthwaite and U = t_95.45(ν_eff)·u_c; the Monte Carlo gives the mean and standard "
        "deviation of the trials, the probabilistically symmetric 95.45 % interval, U its half-width and "
        "k = U/u (ν_eff is then the linear budget's).",
    )
    for option, metavar, text in (
        ("--lat", "L", "latitude φ0"),
        ("--theta", "T", "pitch Θ"),
        ("--phi", "F", "roll Φ"),
        ("--eps-n", "E", "εN"),
        ("--u-theta", "UT", "standard uncertainty of Θ"),
        ("--u-phi", "UF", "standard uncertainty of Φ"),
        ("--u-eps-n", "UE", "standard uncertainty of εN"),
    ):
        psi.add_argument(option, required=True, metavar=metavar, help=f"{text}, degrees")
    psi.add_argument("--nu-eps-n", metavar="N", help="degrees of freedom of εN's uncertainty (default: infinite)")
    psi.add_argument("--u-lat", metavar="UL", help="standard uncertainty of the latitude, degrees (default: none)")
    psi.add_argument(
        "--method", choices=("gum", "mc"), default="gum", help="gum: the linear budget, mc: Monte Carlo (default gum)"
    )
    psi.add_argument("--trials", metavar="M", help=f"Monte Carlo trials (default {DEFAULT_TRIALS})")
    psi.add_argument("--seed", metavar="S", help="Monte Carlo random seed (default: fresh each run)")
    psi.add_argument("--json", action="store_true", help="print JSON")
    psi.set_defaults(handler=_psi)


def _uncertainty(option: str, text: str) -> float:
    value = finite_number(option, text)
    if value < 0.0:
        raise NpoError(f"{option} {text}: a standard uncertainty must not be negative")
    return value


def _whole(option: str, text: str, least: int) -> int:
    try:
        value = int(text)
    except ValueError:
        raise NpoError(f"{option} {text!r} is not a whole number") from None
    if value < least:
        raise NpoError(f"{option} {value} must be at least {least}")
    return value


def _inputs(args: argparse.Namespace) -> PsiInputs:
    nu = math.inf
    if args.nu_eps_n is not None:
        nu = finite_number("--nu-eps-n", args.nu_eps_n)
        if nu < 1.0:
            raise NpoError(f"--nu-eps-n {args.nu_eps_n}: degrees of freedom must be at least 1")

    def row(name: str, u: float, kind: str = "B", dof: float = math.inf) -> Contribution:
        return Contribution(name, kind, u, "deg", dof=dof)  # type: ignore[arg-type]

    lat = finite_number("--lat", args.lat)
    if abs(lat) > 90.0:
        raise NpoError(f"--lat {args.lat}: latitude is outside ±90°")
    return PsiInputs(
        theta_deg=finite_number("--theta", args.theta),
        phi_deg=finite_number("--phi", args.phi),
        eps_n_deg=finite_number("--eps-n", args.eps_n),
        lat_deg=lat,
        theta=row("theta", _uncertainty("--u-theta", args.u_theta)),
        phi=row("phi", _uncertainty("--u-phi", args.u_phi)),
        eps_n=row("eps_n", _uncertainty("--u-eps-n", args.u_eps_n), "A", nu),
        lat=None if args.u_lat is None else row("lat", _uncertainty("--u-lat", args.u_lat)),
    )


def _finite_or_none(value: float) -> float | None:
    return None if math.isinf(value) else value


def _psi(args: argparse.Namespace) -> int:
    inputs = _inputs(args)
    if args.method == "gum" and (args.trials is not None or args.seed is not None):
        raise NpoError("--trials and --seed belong to --method mc")
    trials = DEFAULT_TRIALS if args.trials is None else _whole("--trials", args.trials, 2)
    seed = None if args.seed is None else _whole("--seed", args.seed, 0)
    try:
        linear = psi_budget(inputs)
        monte_carlo = psi_monte_carlo(inputs, trials, seed) if args.method == "mc" else None
    except ValueError as error:
        raise NpoError(str(error)) from None
    budget, c = linear.budget, linear.sensitivities
    result: dict[str, Any] = {
        "psi_deg": linear.psi_deg,
        "u_deg": budget.combined_u,
        "nu_eff": _finite_or_none(budget.dof_eff),
        "k": budget.k,
        "U_deg": budget.expanded_u,
        "coverage": COVERAGE_LABEL,
        "sensitivity": {"theta": c.theta, "phi": c.phi, "eps_n": c.eps_n, "lat": c.lat},
        "method": args.method,
    }
    if monte_carlo is not None:
        low, high = monte_carlo.interval_deg
        half_width = (high - low) / 2.0
        result.update(
            psi_deg=monte_carlo.psi_deg,
            u_deg=monte_carlo.u_deg,
            k=half_width / monte_carlo.u_deg if monte_carlo.u_deg > 0.0 else budget.k,
            U_deg=half_width,
            interval_deg=[low, high],
        )
    if args.json:
        print(json.dumps(result, ensure_ascii=False))
        return 0
    nu_text = "∞" if result["nu_eff"] is None else f"{result['nu_eff']:.1f}"
    name = "Monte Carlo" if monte_carlo is not None else "GUM"
    print(
        f"Ψ = {result['psi_deg']:.6f}°  u = {result['u_deg']:.6f}°  ν_eff = {nu_text}  k = {result['k']:.4f}  "
        f"U = {result['U_deg']:.6f}° ({COVERAGE_PCT:g} %, {name})"
    )
    if monte_carlo is not None:
        print(f"interval [{result['interval_deg'][0]:.6f}°, {result['interval_deg'][1]:.6f}°], {trials} trials")
    print(
        "dΨ/dΘ = {theta:.6f}, dΨ/dΦ = {phi:.6f}, dΨ/dεN = {eps_n:.6f}, dΨ/dφ0 = {lat:.6f}".format(
            **result["sensitivity"]
        )
    )
    return 0
