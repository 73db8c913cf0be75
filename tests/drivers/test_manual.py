"""The hand-read instruments, driven by a scripted operator: what is asked, what comes back."""

from __future__ import annotations

import pytest

from drivers.manual import (
    ManualConditions,
    ManualDividingHead,
    ManualGyrocompass,
    ManualQuadrant,
    ManualStand,
    ManualTrims,
    StandPosition,
)
from drivers.operator import OperatorAbort, ScriptedOperator
from drivers.protocols import Closable, Identified
from drivers.texts import render


def test_gyrocompass_reads_the_azimuth_in_dms_and_reasks_out_of_range() -> None:
    operator = ScriptedOperator(["400", "123° 27′ 21.6″"])
    gyrocompass = ManualGyrocompass("gyrocompass", operator)
    assert gyrocompass.read_azimuth_deg() == pytest.approx(123.456)
    assert operator.transcript[0].refused == "400° is above the upper limit 360°"
    assert "Sight the platform mirror with the gyrocompass (1Г17)" in operator.transcript[0].prompt


def test_gyrocompass_wraps_360_to_0() -> None:
    assert ManualGyrocompass("gyrocompass", ScriptedOperator(["360"])).read_azimuth_deg() == 0.0


def test_gyrocompass_states_its_accuracy_as_one_distribution() -> None:
    normal = ManualGyrocompass("gc", ScriptedOperator([]), accuracy_arcsec=5, accuracy_distribution="normal")
    assert (normal.accuracy_arcsec, normal.accuracy_distribution) == (5, "normal")
    assert ManualGyrocompass("gc", ScriptedOperator([])).accuracy_distribution == "rectangular"
    with pytest.raises(ValueError, match="normal or rectangular, not 'triangular'"):
        ManualGyrocompass("gc", ScriptedOperator([]), accuracy_distribution="triangular")


def test_gyrocompass_options_and_identity() -> None:
    gyrocompass = ManualGyrocompass("gc", ScriptedOperator([]), serial="0421", accuracy_arcsec=5)
    assert (gyrocompass.mirror_offset_deg, gyrocompass.accuracy_arcsec) == (90.0, 5)
    assert gyrocompass.identity() == "manual: 1Г17 gyrocompass, s/n 0421"
    assert ManualGyrocompass("gc", ScriptedOperator([])).identity() == "manual: 1Г17 gyrocompass"
    assert isinstance(gyrocompass, Identified) and isinstance(gyrocompass, Closable)
    gyrocompass.close()


def test_stand_confirmed_returns_the_nominal_angles() -> None:
    operator = ScriptedOperator([True])
    stand = ManualStand("stand", operator)
    assert stand.set_position(30.0, -15.5, 10.0) == StandPosition(30.0, -15.5, 10.0, from_verniers=False)
    assert "Ψ = 30° 0′ 0″, Θ = -15° 30′ 0″, Φ = 10° 0′ 0″" in operator.transcript[0].prompt


def test_stand_declined_takes_the_vernier_readings_with_their_ranges() -> None:
    operator = ScriptedOperator(["n", "30 03", "-41", "-15 24", "10° 6′"])
    stand = ManualStand("stand", operator)
    position = stand.set_position(30.0, -15.5, 10.0)
    angles_deg = (position.psi_deg, position.theta_deg, position.phi_deg)
    assert angles_deg == pytest.approx((30.05, -15.4, 10.1))
    assert position.from_verniers
    assert operator.transcript[2].refused == "-41° is below the lower limit -40°"


def test_stand_resolutions_and_nominal_range() -> None:
    stand = ManualStand("stand", ScriptedOperator([]))
    resolutions_deg = (stand.psi_resolution_deg, stand.theta_resolution_deg, stand.phi_resolution_deg)
    assert resolutions_deg == (0.05, 0.1, 0.1)
    with pytest.raises(ValueError, match="Θ = 45° is outside the range -40° … 40°"):
        stand.set_position(0.0, 45.0, 0.0)
    with pytest.raises(ValueError, match="Φ = -51°"):
        stand.set_position(0.0, 0.0, -51.0)
    assert stand.identity() == "manual: KPA-5 stand"


