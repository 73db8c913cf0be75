schema: npo-procedure/1
id: stage2_eps_n
version: "1.0"
title:
  ru: "Этап 2. Серии вращений и угол εN"
  en: "Stage 2. Rotation series and the angle εN"
description:
  ru: >-
    Ось OZ вертикальна. Платформа вращается с постоянной малой скоростью n оборотов в одну сторону и
    n в другую; εN вычисляется по отсчётам компаратора и по гармоническому МНК сигнала ДУС, который
    вольтметр измеряет по импульсам платформы в заданных углах (в протокол идёт оценка с меньшей
    неопределённостью, другая рядом как контроль), по нему азимут Ψ = 360° − εN, который
    сравнивается с азимутом по гирокомпасу. Опыты повторяются при разных скоростях, вносимых
    фазовых сдвигах (запаздывании) и уровнях шума ДУС; гармоническому МНК для той же точности нужно
    во много раз меньше оборотов.
  en: >-
    OZ vertical. The platform turns at a small constant speed n turns one way and n back; εN follows
    from the comparator readings and from the harmonic fit of the rate sensor (ДУС) signal, which the voltmeter
    reads at the platform's trigger pulses (the estimate with the smaller uncertainty is reported,
    the other beside it as a check), the azimuth Ψ = 360° − εN from it, compared with the gyrocompass
    azimuth. The series are repeated for several speeds, introduced phase shifts (delays) and noise
    levels of the rate sensor (ДУС); the harmonic fit reaches a given accuracy in far fewer turns.
instruments: [voltmeter_y, sa1, platform, dividing_head, quadrant, gyrocompass, dus_conditions]
parameters:
  speeds_dps: {value: [3.0, 6.0], unit: deg/s, title: {ru: "Скорости платформы", en: "Platform speeds"}}
  delays_s: {value: [0.0, 0.5], unit: s, title: {ru: "Вносимое запаздывание ДУС", en: "Introduced rate sensor (ДУС) delay"}}
  noise_levels_v: {value: [0.002, 0.01], unit: V, title: {ru: "Уровень шума ДУС", en: "Rate sensor (ДУС) noise level"}}
  repeats: {value: 2, title: {ru: "Повторения", en: "Repeats"}}
  turns:
    value: 2
    unit: turn
    title:
      ru: "Оборотов в каждую сторону в сериях матрицы (гармоническому МНК хватает меньшего)"
      en: "Turns each way of the matrix's series (the harmonic fit needs fewer)"
  azimuth_tolerance_deg: {value: 0.5, unit: deg, title: {ru: "Допуск азимута", en: "Azimuth tolerance"}}
  verticality_deg: {value: 0.05, unit: deg, title: {ru: "Допуск вертикальности", en: "Verticality tolerance"}}
steps:
  - id: mount
    kind: instruction
    text:
      ru: "Установите прибор на делительную головку осью OZ вертикально; зеркало платформы — в поле зрения гирокомпаса 1Г17."
      en: "Mount the device on the dividing head with OZ vertical; the platform mirror in view of the gyrocompass (1Г17)."
  - id: spindle_vertical
    kind: set
    instrument: dividing_head
    action: spindle
    value: vertical
  - id: verticality
    kind: entry
    instrument: quadrant
    action: angle
    args: {subject: OZ}
    name: verticality
  - id: check_verticality
    kind: check
    title: {ru: "Вертикальность оси OZ", en: "Verticality of the OZ axis"}
    value: $verticality
    nominal: 0
    tolerance: $verticality_deg
    source: provisional
    standard_uncertainty: $accuracy.quadrant_u_deg
    unit: deg
    on_fail: abort
  - id: sighting_platform
    kind: set
    instrument: platform
    action: stop
    name: sighting_platform
  - id: reference
    kind: entry
    instrument: gyrocompass
    action: azimuth
    args: {platform_deg: $sighting_platform}
    name: reference
  - id: sa1_omega
    kind: set
    instrument: sa1
    action: position
    value: omega
  - id: conditions
    kind: loop
    title: {ru: "Условия опыта", en: "Test conditions"}
    matrix:
      speed_dps: $speeds_dps
      delay_s: $delays_s
      noise_v: $noise_levels_v
      turns_each_way: $turns
    repeats: $repeats
    steps:
      - id: dus
        kind: set
        instrument: dus_conditions
        action: apply
        args: {delay_s: $delay_s, noise_v: $noise_v}
        name: dus
      - id: series
        kind: series
        turns: $turns_each_way
        speed_dps: $speed_dps
        sample: voltmeter_y
        sampling: triggered
        name: eps_n
      - id: azimuth
        kind: compute
        function: level_azimuth
        inputs: {eps_n_deg: $eps_n}
        name: azimuth
      - id: error
        kind: compute
        function: angle_error
        inputs: {computed_deg: $azimuth.psi_deg, reference_deg: $reference}
        name: error
      - id: check_azimuth
        kind: check
        title: {ru: "Погрешность азимута", en: "Azimuth error"}
        value: $error.error_deg
        nominal: 0
        tolerance: $azimuth_tolerance_deg
        source: provisional
        unit: deg
  - id: dus_reset
    kind: set
    instrument: dus_conditions
    action: apply
    args: {delay_s: 0, noise_v: 0}
    text:
      ru: "Снимите вносимые запаздывание и шум ДУС."
      en: "Remove the delay and noise introduced into the rate sensor (ДУС) signal."
  - id: sa1_safe
    kind: set
    instrument: sa1
    action: position
    value: a
