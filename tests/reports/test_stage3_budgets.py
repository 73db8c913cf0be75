"""Stage 3's budgets as the protocol builds them: by hand, each sensitivity against finite differences of
the computation the run made (the `tilt` and `azimuth` functions and the solver), the εN type-A term
chosen as documented, and the Monte Carlo's verdict taken where it disagrees with the linear budget."""

from __future__ import annotations

import math

import pytest
from support import forward

from app.engine.functions import FUNCTIONS
from app.maths.angles import wrap_180
from app.maths.attitude import azimuth_from
from app.maths.uncertainty import coverage_factor
from app.reports.budgets import (
    AccelerometerCalibration,
    PooledNoise,
    Reading,
    SeriesFigures,
    StationInputs,
    eps_n_term,
    pooled_noise,
    psi_evaluation,
    psi_inputs,
    tilt_error_budget,
    tilt_terms,
    verticality_term,
)

INPUTS = StationInputs(
    gyro_accuracy_arcsec=10.0, psi_vernier_arcmin=3.0, tilt_vernier_arcmin=6.0, horizontal_arcsec=5.0
)
G = 9.8155
CAL_X = AccelerometerCalibration(0.0004, 0.49998, 1.0e-4, 7.3e-6, 9.0)
CAL_Y = AccelerometerCalibration(-0.00015, 0.50009, 9.4e-5, 6.8e-6, 9.0)


def _tilt(u_x: float, u_y: float, cal_x: AccelerometerCalibration = CAL_X, cal_y: AccelerometerCalibration = CAL_Y):
    return FUNCTIONS["tilt"].run(
        u_x_v=u_x,
        u_y_v=u_y,
        scale_x_v_per_ms2=cal_x.scale_v_per_ms2,
        scale_y_v_per_ms2=cal_y.scale_v_per_ms2,
        g_ms2=G,
        zero_x_v=cal_x.zero_v,
        zero_y_v=cal_y.zero_v,
    )


def test_the_theta_budget_by_hand_at_level() -> None:
    # At level a_X = 0: ∂Θ/∂a_X = 1/g, so c(U_X) = (180/π)/(K·g) °/V, c(zero) = −c(U_X), c(K) = −c·a/K = 0
    x, y = Reading(CAL_X.zero_v, 0.0003, 10), Reading(CAL_Y.zero_v, 0.0003, 10)
    terms = tilt_terms("theta", x, y, CAL_X, CAL_Y, G)
    c = math.degrees(1.0) / (CAL_X.scale_v_per_ms2 * G)
    rows = {t.name: t for t in terms}
    assert set(rows) == {"voltmeter_x", "readings_x", "zero_x", "scale_x"}
    assert rows["readings_x"].sensitivity == pytest.approx(c)
    assert rows["zero_x"].sensitivity == pytest.approx(-c)
    assert rows["scale_x"].sensitivity == pytest.approx(0.0, abs=1e-9)
    assert rows["zero_x"].dof == 9.0
    budget = tilt_error_budget("theta", INPUTS, terms, verticality_term(5.0))
    assert budget is not None
    voltmeter = (0.0035 / 100.0 * abs(x.mean_v) + 0.0005 / 100.0 * 10.0) / math.sqrt(3.0)
    vernier, horizontal = 0.1 / math.sqrt(3.0), 5.0 / 3600.0 / math.sqrt(3.0)
    u_c = math.sqrt(
        (c * voltmeter) ** 2 + (c * 0.0003 / math.sqrt(10.0)) ** 2 + (c * 1.0e-4) ** 2 + horizontal**2 + vernier**2
    )
    assert budget.combined_u == pytest.approx(u_c, rel=1e-9)
    assert budget.row("verticality_xz").sensitivity == 1.0
    nu = u_c**4 / ((c * 0.0003 / math.sqrt(10.0)) ** 4 / 9.0 + (c * 1.0e-4) ** 4 / 9.0)
    assert budget.dof_eff == pytest.approx(nu, rel=1e-9)
    assert budget.k == pytest.approx(coverage_factor(nu))