def test_stand_in_russian() -> None:
    operator = ScriptedOperator(["да"], lang="ru")
    ManualStand("стенд", operator, lang="ru").set_position(0.0, 0.0, 0.0)
    assert operator.transcript[0].prompt.startswith("Установите стенд КПА-5 в Ψ = 0° 0′ 0″")


def test_quadrant_reads_an_angle_within_its_range() -> None:
    operator = ScriptedOperator(["200", "-0 0 12"])
    quadrant = ManualQuadrant("quadrant", operator, serial="17")
    assert quadrant.read_angle_deg("spindle") == pytest.approx(-12 / 3600)
    assert operator.transcript[0].prompt == "Enter the optical quadrant reading of the spindle"
    assert quadrant.identity() == "manual: optical quadrant, s/n 17"


def test_dividing_head_spindle_confirmed_or_aborted() -> None:
    operator = ScriptedOperator([True, False], lang="ru")
    head = ManualDividingHead("head", operator, lang="ru")
    head.set_spindle("vertical")
    assert "Установите шпиндель делительной головки вертикально" in operator.transcript[0].prompt
    with pytest.raises(OperatorAbort, match="оператор не подтвердил"):
        head.set_spindle("horizontal")
    with pytest.raises(ValueError, match="vertical or horizontal"):
        head.set_spindle("sideways")  # type: ignore[arg-type]


def test_dividing_head_angle_nominal_or_read() -> None:
    head = ManualDividingHead("head", ScriptedOperator(["y", "n", "90 0 30"]))
    assert head.set_angle(90.0) == 90.0
    assert head.set_angle(90.0) == pytest.approx(90 + 30 / 3600)
    assert head.identity() == "manual: optical dividing head"


def test_unknown_language_is_refused() -> None:
    with pytest.raises(ValueError, match="lang"):
        ManualQuadrant("quadrant", ScriptedOperator([]), lang="fr")  # type: ignore[arg-type]


def test_dividing_head_mount_in_both_languages() -> None:
    operator = ScriptedOperator([True, "да", "n"])
    ManualDividingHead("head", operator).mount("accel_x", "up")
    ManualDividingHead("head", operator, lang="ru").mount("dus_y", "east")
    assert (
        operator.transcript[0].prompt
        == "Mount the device on the dividing head with the accelerometer X axis pointing up"
    )
    assert operator.transcript[1].prompt == (
        "Установите прибор на делительной головке так, чтобы ось канала Y ДУС была направлена на восток"
    )
    with pytest.raises(OperatorAbort, match="did not confirm"):
        ManualDividingHead("head", operator).mount("accel_y", "horizontal")
    with pytest.raises(ValueError, match="mount takes an axis"):
        ManualDividingHead("head", operator).mount("gyro_z", "up")  # type: ignore[arg-type]


def test_conditions_nominal_or_entered() -> None:
    operator = ScriptedOperator(["", "n", "-1", "0.002", "0,05"])
    conditions = ManualConditions("dus_conditions", operator)
    assert conditions.apply(delay_s=0.001, noise_v=0.01) == {"delay_s": 0.001, "noise_v": 0.01}
    assert conditions.apply(delay_s=0.001, noise_v=0.01) == {"delay_s": 0.002, "noise_v": 0.05}
    assert "delay 0.001 s, noise 0.01000 V" in operator.transcript[0].prompt
    assert operator.transcript[2].refused == "-1 s is below the lower limit 0 s"
    assert conditions.identity() == "manual: ДУС signal conditions"


@pytest.mark.parametrize(("value", "direction"), [(-0.02, "raise it"), (0.03, "lower it"), (0.0, "keep it")])
def test_trims_tell_which_way_and_wait(value: float, direction: str) -> None:
    operator = ScriptedOperator([""])
    ManualTrims("trims", operator).trim("ptna_x_zero", value, -0.01, 0.01, "V")
    assert operator.shown == [
        f"Trim the accelerometer X zero trim (ПТНА_X): the reading is {value:.5f} V, {direction}; "
        "the target is -0.01 V … 0.01 V"
    ]
    assert operator.transcript[-1].prompt == "Is the accelerometer X zero trim (ПТНА_X) trimmed? (Enter to read again)"


