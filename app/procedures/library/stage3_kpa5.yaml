schema: npo-procedure/1
id: stage3_kpa5
version: "1.1.1"
title:
  ru: "Этап 3. Углы Эйлера–Крылова на стенде КПА-5"
  en: "Stage 3. Euler–Krylov angles on the KPA-5 stand"
description:
  ru: >-
    Прибор закреплён на стенде КПА-5, стенд выставлен в горизонт и на север по квадранту и гирокомпасу.
    Напряжения акселерометров переводятся по последней успешной калибровке этапа 1 этого прибора
    (масштаб и нуль каждого акселерометра). В каждом положении стенда (Ψ, Θ, Φ): SA1 в «a», отсчёты
    ЦВX, ЦВY, вычисление Θ и Φ; SA1 в «ω»,
    вращение платформы в обе стороны, εN; вычисление Ψ и сравнение с установками стенда. Ψ отвергается,
    если амплитуда ДУС в серии меньше заданной кратности (гистерезиса + шума) или если проекция
    скорости вращения Земли, которую она показывает (амплитуда × масштаб канала Y ДУС по калибровке),
    ниже порога или расходится с проекцией выбранного корня более чем на 20 %.
  en: >-
    The device is fixed on the KPA-5 stand, aligned to the level and to North with the quadrant and the
    gyrocompass. The accelerometers' voltages are converted with the device's latest passed stage-1
    calibration (each accelerometer's scale and zero). In each stand position (Ψ, Θ, Φ): SA1 to «a»,
    read the voltmeters X (ЦВX) and Y (ЦВY), compute Θ and Φ; SA1 to
    «ω», rotate the platform both ways, εN; compute Ψ and compare with the stand's settings. Ψ is
    refused when the rate sensor (ДУС) amplitude the series saw is below the given multiple of (hysteresis + noise),
    or when the Earth-rate projection it shows (amplitude × the calibrated scale of its channel Y) is below the
    threshold or disagrees with the chosen root's by more than 20 %.
instruments: [voltmeter_x, voltmeter_y, sa1, platform, stand]
parameters:
  psi_values: {value: [0, 45, 90, 135, 180, 225, 270, 315], unit: deg, title: {ru: "Значения Ψ", en: "Ψ settings"}}
  theta_values: {value: [-15, 0, 15], unit: deg, title: {ru: "Значения Θ", en: "Θ settings"}}
  phi_values: {value: [-15, 0, 15], unit: deg, title: {ru: "Значения Φ", en: "Φ settings"}}
  repeats: {value: 1, title: {ru: "Повторения", en: "Repeats"}}
  turns: {value: 2, unit: turn, title: {ru: "Оборотов в каждую сторону", en: "Turns each way"}}
  speed_dps: {value: 6.0, unit: deg/s, title: {ru: "Скорость платформы", en: "Platform speed"}}
  samples: {value: 10, title: {ru: "Отсчётов вольтметра", en: "Voltmeter readings"}}
  accel_scale_v_per_ms2:
    value: 0.5
    unit: V/(m/s²)
    title:
      ru: "Номинальный масштаб акселерометров K_a (только без калибровки, по решению оператора)"
      en: "Nominal accelerometer scale K_a (only without a calibration, on the operator's override)"
  dus_scale_dph_per_v:
    value: 10.0
    unit: (°/h)/V
    title:
      ru: "Номинальный масштаб ДУС (только без калибровки, по решению оператора)"
      en: "Nominal rate sensor (ДУС) scale (only without a calibration, on the operator's override)"
  comparator_hysteresis_v:
    value: 0.05
    unit: V
    title: {ru: "Порог гистерезиса компаратора", en: "The comparator's hysteresis threshold"}
  dus_noise_v:
    value: 0.001
    unit: V
    title: {ru: "Шум сигнала ДУС (СКЗ)", en: "The rate sensor (ДУС) signal's noise (rms)"}
  dus_signal_multiple:
    value: 3
    title:
      ru: "Наименьшая амплитуда ДУС в долях (гистерезис + шум)"
      en: "The least rate sensor (ДУС) amplitude, in multiples of hysteresis plus noise"
  tilt_limit_deg:
    value: 20
    unit: deg
    title: {ru: "Предел наклона Θ, Φ по методике", en: "The method's tilt limit of Θ, Φ"}
  axis_tilt_deg:
    value: 0.02
    unit: deg
    title:
      ru: "Предел наклона оси вращения платформы к оси OZ прибора (для бюджета Ψ; предварительно)"
      en: "Limit of the tilt of the platform's rotation axis from the device's OZ (for the Ψ budget; provisional)"
  psi_tolerance_deg: {value: 0.5, unit: deg, title: {ru: "Допуск по Ψ", en: "Ψ tolerance"}}
  tilt_tolerance_deg: {value: 0.2, unit: deg, title: {ru: "Допуск по Θ, Φ", en: "Θ, Φ tolerance"}}
steps:
  - id: ambient
    kind: ambient
    title: {ru: "Температура, давление и влажность воздуха", en: "Air temperature, pressure and humidity"}
  - id: mount
    kind: instruction
    title: {ru: "Установка прибора на стенд КПА-5", en: "Mounting the device on the KPA-5 stand"}
    text:
      ru: "Закрепите прибор на стенде КПА-5; выставьте стенд в горизонт по квадранту и на север по гирокомпасу."
      en: "Fix the device on the KPA-5 stand; align the stand to the level with the quadrant and to North with the gyrocompass."
  - id: positions
    kind: loop
    title: {ru: "Положения стенда", en: "Stand positions"}
    matrix:
      psi_deg: $psi_values
      theta_deg: $theta_values
      phi_deg: $phi_values
    repeats: $repeats
    steps:
      - id: stand
        kind: set
        title: {ru: "Установка стенда в положение Ψ, Θ, Φ", en: "The stand to the position Ψ, Θ, Φ"}
        instrument: stand
        action: position
        args: {psi_deg: $psi_deg, theta_deg: $theta_deg, phi_deg: $phi_deg}
        name: set
      - id: sa1_a
        kind: set
        title: {ru: "SA1 в положение «a»", en: "SA1 to «a»"}
        instrument: sa1
        action: position
        value: a
      - id: u_x
        kind: measure
        title: {ru: "Отсчёт ЦВX", en: "Voltmeter X (ЦВX) reading"}
        instrument: voltmeter_x
        samples: $samples
        name: u_x
      - id: u_y
        kind: measure
        title: {ru: "Отсчёт ЦВY", en: "Voltmeter Y (ЦВY) reading"}
        instrument: voltmeter_y
        samples: $samples
        name: u_y
      - id: tilt
        kind: compute
        title: {ru: "Углы Θ и Φ по акселерометрам", en: "Θ and Φ from the accelerometers"}
        function: tilt
        inputs: {u_x_v: $u_x, u_y_v: $u_y, g_ms2: $site.g_ms2,
                 scale_x_v_per_ms2: $calibration.accel_x_scale_v_per_ms2, zero_x_v: $calibration.accel_x_zero_v,
                 scale_y_v_per_ms2: $calibration.accel_y_scale_v_per_ms2, zero_y_v: $calibration.accel_y_zero_v}
        name: tilt
      - id: sa1_omega
        kind: set
        title: {ru: "SA1 в положение «ω»", en: "SA1 to «ω»"}
        instrument: sa1
        action: position
        value: omega
      - id: series
        kind: series
        title: {ru: "Серия вращений платформы, εN", en: "Platform rotation series, εN"}
        turns: $turns
        speed_dps: $speed_dps
        sample: voltmeter_y
        sampling: triggered
        name: eps_n
      - id: azimuth
        kind: compute
        title: {ru: "Угол Ψ по Θ, Φ и εN", en: "Ψ from Θ, Φ and εN"}
        function: azimuth
        inputs: {theta_deg: $tilt.theta_deg, phi_deg: $tilt.phi_deg, eps_n_deg: $eps_n, lat_deg: $site.latitude_deg,
                 dus_amplitude_v: $eps_n.amplitude_v, dus_scale_dph_per_v: $calibration.dus_y_scale_dph_per_v,
                 comparator_hysteresis_v: $comparator_hysteresis_v, dus_noise_v: $dus_noise_v,
                 dus_signal_multiple: $dus_signal_multiple}
        name: azimuth
      - id: errors
        kind: compute
        title: {ru: "Погрешности Ψ, Θ, Φ относительно стенда", en: "The errors of Ψ, Θ, Φ against the stand"}
        function: attitude_errors
        inputs: {psi_deg: $azimuth.psi_deg, theta_deg: $tilt.theta_deg, phi_deg: $tilt.phi_deg,
                 psi_set_deg: $set.psi_deg, theta_set_deg: $set.theta_deg, phi_set_deg: $set.phi_deg}
        name: errors
      - id: budgets
        kind: compute
        title: {ru: "Бюджеты неопределённости Ψ, Θ, Φ", en: "The uncertainty budgets of Ψ, Θ, Φ"}
        function: stage3_error_budgets
        inputs: {series: $eps_n, uncertainty: $uncertainty, u_x: $u_x, u_y: $u_y,
                 theta_deg: $tilt.theta_deg, phi_deg: $tilt.phi_deg, lat_deg: $site.latitude_deg, g_ms2: $site.g_ms2,
                 scale_x_v_per_ms2: $calibration.accel_x_scale_v_per_ms2, zero_x_v: $calibration.accel_x_zero_v,
                 scale_y_v_per_ms2: $calibration.accel_y_scale_v_per_ms2, zero_y_v: $calibration.accel_y_zero_v,
                 axis_tilt_deg: $axis_tilt_deg}
        name: budgets
      - id: check_psi
        kind: check
        title: {ru: "Погрешность Ψ", en: "Error of Ψ"}
        value: $errors.psi_error_deg
        nominal: 0
        tolerance: $psi_tolerance_deg
        source: provisional
        standard_uncertainty: $budgets.psi_u_deg
        coverage_factor: $budgets.psi_k
        unit: deg
      - id: check_theta
        kind: check
        title: {ru: "Погрешность Θ", en: "Error of Θ"}
        value: $errors.theta_error_deg
        nominal: 0
        tolerance: $tilt_tolerance_deg
        source: provisional
        standard_uncertainty: $budgets.theta_u_deg
        coverage_factor: $budgets.theta_k
        unit: deg
      - id: check_phi
        kind: check
        title: {ru: "Погрешность Φ", en: "Error of Φ"}
        value: $errors.phi_error_deg
        nominal: 0
        tolerance: $tilt_tolerance_deg
        source: provisional
        standard_uncertainty: $budgets.phi_u_deg
        coverage_factor: $budgets.phi_k
        unit: deg