@pytest.mark.parametrize(("theta", "phi"), [(15.0, -15.0), (-15.0, 15.0), (0.0, 15.0), (12.0, 3.0)])
def test_the_tilt_sensitivities_are_those_of_the_runs_tilt_function(theta: float, phi: float) -> None:
    """Each row's c against a central difference of the `tilt` function a stage-3 run computes with."""
    a_x = G * math.sin(math.radians(theta))
    a_y = G * math.cos(math.radians(theta)) * math.sin(math.radians(phi))
    u_x = a_x * CAL_X.scale_v_per_ms2 + CAL_X.zero_v
    u_y = a_y * CAL_Y.scale_v_per_ms2 + CAL_Y.zero_v
    x, y = Reading(u_x, 0.0003, 10), Reading(u_y, 0.0003, 10)
    for angle in ("theta", "phi"):
        rows = {t.name: t for t in tilt_terms(angle, x, y, CAL_X, CAL_Y, G)}
        for name, row in rows.items():
            what, axis = name.split("_")
            h = 1e-6 if what != "scale" else 1e-7

            def computed(step: float, what: str = what, axis: str = axis, angle: str = angle) -> float:
                ux, uy, cx, cy = u_x, u_y, CAL_X, CAL_Y
                if what in ("voltmeter", "readings"):
                    ux, uy = (ux + step, uy) if axis == "x" else (ux, uy + step)
                else:
                    field = "zero_v" if what == "zero" else "scale_v_per_ms2"
                    if axis == "x":
                        cx = AccelerometerCalibration(**{**cx.__dict__, field: getattr(cx, field) + step})
                    else:
                        cy = AccelerometerCalibration(**{**cy.__dict__, field: getattr(cy, field) + step})
                return _tilt(ux, uy, cx, cy)[f"{angle}_deg"]

            difference = (computed(h) - computed(-h)) / (2 * h)
            assert row.sensitivity == pytest.approx(difference, rel=1e-5, abs=1e-6), (angle, name)


def _series(u: float = 0.007, pairs: int = 2, **others) -> SeriesFigures:
    return SeriesFigures(u_deg=u, pairs=pairs, std_deg=u * math.sqrt(pairs), **others)


def test_the_eps_n_term_is_chosen_as_documented() -> None:
    harmonic = eps_n_term(_series(estimator="harmonic", harmonic_u_deg=0.002, harmonic_samples=506))
    assert harmonic is not None and harmonic.name == "eps_n_harmonic"
    assert (harmonic.u, harmonic.dof) == (0.002, 500.0)
    # the comparator's: the trip noise pooled over the run's series, else the pairs; never the fit's residuals
    clock = _series(harmonic_samples=900, harmonic_u_deg=0.07, amplitude_v=0.62)
    pooled = PooledNoise(0.0213, 72.0, 72)
    chosen = eps_n_term(clock, pooled=pooled)
    assert chosen is not None and chosen.name == "eps_n_pooled"
    assert chosen.u == pytest.approx(0.0213 / (0.62 * math.sqrt(2.0)))
    assert chosen.dof == 72.0
    alone = eps_n_term(clock)
    assert alone is not None and (alone.name, alone.u, alone.dof) == ("eps_n_pairs", 0.007, 1.0)
    assert eps_n_term(_series(pairs=1)) is None


def test_the_pooled_noise_by_hand() -> None:
    # s_p² = Σ ν_i (s_i·A_i)² / Σ ν_i; a series with one pair or no amplitude adds nothing
    series = [
        SeriesFigures(0.0, 2, std_deg=0.01, amplitude_v=0.5),
        SeriesFigures(0.0, 3, std_deg=0.02, amplitude_v=0.25),
        SeriesFigures(0.0, 1, std_deg=None, amplitude_v=0.5),
        SeriesFigures(0.0, 2, std_deg=0.03, amplitude_v=None),
    ]
    pooled = pooled_noise(series)
    assert pooled is not None
    assert pooled.dof == 3.0 and pooled.series == 2
    assert pooled.scaled_std_deg_v == pytest.approx(math.sqrt((1 * 0.005**2 + 2 * 0.005**2) / 3.0))
    assert pooled_noise(series[:1]) is None


def _evaluation(psi: float, theta: float, phi: float, lat: float = 55.75, series: SeriesFigures | None = None):
    eps = forward.eps_n_deg(psi, theta, phi, lat)
    a_x = G * math.sin(math.radians(theta))
    a_y = G * math.cos(math.radians(theta)) * math.sin(math.radians(phi))
    x = Reading(a_x * CAL_X.scale_v_per_ms2 + CAL_X.zero_v, 0.0003, 10)
    y = Reading(a_y * CAL_Y.scale_v_per_ms2 + CAL_Y.zero_v, 0.0003, 10)
    tilt = _tilt(x.mean_v, y.mean_v)
    return (
        tilt,
        eps,
        psi_evaluation(
            psi_inputs(
                INPUTS,
                theta_deg=tilt["theta_deg"],
                phi_deg=tilt["phi_deg"],
                eps_n_deg=eps,
                lat_deg=lat,
                theta_terms=tilt_terms("theta", x, y, CAL_X, CAL_Y, G),
                phi_terms=tilt_terms("phi", x, y, CAL_X, CAL_Y, G),
                series=series or _series(amplitude_v=0.62),
                lat_half_width_deg=0.005,
                verticality=verticality_term(5.0),
                axis_tilt_deg=0.02,
                pooled=PooledNoise(0.0213, 72.0, 72),
            ),
            seed=1,
        ),
    )


