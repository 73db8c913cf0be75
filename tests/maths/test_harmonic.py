"""The harmonic εN fit: exact cancellation of bias and delay, wrap-around, errors, efficiency."""

from __future__ import annotations

import math
import sys
from collections.abc import Callable
from types import FrameType

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.maths.angles import wrap_180
from app.maths.bounds import eps_n_crb_deg, eps_n_crb_uniform_deg, phase_crb_deg
from app.maths.harmonic import HarmonicFitError, Sample, harmonic_fit, harmonic_fit_arrays


def _turn(n: int, start_deg: float, span_deg: float, sign: float) -> np.ndarray:
    """n platform angles equally spaced over ``span_deg`` of travel from ``start_deg``."""
    return start_deg + sign * span_deg * np.arange(n) / n


def _signal(angle_deg: np.ndarray, eps_n_deg: float, amplitude: float, bias: float, shift_deg: float) -> np.ndarray:
    """The delayed ДУС output A·cos(ε − δ − εN) + b, written from the model, not from the code."""
    return amplitude * np.cos(np.radians(angle_deg - shift_deg - eps_n_deg)) + bias


def _series(
    eps_n_deg: float,
    lag_deg: float,
    n_fwd: int,
    n_rev: int,
    start_deg: float = 0.0,
    amplitude: float = 1.0,
    bias: float = 0.0,
    turns: float = 1.0,
    rev_amplitude: float | None = None,
    rev_bias: float | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Forward samples (ε increasing, lag +δ) then reverse (ε decreasing, lag −δ), noise-free."""
    span = 360.0 * turns
    fwd = _turn(n_fwd, start_deg, span, +1.0)
    rev = _turn(n_rev, start_deg + span, span, -1.0)
    volts = np.concatenate(
        (
            _signal(fwd, eps_n_deg, amplitude, bias, +lag_deg),
            _signal(
                rev,
                eps_n_deg,
                amplitude if rev_amplitude is None else rev_amplitude,
                bias if rev_bias is None else rev_bias,
                -lag_deg,
            ),
        )
    )
    direction = np.concatenate((np.full(n_fwd, "fwd"), np.full(n_rev, "rev")))
    return direction, np.concatenate((fwd, rev)), volts


def _error(result_deg: float, true_deg: float) -> float:
    return abs(wrap_180(result_deg - true_deg))


@settings(max_examples=300, deadline=None)
@given(
    eps=st.floats(0.0, 360.0, exclude_max=True),
    lag=st.floats(-30.0, 30.0),
    bias=st.floats(-5.0, 5.0),
    amplitude=st.floats(0.01, 10.0),
    n_fwd=st.integers(4, 400),
    n_rev=st.integers(4, 400),
    start=st.floats(-1000.0, 1000.0),
    span=st.floats(200.0, 360.0),
)
def test_bias_and_delay_cancel_exactly(
    eps: float, lag: float, bias: float, amplitude: float, n_fwd: int, n_rev: int, start: float, span: float
) -> None:
    direction, angle, volts = _series(eps, lag, n_fwd, n_rev, start, amplitude, bias, span / 360.0)
    result = harmonic_fit_arrays(direction, angle, volts)
    assert _error(result.eps_n_deg, eps) < 1e-6
    assert 0.0 <= result.eps_n_deg < 360.0
    assert result.lag_deg == pytest.approx(lag, abs=1e-6)
    assert result.amplitude_v == pytest.approx(amplitude, rel=1e-9)
    assert result.bias_v == pytest.approx(bias, abs=1e-9 * (1.0 + abs(bias) + amplitude))
    assert result.residual_rms_v < 1e-9 * (amplitude + abs(bias))
    assert result.u_deg < 1e-6
    assert (result.fwd.n_samples, result.rev.n_samples) == (n_fwd, n_rev)
    assert _error(result.fwd.phase_deg, eps + lag) < 1e-6
    assert _error(result.rev.phase_deg, eps - lag) < 1e-6


def test_bias_and_scale_may_differ_between_directions() -> None:
    # each direction has its own fit, so a zero that drifted or a gain that changed between the
    # runs still cancels, as it does for the comparator
    direction, angle, volts = _series(211.0, 4.0, 90, 70, amplitude=1.0, bias=0.3, rev_amplitude=1.2, rev_bias=-0.1)
    result = harmonic_fit_arrays(direction, angle, volts)
    assert _error(result.eps_n_deg, 211.0) < 1e-9
    assert result.fwd.amplitude_v == pytest.approx(1.0)
    assert result.rev.amplitude_v == pytest.approx(1.2)
    assert result.amplitude_v == pytest.approx(1.1)
    assert result.fwd.bias_v == pytest.approx(0.3)
    assert result.rev.bias_v == pytest.approx(-0.1)
    assert result.bias_v == pytest.approx(0.1)


@pytest.mark.parametrize("eps", [0.0, 0.001, 359.999, 180.0])
@pytest.mark.parametrize("lag", [-8.0, 0.0, 8.0])
def test_phases_straddling_north_average_on_one_branch(eps: float, lag: float) -> None:
    # φ_fwd = εN + δ and φ_rev = εN − δ fall on either side of 0°/360°: their naive mean is 180° off
    direction, angle, volts = _series(eps, lag, 36, 36)
    result = harmonic_fit_arrays(direction, angle, volts)
    assert _error(result.eps_n_deg, eps) < 1e-9
    assert result.lag_deg == pytest.approx(lag, abs=1e-9)


def test_samples_over_several_turns_at_irregular_angles() -> None:
    rng = np.random.default_rng(2)
    fwd = np.sort(rng.uniform(0.0, 3 * 360.0, 150))
    rev = np.sort(rng.uniform(0.0, 3 * 360.0, 110))[::-1]
    volts = np.concatenate((_signal(fwd, 333.0, 0.8, 0.1, 7.5), _signal(rev, 333.0, 0.8, 0.1, -7.5)))
    result = harmonic_fit_arrays(np.r_[np.full(150, True), np.full(110, False)], np.r_[fwd, rev], volts)
    assert _error(result.eps_n_deg, 333.0) < 1e-9
    assert result.lag_deg == pytest.approx(7.5, abs=1e-9)


def test_angles_are_accepted_in_any_turn() -> None:
    direction, angle, volts = _series(73.5, 3.0, 48, 40)
    reference = harmonic_fit_arrays(direction, angle, volts)
    for offset in (-720.0, 360.0, 3600.0):
        shifted = harmonic_fit_arrays(direction, angle + offset, volts)
        assert _error(shifted.eps_n_deg, reference.eps_n_deg) < 1e-9


def test_sample_order_does_not_matter() -> None:
    direction, angle, volts = _series(12.0, 2.0, 30, 50, bias=0.2)
    order = np.random.default_rng(7).permutation(direction.size)
    a = harmonic_fit_arrays(direction, angle, volts)
    b = harmonic_fit_arrays(direction[order], angle[order], volts[order])
    assert _error(a.eps_n_deg, b.eps_n_deg) < 1e-9


def test_samples_booleans_and_words_agree() -> None:
    direction, angle, volts = _series(300.0, 5.0, 20, 24, bias=-0.5)
    noise = np.random.default_rng(3).normal(0.0, 0.01, volts.size)
    words = harmonic_fit_arrays(direction, angle, volts + noise)
    flags = harmonic_fit_arrays(direction == "fwd", angle, volts + noise)
    samples = harmonic_fit([Sample(str(d), float(a), float(v)) for d, a, v in zip(direction, angle, volts + noise)])
    assert words == flags == samples


def test_half_turn_coverage_is_enough() -> None:
    direction, angle, volts = _series(45.0, 6.0, 40, 40, bias=1.0, turns=0.5)
    assert _error(harmonic_fit_arrays(direction, angle, volts).eps_n_deg, 45.0) < 1e-9


# --- errors ---------------------------------------------------------------------------------


def test_too_few_samples_in_a_direction() -> None:
    direction, angle, volts = _series(10.0, 0.0, 40, 3)
    with pytest.raises(HarmonicFitError, match="rev has 3 samples"):
        harmonic_fit_arrays(direction, angle, volts)


def test_a_missing_direction() -> None:
    direction, angle, volts = _series(10.0, 0.0, 40, 4)
    keep = direction == "fwd"
    with pytest.raises(HarmonicFitError, match="rev has 0 samples"):
        harmonic_fit_arrays(direction[keep], angle[keep], volts[keep])


def test_samples_within_a_narrow_arc_are_refused() -> None:
    # 30° of travel: cos ε, sin ε and the constant are nearly collinear
    direction, angle, volts = _series(10.0, 0.0, 50, 50, turns=30.0 / 360.0)
    with pytest.raises(HarmonicFitError, match="do not cover enough of the circle"):
        harmonic_fit_arrays(direction, angle, volts)


def test_samples_all_at_one_angle_are_refused() -> None:
    with pytest.raises(HarmonicFitError, match="do not cover enough of the circle"):
        harmonic_fit_arrays(["fwd"] * 5 + ["rev"] * 5, [10.0] * 10, [0.5] * 10)


@pytest.mark.parametrize("field", ["angle", "volts"])
@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_non_finite_inputs(field: str, bad: float) -> None:
    direction, angle, volts = _series(10.0, 0.0, 20, 20)
    (angle if field == "angle" else volts)[7] = bad
    with pytest.raises(HarmonicFitError, match=f"sample 8: {field}"):
        harmonic_fit_arrays(direction, angle, volts)


def test_zero_amplitude() -> None:
    direction, angle, _ = _series(10.0, 0.0, 20, 20)
    with pytest.raises(HarmonicFitError, match="zero amplitude"):
        harmonic_fit_arrays(direction, angle, np.full(angle.size, 0.25))


def test_a_signal_lost_in_noise() -> None:
    direction, angle, _ = _series(10.0, 0.0, 20, 20)
    noise = np.random.default_rng(11).normal(0.0, 1.0, angle.size)
    with pytest.raises(HarmonicFitError, match="lost in the noise"):
        harmonic_fit_arrays(direction, angle, 1e-3 * np.cos(np.radians(angle)) + noise)


def test_unknown_direction_word() -> None:
    with pytest.raises(HarmonicFitError, match="sample 2: direction 'up'"):
        harmonic_fit([Sample("fwd", 0.0, 1.0), Sample("up", 90.0, 0.0)])
    with pytest.raises(HarmonicFitError, match="sample 3: direction 'back'"):
        harmonic_fit_arrays(["fwd", "rev", "back"], [0.0, 1.0, 2.0], [0.0, 0.0, 0.0])


def test_mismatched_lengths() -> None:
    with pytest.raises(HarmonicFitError, match="differ in length"):
        harmonic_fit_arrays([True, False], [0.0, 1.0, 2.0], [0.0, 0.0, 0.0])


def test_a_quarter_turn_lag_is_ambiguous() -> None:
    # δ = 90°: φ_fwd and φ_rev are opposite and their mean could be εN or εN + 180°
    direction, angle, volts = _series(0.0, 90.0, 36, 36)
    with pytest.raises(HarmonicFitError, match="opposite"):
        harmonic_fit_arrays(direction, angle, volts)


# --- noise: the fit against the Cramér–Rao bound ----------------------------------------------

TRIALS = 500


def _monte_carlo(n_fwd: int, n_rev: int, turns: float, noise_v: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """εN errors and reported u over TRIALS noisy series (εN = 37°, δ = 5°, A = 1 V, b = 0.3 V)."""
    rng = np.random.default_rng(seed)
    direction, angle, clean = _series(37.0, 5.0, n_fwd, n_rev, start_deg=-13.0, bias=0.3, turns=turns)
    errors, reported = [], []
    for _ in range(TRIALS):
        result = harmonic_fit_arrays(direction, angle, clean + rng.normal(0.0, noise_v, clean.size))
        errors.append(wrap_180(result.eps_n_deg - 37.0))
        reported.append(result.u_deg)
    return np.array(errors), np.array(reported)


def test_uniform_samples_reach_the_bound() -> None:
    # the std of 500 normal draws scatters by 1/√1000 ≈ 3 % about the truth: 10 % is 3 of those
    errors, reported = _monte_carlo(120, 80, 1.0, 0.1, seed=20240611)
    bound = eps_n_crb_uniform_deg(120, 80, 1.0, 0.1)
    measured = float(np.std(errors, ddof=1))
    assert measured == pytest.approx(bound, rel=0.10)
    assert abs(float(np.mean(errors))) < 3.0 * bound / math.sqrt(TRIALS)
    # the covariance-based u estimates the same spread in each trial
    assert float(np.mean(reported)) == pytest.approx(bound, rel=0.05)


def test_half_turn_samples_reach_the_general_bound() -> None:
    # with half a turn per direction the phase bound depends on where the samples fall, so the
    # general Fisher information is needed; the forward phase is εN + δ, the reverse εN − δ
    errors, reported = _monte_carlo(60, 60, 0.5, 0.05, seed=7)
    _, angle, _ = _series(37.0, 5.0, 60, 60, start_deg=-13.0, turns=0.5)
    bound = eps_n_crb_deg(phase_crb_deg(angle[:60], 1.0, 0.05, 42.0), phase_crb_deg(angle[60:], 1.0, 0.05, 32.0))
    assert bound > eps_n_crb_uniform_deg(60, 60, 1.0, 0.05) * 1.05  # half a turn does lose something
    measured = float(np.std(errors, ddof=1))
    assert measured == pytest.approx(bound, rel=0.10)
    assert float(np.mean(reported)) == pytest.approx(bound, rel=0.05)


def test_a_hundred_thousand_samples_fit_without_a_python_loop_over_them() -> None:
    """A guard against an accidental Python loop, counted in Python lines executed rather than timed
    (a loaded machine stretches any time; the fit's speed is the benchmark's): a loop over the
    100 000 samples would run at least one line each."""
    rng = np.random.default_rng(5)
    direction, angle, volts = _series(150.0, 2.0, 50_000, 50_000, turns=10.0)
    volts = volts + rng.normal(0.0, 0.01, volts.size)
    lines = 0

    def count_lines(frame: FrameType, event: str, arg: object) -> Callable[..., object]:
        nonlocal lines
        lines += event == "line"
        return count_lines

    sys.settrace(count_lines)
    try:
        result = harmonic_fit_arrays(direction == "fwd", angle, volts)
    finally:
        sys.settrace(None)
    assert 0 < lines < 10_000
    assert _error(result.eps_n_deg, 150.0) < 0.01
