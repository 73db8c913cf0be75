schema: npo-procedure/1
id: stage2_eps_n
version: "1.1.1"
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
    во много раз меньше оборотов. Всё это повторяется при нескольких установках делительной головки
    (по умолчанию четырёх, через 90°), при каждой со своим визированием зеркала гирокомпасом, чтобы
    отделить постоянную часть погрешности (методическая погрешность, смещение зеркала) от части,
    поворачивающейся с азимутом (наклон оси вращения платформы).
  en: >-
    OZ vertical. The platform turns at a small constant speed n turns one way and n back; εN follows
    from the comparator readings and from the harmonic fit of the rate sensor (ДУС) signal, which the voltmeter
    reads at the platform's trigger pulses (the estimate with the smaller uncertainty is reported,
    the other beside it as a check), the azimuth Ψ = 360° − εN from it, compared with the gyrocompass
    azimuth. The series are repeated for several speeds, introduced phase shifts (delays) and noise
    levels of the rate sensor (ДУС); the harmonic fit reaches a given accuracy in far fewer turns. All
    of it is repeated at several settings of the dividing head (four, 90° apart, by default), each
    with its own sighting of the mirror by the gyrocompass, to separate the part of the error that
    stays (the method's error, the mirror offset) from the part that turns with the azimuth (a tilt
    of the platform's rotation axis).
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
  azimuths_deg:
    value: [0, 90, 180, 270]
    unit: deg
    title:
      ru: "Установки делительной головки (повороты прибора по азимуту)"
      en: "Settings of the dividing head (turns of the device in azimuth)"
  azimuth_tolerance_deg: {value: 0.5, unit: deg, title: {ru: "Допуск азимута", en: "Azimuth tolerance"}}
  verticality_deg: {value: 0.05, unit: deg, title: {ru: "Допуск вертикальности", en: "Verticality tolerance"}}
steps:
  - id: ambient
    kind: ambient
    title: {ru: "Температура, давление и влажность воздуха", en: "Air temperature, pressure and humidity"}
  - id: mount
    kind: instruction
    title: {ru: "Установка прибора осью OZ вертикально", en: "Mounting the device with OZ vertical"}
    text:
      ru: "Установите прибор на делительную головку осью OZ вертикально; зеркало платформы — в поле зрения гирокомпаса 1Г17."
      en: "Mount the device on the dividing head with OZ vertical; the platform mirror in view of the gyrocompass (1Г17)."
  - id: spindle_vertical
    kind: set
    title: {ru: "Шпиндель делительной головки — вертикально", en: "Dividing head spindle vertical"}
    instrument: dividing_head
    action: spindle
    value: vertical
  - id: verticality
    kind: entry
    title: {ru: "Отсчёт квадранта: вертикальность оси OZ", en: "Quadrant reading: the verticality of OZ"}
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
  - id: sa1_omega
    kind: set
    title: {ru: "SA1 в положение «ω»", en: "SA1 to «ω»"}
    instrument: sa1
    action: position
    value: omega
  - id: azimuths
    kind: loop
    title: {ru: "Азимуты делительной головки", en: "Azimuths of the dividing head"}
    matrix:
      head_deg: $azimuths_deg
    steps:
      - id: head
        kind: set
        title: {ru: "Делительная головка на заданный азимут", en: "Dividing head to the azimuth setting"}
        instrument: dividing_head
        action: angle
        value: $head_deg
        name: head
      - id: sighting_platform
        kind: set
        title: {ru: "Остановка платформы для визирования", en: "Platform stopped for the sighting"}
        instrument: platform
        action: stop
        name: sighting_platform
      - id: reference
        kind: entry
        title: {ru: "Азимут платформы по гирокомпасу", en: "The platform's azimuth by the gyrocompass"}
        instrument: gyrocompass
        action: azimuth
        args: {platform_deg: $sighting_platform}
        name: reference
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
            title: {ru: "Вносимые запаздывание и шум ДУС", en: "The rate sensor (ДУС) delay and noise introduced"}
            instrument: dus_conditions
            action: apply
            args: {delay_s: $delay_s, noise_v: $noise_v}
            name: dus
          - id: series
            kind: series
            title: {ru: "Серия вращений платформы, εN", en: "Platform rotation series, εN"}
            turns: $turns_each_way
            speed_dps: $speed_dps
            sample: voltmeter_y
            sampling: triggered
            name: eps_n
          - id: azimuth
            kind: compute
            title: {ru: "Азимут по углу εN", en: "The azimuth from εN"}
            function: level_azimuth
            inputs: {eps_n_deg: $eps_n}
            name: azimuth
          - id: error
            kind: compute
            title: {ru: "Погрешность азимута относительно гирокомпаса", en: "The azimuth's error against the gyrocompass"}
            function: angle_error
            inputs: {computed_deg: $azimuth.psi_deg, reference_deg: $reference}
            name: error
          - id: error_budget
            kind: compute
            title: {ru: "Бюджет неопределённости азимута", en: "The azimuth's uncertainty budget"}
            function: stage2_error_budget
            inputs: {series: $eps_n, uncertainty: $uncertainty}
            name: error_budget
          - id: check_azimuth
            kind: check
            title: {ru: "Погрешность азимута", en: "Azimuth error"}
            value: $error.error_deg
            nominal: 0
            tolerance: $azimuth_tolerance_deg
            source: provisional
            standard_uncertainty: $error_budget.u_deg
            coverage_factor: $error_budget.k
            unit: deg
  - id: dus_reset
    kind: set
    title: {ru: "Снятие вносимых запаздывания и шума ДУС", en: "The rate sensor (ДУС) delay and noise removed"}
    instrument: dus_conditions
    action: apply
    args: {delay_s: 0, noise_v: 0}
    text:
      ru: "Снимите вносимые запаздывание и шум ДУС."
      en: "Remove the delay and noise introduced into the rate sensor (ДУС) signal."
  - id: sa1_safe
    kind: set
    title: {ru: "SA1 в положение «a» по окончании", en: "SA1 back to «a» at the end"}
    instrument: sa1
    action: position
    value: a