@pytest.mark.parametrize(("psi", "theta", "phi"), [(0.0, -15.0, -15.0), (135.0, 15.0, 0.0), (290.0, 10.0, -12.0)])
def test_the_psi_budget_carries_every_input_with_the_solvers_sensitivity(psi: float, theta: float, phi: float) -> None:
    tilt, eps, evaluation = _evaluation(psi, theta, phi)
    assert evaluation is not None
    budget = evaluation.budget
    names = [row.name for row in budget.rows]
    assert names == [
        "theta",
        "phi",
        "eps_n_pooled",
        "lat",
        "verticality_xz",
        "verticality_yz",
        "axis_tilt_x",
        "axis_tilt_y",
        "stand_vernier_psi",
    ]
    inputs = {"theta": tilt["theta_deg"], "phi": tilt["phi_deg"], "eps_n": eps, "lat": 55.75}

    def solved(**shift: float) -> float:
        moved = {k: v + shift.get(k, 0.0) for k, v in inputs.items()}
        return azimuth_from(moved["theta"], moved["phi"], moved["eps_n"], moved["lat"]).psi_deg

    h = 1e-4
    for row, name in (
        ("theta", "theta"),
        ("phi", "phi"),
        ("eps_n_pooled", "eps_n"),
        ("lat", "lat"),
        ("verticality_xz", "theta"),
        ("verticality_yz", "phi"),
    ):
        difference = wrap_180(solved(**{name: h}) - solved(**{name: -h})) / (2 * h)
        assert budget.row(row).sensitivity == pytest.approx(difference, rel=1e-5, abs=1e-7), row
    # the rotation axis tilted by α toward X: the forward model's εN of the tilted platform, solved as if level
    for row, axis in (("axis_tilt_x", (1.0, 0.0)), ("axis_tilt_y", (0.0, 1.0))):

        def tilted(alpha: float, axis: tuple[float, float] = axis) -> float:
            measured = forward.tilted_platform_eps_n_deg(
                psi, theta, phi, 55.75, math.radians(alpha * axis[0]), math.radians(alpha * axis[1])
            )
            return solved(eps_n=measured - eps)

        difference = wrap_180(tilted(1e-3) - tilted(-1e-3)) / 2e-3
        # c is the correction's, Ψ_true = Ψ_solved + c·α (psi_sensitivities): the solved Ψ moves by −c·α
        assert budget.row(row).sensitivity == pytest.approx(-difference, rel=1e-3, abs=1e-5), row
    # the u(Θ) row is the combined u of Θ's own inputs, on their ν_eff
    assert budget.row("theta").u == pytest.approx(
        math.sqrt(sum(t.contribution**2 for t in tilt_terms_of(theta, phi, "theta")))
    )


def tilt_terms_of(theta: float, phi: float, angle: str):
    a_x = G * math.sin(math.radians(theta))
    a_y = G * math.cos(math.radians(theta)) * math.sin(math.radians(phi))
    x = Reading(a_x * CAL_X.scale_v_per_ms2 + CAL_X.zero_v, 0.0003, 10)
    y = Reading(a_y * CAL_Y.scale_v_per_ms2 + CAL_Y.zero_v, 0.0003, 10)
    return tilt_terms(angle, x, y, CAL_X, CAL_Y, G)  # type: ignore[arg-type]


def test_where_the_monte_carlo_agrees_the_gums_u_stands() -> None:
    _, _, evaluation = _evaluation(45.0, 5.0, -5.0)
    assert evaluation is not None and evaluation.validation is not None
    assert evaluation.validation.validated and evaluation.method == "gum"
    assert evaluation.expanded_u_deg == evaluation.budget.expanded_u
    assert evaluation.low_deg < 0.0 < evaluation.high_deg
    # seeded: the same position gives the same figures, byte for byte
    again = _evaluation(45.0, 5.0, -5.0)[2]
    assert again is not None and again.monte_carlo == evaluation.monte_carlo


def test_where_the_monte_carlo_disagrees_its_interval_is_taken() -> None:
    # εN from two pairs dominating (ν = 1): the GUM's t_95.45(ν_eff) is not the Cauchy-tailed distribution of
    # the trials, and the validation fails; the protocol then judges with the Monte Carlo's larger half-width
    series = SeriesFigures(u_deg=0.2, pairs=2, std_deg=0.2 * math.sqrt(2.0))
    _, _, evaluation = _evaluation(45.0, 5.0, -5.0, series=series)
    assert evaluation is not None and evaluation.validation is not None
    assert evaluation.budget.row("eps_n_pairs").dof == 1.0
    assert not evaluation.validation.validated and evaluation.method == "mc"
    assert evaluation.expanded_u_deg == pytest.approx(max(-evaluation.low_deg, evaluation.high_deg))
    assert evaluation.expanded_u_deg != pytest.approx(evaluation.budget.expanded_u, rel=0.01)