def test_trims_in_russian_and_declined() -> None:
    operator = ScriptedOperator(["нет"], lang="ru")
    with pytest.raises(OperatorAbort, match="оператор не подтвердил"):
        ManualTrims("trims", operator, lang="ru").trim("ptnd_y", 1.5, 2.0, None, "V")
    assert operator.shown == ["Подстройте ПТНД_Y (масштаб ДУС Y): показание 1,50000 В, увеличьте; цель ≥ 2 В"]


def test_every_question_carries_its_key_so_a_simulated_operator_can_answer_by_it() -> None:
    answers: dict[str, object] = {
        "gyrocompass.azimuth": "90",
        "stand.set": False,
        "stand.psi": "0 09",
        "stand.theta": "0 30",
        "stand.phi": "-0 30",
        "quadrant.angle": "0 0 5",
        "dividing_head.spindle": True,
        "dividing_head.mount": True,
        "dividing_head.angle": False,
        "dividing_head.reading": "45",
        "dus_conditions.set": False,
        "dus_conditions.delay_s": 0.001,
        "dus_conditions.noise_v": 0.0,
        "trim.ptna_x_zero": True,
    }
    operator = ScriptedOperator(lambda question: answers[question.key or ""])
    ManualGyrocompass("gyrocompass", operator).read_azimuth_deg()
    assert ManualStand("stand", operator).set_position(0, 0, 0) == StandPosition(0.15, 0.5, -0.5, True)
    ManualQuadrant("quadrant", operator).read_angle_deg()
    head = ManualDividingHead("dividing_head", operator)
    head.set_spindle("vertical")
    head.mount("accel_x", "horizontal")
    assert head.set_angle(90.0) == 45.0
    assert ManualConditions("dus_conditions", operator).apply(delay_s=0.0, noise_v=0.1) == {
        "delay_s": 0.001,
        "noise_v": 0.0,
    }
    ManualTrims("trims", operator).trim("ptna_x_zero", 0.5, -0.1, 0.1, "V")
    assert [entry.key for entry in operator.transcript if entry.kind != "show"] == list(answers)


def test_a_vernier_reading_far_from_the_setting_is_asked_again_with_the_difference() -> None:
    """More than five times the vernier's accuracy (3′ for Ψ: 15′) from the setting: the difference is
    shown and the reading asked again until it is plausible or the operator confirms it."""
    operator = ScriptedOperator(["n", "93", "n", "90 02", "0", "0"])
    position = ManualStand("stand", operator).set_position(90.0, 0.0, 0.0)
    assert (position.psi_deg, position.remarks) == (pytest.approx(90 + 2 / 60), ())
    asked = [entry.prompt for entry in operator.transcript if entry.key == "stand.far.psi"]
    assert asked == [
        "The reading Ψ = 93° 0′ 0″ differs from the setting 90° 0′ 0″ by 3° 0′ 0″, more than five times the "
        "vernier's accuracy (0° 15′ 0″). Is the reading right? (no: enter it again)"
    ]


def test_a_far_reading_the_operator_confirms_is_kept_as_a_deviation() -> None:
    operator = ScriptedOperator(["нет", "359", "да", "0 30", "0"], lang="ru")
    position = ManualStand("stand", operator, lang="ru").set_position(1.0, 0.0, 0.0)
    assert position.psi_deg == 359.0 and position.theta_deg == 0.5
    assert [render(remark, "ru") for remark in position.remarks] == [
        "Ψ: отсчёт по нониусу 359° 0′ 0″ отличается от заданного 1° 0′ 0″ на -2° 0′ 0″ (больше 0° 15′ 0″); "
        "оператор подтвердил отсчёт",
    ]
    assert render(position.remarks[0], "en").startswith("Ψ: the vernier reading 359° 0′ 0″")
