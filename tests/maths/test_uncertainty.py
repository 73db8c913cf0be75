"""GUM budgets: hand-worked examples, Welch–Satterthwaite, the t table, tilt sensitivities, properties."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.maths import student
from app.maths.attitude import tilt_from_accelerations
from app.maths.uncertainty import (
    COVERAGE_PROBABILITY,
    HP34401A_10V_1YEAR,
    Contribution,
    VoltmeterSpec,
    budget_for_stage2_azimuth,
    combine,
    coverage_factor,
    tilt_sensitivities,
    type_a,
    type_a_from_values,
    type_b,
    welch_satterthwaite,
)

# --- a hand-worked budget -------------------------------------------------------------------


def test_hand_worked_budget() -> None:
    # type A: s = 0.020° over n = 4 repeats → u = 0.020/√4 = 0.010°, ν = 3
    repeats = type_a("repeatability", 0.020, 4, "deg")
    # stand vernier ±3′ rectangular → 3/60 = 0.05°, /√3 = 0.028867513°
    vernier = type_b("stand_vernier_psi", 3.0 / 60.0, "deg", "rectangular")
    # voltmeter at 5 V on the 10 V range: a = 0.0035 %·5 + 0.0005 %·10 = 1.75e-4 + 0.5e-4 = 2.25e-4 V,
    # u = 2.25e-4/√3 = 1.2990381e-4 V; with c = 5.8 °/V the contribution is 7.5344210e-4°
    volts = type_b("voltmeter", HP34401A_10V_1YEAR.half_width_v(5.0), "V", "rectangular", sensitivity=5.8)
    budget = combine([repeats, vernier, volts], measurand="error", unit="deg")
    # u_c² = 1.0e-4 + 8.3333333e-4 + 5.676750e-7 = 9.3390101e-4 → u_c = 0.030559794°, U = 2·u_c
    assert repeats.u == pytest.approx(0.010, rel=1e-12)
    assert vernier.u == pytest.approx(0.028867513, rel=1e-7)
    assert volts.u == pytest.approx(1.2990381e-4, rel=1e-7)
    assert volts.contribution == pytest.approx(7.5344210e-4, rel=1e-7)
    assert budget.combined_u == pytest.approx(0.030559794, rel=1e-7)
    assert budget.k == 2.0 and budget.k_method == "fixed"
    assert budget.expanded_u == pytest.approx(0.061119588, rel=1e-7)
    # arc-minutes: 0.030559794·60 = 1.8335876′, U = 3.6671753′
    assert budget.combined_u_arcmin == pytest.approx(1.8335876, rel=1e-7)
    assert budget.expanded_u_arcmin == pytest.approx(3.6671753, rel=1e-7)
    # ν_eff = u_c⁴/(0.010⁴/3) = (9.3390101e-4)²·3/1e-8 = 261.65 (the type-B terms have ν = ∞)
    assert budget.dof_eff == pytest.approx(261.65, abs=0.01)
    # shares: 1e-4/9.3390101e-4 = 10.708 %, 8.3333e-4/… = 89.231 %, 5.67675e-7/… = 0.0608 %
    assert [row.share_pct for row in budget.rows] == pytest.approx([10.708, 89.231, 0.0608], abs=1e-3)
    assert budget.row("voltmeter").contribution_arcmin == pytest.approx(7.5344210e-4 * 60.0)


def test_distribution_divisors() -> None:
    assert type_b("r", 1.0, "deg", "rectangular").u == pytest.approx(1.0 / math.sqrt(3.0))
    assert type_b("t", 1.0, "deg", "triangular").u == pytest.approx(1.0 / math.sqrt(6.0))
    assert type_b("n", 1.0, "deg", "normal", k=2.0).u == pytest.approx(0.5)
    assert type_b("n", 1.0, "deg", "normal", k=2.0).dof == math.inf


def test_type_a_from_values() -> None:
    # 1, 2, 3, 4, 5: mean 3, s² = (4 + 1 + 0 + 1 + 4)/4 = 2.5, u = √2.5/√5 = √0.5, ν = 4
    term = type_a_from_values("repeatability", [1.0, 2.0, 3.0, 4.0, 5.0], "deg")
    assert term.u == pytest.approx(math.sqrt(0.5))
    assert term.dof == 4.0
    single = type_a("series", 0.3, 10, "deg", of_mean=False)
    assert (single.u, single.dof) == (0.3, 9.0)


# --- Welch–Satterthwaite and the t table -----------------------------------------------------


def test_the_gum_end_gauge_example_h1() -> None:
    """GUM H.1 (calibration of a 50 mm end gauge) from its inputs as H.1.3 states them, in nm.

    The printed results: u(d) = 9.7 nm with ν_eff(d) = 25.6 (H.1.3.2), u_c² = 1002 nm² and
    u_c = 32 nm (H.1.4), ν_eff = 16.7 truncated to 16, t_99(16) = 2.92 and U_99 = 2.92 × 32 nm = 93 nm
    (H.1.6).
    """
    # H.1.3.2: the mean of 5 comparisons, from a pooled s = 13 nm on 24 degrees of freedom; the
    # comparator's random effects, 3.9 nm on 5; its systematic effects, 0.02 µm at "three standard
    # deviations", known to 25 % (ν = 8).
    d_parts = [
        Contribution("d_mean", "A", 13.0 / math.sqrt(5.0), "nm", dof=24.0),
        Contribution("d_random", "A", 3.9, "nm", dof=5.0),
        type_b("d_systematic", 20.0, "nm", "normal", k=3.0, dof=8.0),
    ]
    d = combine(d_parts, measurand="d", unit="nm", k="student")
    assert round(d.combined_u, 1) == 9.7 and round(d.dof_eff, 1) == 25.6
    length_l_s_nm, theta_c, alpha_s_per_c = 50e6, -0.1, 11.5e-6
    inputs = [
        # H.1.3.1: the standard's certificate, U = 0.075 µm with k = 3, ν = 18
        type_b("l_s", 75.0, "nm", "normal", k=3.0, dof=18.0),
        Contribution("d", "A", d.combined_u, "nm", dof=d.dof_eff),
        # H.1.3.3-4: α_S and θ enter with c = 0 (δθ and δα are estimated as zero)
        type_b("alpha_s", 2e-6, "1/°C", "rectangular", sensitivity=0.0),
        Contribution("theta", "B", 0.41, "°C", sensitivity=0.0),
        # H.1.3.5: δα within ±1·10⁻⁶ /°C, c = −l_s·θ, known to 10 % (ν = 50)
        type_b("delta_alpha", 1e-6, "1/°C", "rectangular", sensitivity=-length_l_s_nm * theta_c, dof=50.0),
        # H.1.3.6: δθ within ±0.05 °C, c = −l_s·α_S, known to 50 % (ν = 2)
        type_b("delta_theta", 0.05, "°C", "rectangular", sensitivity=-length_l_s_nm * alpha_s_per_c, dof=2.0),
    ]
    budget = combine(inputs, measurand="l", unit="nm", k="student")
    assert [round(row.contribution, 1) for row in budget.rows] == [25.0, 9.7, 0.0, 0.0, 2.9, 16.6]
    assert round(budget.combined_u**2) == 1002 and round(budget.combined_u) == 32
    assert round(budget.dof_eff, 1) == 16.7
    k_99 = coverage_factor(budget.dof_eff, 0.99)
    assert k_99 == pytest.approx(student.quantile(0.99, 16.0), rel=1e-15) and round(k_99, 2) == 2.92
    # the GUM multiplies the rounded figures (GUM 7.2.6: two significant digits): 2.92 × 32 nm
    assert round(round(k_99, 2) * round(budget.combined_u)) == 93
    # and at 95.45 %: t(16) = 2.17 as table G.2 prints it
    assert budget.k == pytest.approx(2.1689399911864, rel=1e-12) and budget.k_method == "student"
    assert round(budget.k, 2) == 2.17
    assert budget.expanded_u == pytest.approx(budget.k * budget.combined_u, rel=1e-15)
    assert budget.combined_u_arcmin is None


def test_welch_satterthwaite_limits() -> None:
    assert welch_satterthwaite([(1.0, math.inf), (2.0, math.inf)]) == math.inf
    # a single type-A term keeps its own ν
    assert welch_satterthwaite([(0.3, 7.0)]) == pytest.approx(7.0)
    # two equal terms with ν each: (2x²)²/(2x⁴/ν) = 2ν
    assert welch_satterthwaite([(0.3, 5.0), (0.3, 5.0)]) == pytest.approx(10.0)


def _student_coverage(t: float, nu: float) -> float:
    """P(|T| ≤ t) for Student's t with ν degrees of freedom, by Simpson's rule on the density."""
    x = np.linspace(0.0, t, 4001)
    norm = math.exp(math.lgamma((nu + 1) / 2) - math.lgamma(nu / 2)) / math.sqrt(nu * math.pi)
    y = norm * (1.0 + x * x / nu) ** (-(nu + 1) / 2)
    h = x[1] - x[0]
    return 2.0 * h / 3.0 * (y[0] + y[-1] + 4.0 * y[1:-1:2].sum() + 2.0 * y[2:-1:2].sum())


def _student_quantile_9545(nu: float) -> float:
    target = math.erf(2.0 / math.sqrt(2.0))  # 0.9544997: the normal coverage of ±2σ
    low, high = 1.0, 20.0
    for _ in range(50):
        middle = (low + high) / 2.0
        low, high = (middle, high) if _student_coverage(middle, nu) < target else (low, middle)
    return low


@pytest.mark.parametrize("nu", [1.0, 1.5, 2.0, 3.0, 4.0, 7.5, 10.0, 16.0, 25.0, 50.0])
def test_the_student_quantile_against_simpsons_rule(nu: float) -> None:
    # an independent integration of the density; fractional ν included (the distribution is defined there)
    assert student.quantile(COVERAGE_PROBABILITY, nu) == pytest.approx(_student_quantile_9545(nu), abs=2e-6)


@pytest.mark.parametrize("nu", [1.2, 7.9, 16.74, 24.3, 60.5, 150.5, 1000.9])
def test_the_coverage_factor_truncates_a_fractional_nu(nu: float) -> None:
    assert coverage_factor(nu) == student.quantile(COVERAGE_PROBABILITY, math.floor(nu))
    assert coverage_factor(nu) > student.quantile(COVERAGE_PROBABILITY, nu)


def test_the_coverage_factor_limits() -> None:
    assert coverage_factor(math.inf) == pytest.approx(2.0, abs=1e-12)
    assert coverage_factor(1.0) == pytest.approx(13.97, abs=0.005)
    # the two εN pairs: ν = 1 and k about 14
    assert coverage_factor(1.99) == coverage_factor(1.0)
    assert coverage_factor(2.0, 0.99) == pytest.approx(9.92, abs=0.005)
    for bad in (0.5, 0.0, -1.0, math.nan):
        with pytest.raises(ValueError, match="at least 1"):
            coverage_factor(bad)


# --- the tilt sensitivities ----------------------------------------------------------------


@settings(max_examples=200, deadline=None)
@given(theta=st.floats(-40.0, 40.0), phi=st.floats(-50.0, 50.0), g=st.floats(9.77, 9.84))
def test_tilt_sensitivities_against_finite_differences(theta: float, phi: float, g: float) -> None:
    a_x = g * math.sin(math.radians(theta))
    a_y = g * math.cos(math.radians(theta)) * math.sin(math.radians(phi))
    step = 1e-5
    # finite differences of the seed's formulas, as app.maths.attitude implements them
    d_ax = [
        (math.radians(p.theta_deg), math.radians(p.phi_deg))
        for p in (tilt_from_accelerations(a_x + s, a_y, g) for s in (step, -step))
    ]
    d_ay = [math.radians(tilt_from_accelerations(a_x, a_y + s, g).phi_deg) for s in (step, -step)]
    partials = tilt_sensitivities(a_x, a_y, g)
    assert partials.dtheta_dax == pytest.approx((d_ax[0][0] - d_ax[1][0]) / (2 * step), rel=1e-6)
    assert partials.dphi_dax == pytest.approx((d_ax[0][1] - d_ax[1][1]) / (2 * step), rel=1e-5, abs=1e-9)
    assert partials.dphi_day == pytest.approx((d_ay[0] - d_ay[1]) / (2 * step), rel=1e-6)
    # and the closed forms in the angles
    c_t = math.cos(math.radians(theta))
    assert partials.dtheta_dax == pytest.approx(1.0 / (g * c_t))
    assert partials.dphi_day == pytest.approx(1.0 / (g * c_t * math.cos(math.radians(phi))))
    assert partials.dphi_dax == pytest.approx(
        math.tan(math.radians(theta)) * math.tan(math.radians(phi)) / (g * c_t), abs=1e-12
    )


def test_tilt_sensitivities_refuse_impossible_readings() -> None:
    with pytest.raises(ValueError):
        tilt_sensitivities(9.9, 0.0, 9.8)
    with pytest.raises(ValueError):
        tilt_sensitivities(7.0, 7.0, 9.8)


# --- the protocols' budgets ------------------------------------------------------------------


def test_stage2_azimuth_budget_by_hand() -> None:
    # εN: u = 0.002° over 10 pairs (ν = 9); gyrocompass 10″ as a limit: 10/3600/√3 = 0.0016037507°
    # u_c² = 4.0e-6 + 2.5720165e-6 = 6.5720165e-6 → u_c = 0.0025635944°, U = 0.0051271889° = 0.30763133′
    # ν_eff = 6.5720165e-6²/(0.002⁴/9) = 4.3191400e-11/1.7777778e-12 = 24.295
    budget = budget_for_stage2_azimuth(0.002, 10, 10.0)
    assert budget.row("gyrocompass").u == pytest.approx(0.0016037507, rel=1e-7)
    assert budget.row("series_dispersion").sensitivity == -1.0
    assert budget.combined_u == pytest.approx(0.0025635944, rel=1e-7)
    assert budget.expanded_u == pytest.approx(0.0051271889, rel=1e-7)
    assert budget.expanded_u_arcmin == pytest.approx(0.30763133, rel=1e-7)
    assert budget.dof_eff == pytest.approx(24.295, abs=1e-3)
    # with the t factor, ν = 24.295 → 24 → t_95.45(24) = 2.1096960 (table G.2 prints 2.11 at 25)
    with_t = budget_for_stage2_azimuth(0.002, 10, 10.0, k="student")
    assert with_t.k == pytest.approx(2.1096960, abs=1e-7)
    assert with_t.expanded_u == pytest.approx(2.1096960 * 0.0025635944, rel=1e-7)


def test_stage2_optional_terms() -> None:
    budget = budget_for_stage2_azimuth(0.002, 10, 10.0, n_repeats=4, repeat_std_deg=0.006, mirror_u_arcsec=2.0)
    assert [row.name for row in budget.rows] == ["series_dispersion", "gyrocompass", "repeatability", "mirror"]
    assert budget.row("repeatability").u == pytest.approx(0.003)
    assert budget.row("repeatability").dof == 3.0
    assert budget.row("mirror").u == pytest.approx(2.0 / 3600.0)
    with pytest.raises(ValueError, match="both n_repeats and repeat_std_deg"):
        budget_for_stage2_azimuth(0.002, 10, 10.0, n_repeats=4)
    with pytest.raises(ValueError, match="at least 2 pairs"):
        budget_for_stage2_azimuth(0.002, 1, 10.0)


def test_to_dict_is_plain_data() -> None:
    budget = budget_for_stage2_azimuth(0.002, 10, 10.0)
    data = budget.to_dict()
    json.dumps(data)
    assert data["rows"][1]["name"] == "gyrocompass"
    assert data["rows"][1]["dof"] is None
    assert data["rows"][0]["dof"] == 9.0
    assert data["expanded_u_arcmin"] == budget.expanded_u_arcmin


def test_bad_budgets_are_refused() -> None:
    term = type_b("a", 1.0, "deg", "rectangular")
    with pytest.raises(ValueError, match="more than once"):
        combine([term, term], measurand="m", unit="deg")
    with pytest.raises(ValueError, match="at least one"):
        combine([], measurand="m", unit="deg")
    with pytest.raises(ValueError, match="coverage factor"):
        combine([term], measurand="m", unit="deg", k=0.0)
    with pytest.raises(ValueError, match="needs its coverage factor"):
        type_b("n", 1.0, "deg", "normal")
    with pytest.raises(ValueError, match="takes no coverage factor"):
        type_b("r", 1.0, "deg", "rectangular", k=2.0)
    with pytest.raises(ValueError, match="at least 2 observations"):
        type_a("a", 0.1, 1, "deg")
    with pytest.raises(ValueError):
        type_b("r", -1.0, "deg", "rectangular")
    with pytest.raises(ValueError, match="outside"):
        VoltmeterSpec(0.0035, 0.0005, 10.0).half_width_v(50.0)


# --- properties ------------------------------------------------------------------------------

_contributions = st.lists(
    st.builds(
        lambda u, c, nu, kind: Contribution("", kind, u, "deg", c, nu),
        st.one_of(st.just(0.0), st.floats(1e-6, 10.0)),
        st.one_of(st.just(0.0), st.floats(1e-3, 5.0), st.floats(-5.0, -1e-3)),
        st.one_of(st.just(math.inf), st.floats(1.0, 200.0)),
        st.sampled_from(["A", "B"]),
    ),
    min_size=1,
    max_size=8,
)


def _named(items: list[Contribution]) -> list[Contribution]:
    return [Contribution(f"c{i}", c.type, c.u, c.unit, c.sensitivity, c.dof) for i, c in enumerate(items)]


@settings(max_examples=300, deadline=None)
@given(items=_contributions, seed=st.integers(0, 2**32 - 1))
def test_combined_is_at_least_the_largest_and_order_free(items: list[Contribution], seed: int) -> None:
    named = _named(items)
    budget = combine(named, measurand="m", unit="deg")
    largest = max(c.contribution for c in named)
    assert budget.combined_u >= largest * (1.0 - 1e-12)
    assert budget.combined_u <= math.fsum(c.contribution for c in named) * (1.0 + 1e-12)
    shuffled = [named[i] for i in np.random.default_rng(seed).permutation(len(named))]
    other = combine(shuffled, measurand="m", unit="deg")
    assert other.combined_u == pytest.approx(budget.combined_u, rel=1e-12)
    assert other.dof_eff == pytest.approx(budget.dof_eff, rel=1e-9)
    assert {r.name: r.share_pct for r in other.rows} == pytest.approx({r.name: r.share_pct for r in budget.rows})
    if budget.combined_u > 0.0:
        assert math.fsum(r.share_pct for r in budget.rows) == pytest.approx(100.0)
        # ν_eff lies between the smallest ν and, when all are finite, their sum (Cauchy–Schwarz)
        present = [c.dof for c in named if c.contribution > 0.0]
        assert budget.dof_eff >= min(present) * (1.0 - 1e-9)
        if all(math.isfinite(nu) for nu in present):
            assert budget.dof_eff <= math.fsum(present) * (1.0 + 1e-9)


@settings(max_examples=200, deadline=None)
@given(items=_contributions, k=st.floats(0.5, 5.0), scale=st.floats(0.01, 100.0))
def test_k_and_scale(items: list[Contribution], k: float, scale: float) -> None:
    named = _named(items)
    budget = combine(named, measurand="m", unit="deg", k=k)
    assert budget.expanded_u == pytest.approx(k * budget.combined_u)
    scaled = combine(
        [Contribution(c.name, c.type, c.u * scale, c.unit, c.sensitivity, c.dof) for c in named],
        measurand="m",
        unit="deg",
        k=k,
    )
    assert scaled.combined_u == pytest.approx(scale * budget.combined_u)
    assert scaled.expanded_u == pytest.approx(scale * budget.expanded_u)
    if budget.combined_u > 0.0 and math.isfinite(budget.dof_eff):
        assert scaled.dof_eff == pytest.approx(budget.dof_eff)
