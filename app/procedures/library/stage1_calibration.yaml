schema: npo-procedure/1
id: stage1_calibration
version: "1.2.1"
title:
  ru: "Этап 1. Калибровка акселерометров и ДУС"
  en: "Stage 1. Calibration of the accelerometers and the rate sensor (ДУС)"
description:
  ru: >-
    Прибор на оптической делительной головке, ось OZ вдоль шпинделя. В начале — температура (давление,
    влажность) воздуха; вертикальность шпинделя проверяется квадрантом в двух ортогональных плоскостях;
    гирокомпас по зеркалу платформы даёт начальный азимут осей ДУС. Каждая ось акселерометра
    выставляется горизонтально (подстройка нуля в ПТНА), затем вертикально вверх и вниз (подстройка
    масштаба в ПТНА). Каждый канал ДУС выставляется горизонтально по линии Восток–Запад (компенсация
    нуля в УПДУС), затем поворотом на 90° по азимуту в плоскость меридиана (подстройка масштаба в ПТНД):
    шпиндель снова вертикален и проверен, отсчёты делительной головки для линии Восток–Запад и для
    меридиана вычислены по начальному азимуту.
  en: >-
    The device on the optical dividing head, OZ along the spindle. First the air temperature (pressure,
    humidity); the spindle's verticality is checked with the quadrant in two orthogonal planes; the
    gyrocompass, sighting the platform's mirror, gives the initial azimuth of the rate sensor (ДУС)
    axes. Each accelerometer axis is brought horizontal (its zero trimmed with the resistor ПТНА), then
    vertical up and down (its scale trimmed with ПТНА). With the spindle vertical again and checked,
    each rate sensor (ДУС) channel's axis is brought East–West (its zero compensated with УПДУС), then
    turned 90° in azimuth into the meridian (its scale trimmed with ПТНД), the dividing head's settings
    for both computed from the initial azimuth.
instruments: [voltmeter_x, voltmeter_y, sa1, platform, dividing_head, quadrant, gyrocompass, trims]
parameters:
  samples: {value: 10, title: {ru: "Отсчётов вольтметра", en: "Voltmeter readings"}}
  accel_scale_v_per_ms2: {value: 0.5, unit: V/(m/s²), title: {ru: "Номинальный масштаб акселерометра", en: "Nominal accelerometer scale"}}
  dus_scale_dph_per_v: {value: 10.0, unit: (°/h)/V, title: {ru: "Номинальный масштаб ДУС", en: "Nominal rate sensor (ДУС) scale"}}
  zero_tolerance_v: {value: 0.002, unit: V, title: {ru: "Допуск нуля", en: "Zero tolerance"}}
  scale_tolerance: {value: 0.002, title: {ru: "Относительный допуск масштаба", en: "Relative scale tolerance"}}
  # The trims aim at half the tolerances: the zero and the scale found afterwards, from readings taken
  # again with their noise, are checked against the whole tolerances
  zero_trim_tolerance_v: {value: 0.001, unit: V, title: {ru: "Допуск подстройки нуля", en: "Zero trim tolerance"}}
  scale_trim_tolerance: {value: 0.001, title: {ru: "Относительный допуск подстройки масштаба", en: "Relative scale trim tolerance"}}
  verticality_deg: {value: 0.05, unit: deg, title: {ru: "Допуск вертикальности шпинделя", en: "Spindle verticality tolerance"}}
steps:
  - id: ambient
    kind: ambient
    title: {ru: "Температура, давление и влажность воздуха", en: "Air temperature, pressure and humidity"}
  - id: mount
    kind: instruction
    title: {ru: "Установка прибора на делительную головку", en: "Mounting the device on the dividing head"}
    text:
      ru: "Установите прибор на делительную головку стола 1 осью OZ вдоль шпинделя."
      en: "Mount the device on the dividing head of table 1 with OZ along the spindle."
  - id: spindle_vertical
    kind: set
    title: {ru: "Шпиндель делительной головки — вертикально", en: "Dividing head spindle vertical"}
    instrument: dividing_head
    action: spindle
    value: vertical
  - id: verticality_xz
    kind: entry
    title: {ru: "Отсчёт квадранта: вертикальность шпинделя в плоскости XZ", en: "Quadrant reading: the spindle's verticality in the XZ plane"}
    instrument: quadrant
    action: angle
    args: {subject: spindle, plane: xz}
    name: verticality_xz
  - id: check_verticality_xz
    kind: check
    title: {ru: "Вертикальность шпинделя, плоскость XZ", en: "Verticality of the spindle, XZ plane"}
    value: $verticality_xz
    nominal: 0
    tolerance: $verticality_deg
    source: provisional
    standard_uncertainty: $accuracy.quadrant_u_deg
    unit: deg
    on_fail: abort
  - id: verticality_yz
    kind: entry
    title: {ru: "Отсчёт квадранта: вертикальность шпинделя в плоскости YZ", en: "Quadrant reading: the spindle's verticality in the YZ plane"}
    instrument: quadrant
    action: angle
    args: {subject: spindle, plane: yz}
    name: verticality_yz
  - id: check_verticality_yz
    kind: check
    title: {ru: "Вертикальность шпинделя, плоскость YZ", en: "Verticality of the spindle, YZ plane"}
    value: $verticality_yz
    nominal: 0
    tolerance: $verticality_deg
    source: provisional
    standard_uncertainty: $accuracy.quadrant_u_deg
    unit: deg
    on_fail: abort
  - id: sighting_platform
    kind: set
    title: {ru: "Остановка платформы для визирования", en: "Platform stopped for the sighting"}
    instrument: platform
    action: stop
    name: sighting_platform
  # the head's reading at the sighting ties the gyrocompass's azimuth to the head's scale
  - id: sighting_head
    kind: set
    title: {ru: "Делительная головка на 0° для визирования", en: "Dividing head to 0° for the sighting"}
    instrument: dividing_head
    action: angle
    value: 0
    name: sighting_head
  - id: initial_azimuth
    kind: entry
    title: {ru: "Начальный азимут платформы по гирокомпасу", en: "The platform's initial azimuth by the gyrocompass"}
    instrument: gyrocompass
    action: azimuth
    args: {platform_deg: $sighting_platform}
    name: initial_azimuth
  - id: head_settings
    kind: compute
    title: {ru: "Отсчёты делительной головки для каналов ДУС", en: "Dividing head settings for the rate sensor (ДУС) channels"}
    function: dus_head_settings
    inputs: {x_azimuth_deg: $initial_azimuth, platform_deg: $sighting_platform, head_deg: $sighting_head}
    name: head_settings
  - id: spindle_horizontal
    kind: set
    title: {ru: "Шпиндель делительной головки — горизонтально", en: "Dividing head spindle horizontal"}
    instrument: dividing_head
    action: spindle
    value: horizontal
  - id: sa1_a
    kind: set
    title: {ru: "SA1 в положение «a»", en: "SA1 to «a»"}
    instrument: sa1
    action: position
    value: a
  - id: accel_target
    kind: compute
    title: {ru: "Заданное напряжение акселерометров", en: "The accelerometers' target voltage"}
    function: accel_target
    inputs: {scale_v_per_ms2: $accel_scale_v_per_ms2, g_ms2: $site.g_ms2, relative_tolerance: $scale_tolerance, trim_tolerance: $scale_trim_tolerance}
    name: accel_target
  - id: axx_horizontal
    kind: set
    title: {ru: "Ось акселерометра X — горизонтально", en: "Accelerometer X axis horizontal"}
    instrument: dividing_head
    action: mount
    args: {axis: accel_x, pointing: horizontal}
  - id: axx_zero_before
    kind: measure
    title: {ru: "Отсчёт ЦВX: нуль акселерометра X до подстройки", en: "Voltmeter X (ЦВX) reading: accelerometer X zero before the trim"}
    instrument: voltmeter_x
    samples: $samples
    name: axx_zero_before
  - id: axx_zero_trim
    kind: adjust
    title: {ru: "Подстройка нуля акселерометра X", en: "Zero trim of accelerometer X"}
    instrument: voltmeter_x
    resistor: ptna_x_zero
    nominal: 0
    tolerance: $zero_trim_tolerance_v
    source: provisional
    unit: V
    name: axx_zero_trim
  - id: axx_zero_after
    kind: measure
    title: {ru: "Отсчёт ЦВX: нуль акселерометра X после подстройки", en: "Voltmeter X (ЦВX) reading: accelerometer X zero after the trim"}
    instrument: voltmeter_x
    samples: $samples
    name: axx_zero_after
  - id: axx_up
    kind: set
    title: {ru: "Ось акселерометра X — вверх", en: "Accelerometer X axis up"}
    instrument: dividing_head
    action: mount
    args: {axis: accel_x, pointing: up}
  - id: axx_up_before
    kind: measure
    title: {ru: "Отсчёт ЦВX: акселерометр X вверх, до подстройки", en: "Voltmeter X (ЦВX) reading: accelerometer X up, before the trim"}
    instrument: voltmeter_x
    samples: $samples
    name: axx_up_before
  - id: axx_down
    kind: set
    title: {ru: "Ось акселерометра X — вниз", en: "Accelerometer X axis down"}
    instrument: dividing_head
    action: mount
    args: {axis: accel_x, pointing: down}
  - id: axx_down_before
    kind: measure
    title: {ru: "Отсчёт ЦВX: акселерометр X вниз, до подстройки", en: "Voltmeter X (ЦВX) reading: accelerometer X down, before the trim"}
    instrument: voltmeter_x
    samples: $samples
    name: axx_down_before
  - id: axx_before
    kind: compute
    title: {ru: "Нуль и масштаб акселерометра X до подстройки", en: "Accelerometer X zero and scale before the trim"}
    function: accelerometer_calibration
    inputs: {u_horizontal_v: $axx_zero_before, u_up_v: $axx_up_before, u_down_v: $axx_down_before, g_ms2: $site.g_ms2, reading_u_v: $axx_zero_before.u}
    calibration: {sensor: accel_x, phase: before}
    name: axx_before
  - id: axx_up_again
    kind: set
    title: {ru: "Ось акселерометра X — снова вверх", en: "Accelerometer X axis up again"}
    instrument: dividing_head
    action: mount
    args: {axis: accel_x, pointing: up}
  - id: axx_scale_trim
    kind: adjust
    title: {ru: "Подстройка масштаба акселерометра X", en: "Scale trim of accelerometer X"}
    instrument: voltmeter_x
    resistor: ptna_x_scale
    nominal: $accel_target.u_up_v
    tolerance: $accel_target.tolerance_v
    source: provisional
    unit: V
    name: axx_scale_trim
  - id: axx_up_after
    kind: measure
    title: {ru: "Отсчёт ЦВX: акселерометр X вверх, после подстройки", en: "Voltmeter X (ЦВX) reading: accelerometer X up, after the trim"}
    instrument: voltmeter_x
    samples: $samples
    name: axx_up_after
  - id: axx_down_again
    kind: set
    title: {ru: "Ось акселерометра X — снова вниз", en: "Accelerometer X axis down again"}
    instrument: dividing_head
    action: mount
    args: {axis: accel_x, pointing: down}
  - id: axx_down_after
    kind: measure
    title: {ru: "Отсчёт ЦВX: акселерометр X вниз, после подстройки", en: "Voltmeter X (ЦВX) reading: accelerometer X down, after the trim"}
    instrument: voltmeter_x
    samples: $samples
    name: axx_down_after
  - id: axx_after
    kind: compute
    title: {ru: "Нуль и масштаб акселерометра X после подстройки", en: "Accelerometer X zero and scale after the trim"}
    function: accelerometer_calibration
    inputs: {u_horizontal_v: $axx_zero_after, u_up_v: $axx_up_after, u_down_v: $axx_down_after, g_ms2: $site.g_ms2, reading_u_v: $axx_zero_after.u}
    calibration: {sensor: accel_x, phase: after}
    name: axx_after
  - id: axx_zero_check
    kind: check
    title: {ru: "Нуль акселерометра X после подстройки", en: "Zero of the accelerometer X after trimming"}
    value: $axx_after.zero_v
    nominal: 0
    tolerance: $zero_tolerance_v
    source: provisional
    standard_uncertainty: $axx_after.zero_u_v
    unit: V
    name: axx_zero
  - id: axx_scale_check
    kind: check
    title: {ru: "Масштаб акселерометра X после подстройки", en: "Scale of the accelerometer X after trimming"}
    value: $axx_after.scale_v_per_ms2
    nominal: $accel_scale_v_per_ms2
    tolerance: $accel_target.scale_tolerance_v_per_ms2
    source: provisional
    standard_uncertainty: $axx_after.scale_u_v_per_ms2
    unit: V/(m/s²)
    name: axx_scale
  - id: axy_horizontal
    kind: set
    title: {ru: "Ось акселерометра Y — горизонтально", en: "Accelerometer Y axis horizontal"}
    instrument: dividing_head
    action: mount
    args: {axis: accel_y, pointing: horizontal}
  - id: axy_zero_before
    kind: measure
    title: {ru: "Отсчёт ЦВY: нуль акселерометра Y до подстройки", en: "Voltmeter Y (ЦВY) reading: accelerometer Y zero before the trim"}
    instrument: voltmeter_y
    samples: $samples
    name: axy_zero_before
  - id: axy_zero_trim
    kind: adjust
    title: {ru: "Подстройка нуля акселерометра Y", en: "Zero trim of accelerometer Y"}
    instrument: voltmeter_y
    resistor: ptna_y_zero
    nominal: 0
    tolerance: $zero_trim_tolerance_v
    source: provisional
    unit: V
    name: axy_zero_trim
  - id: axy_zero_after
    kind: measure
    title: {ru: "Отсчёт ЦВY: нуль акселерометра Y после подстройки", en: "Voltmeter Y (ЦВY) reading: accelerometer Y zero after the trim"}
    instrument: voltmeter_y
    samples: $samples
    name: axy_zero_after
  - id: axy_up
    kind: set
    title: {ru: "Ось акселерометра Y — вверх", en: "Accelerometer Y axis up"}
    instrument: dividing_head
    action: mount
    args: {axis: accel_y, pointing: up}
  - id: axy_up_before
    kind: measure
    title: {ru: "Отсчёт ЦВY: акселерометр Y вверх, до подстройки", en: "Voltmeter Y (ЦВY) reading: accelerometer Y up, before the trim"}
    instrument: voltmeter_y
    samples: $samples
    name: axy_up_before
  - id: axy_down
    kind: set
    title: {ru: "Ось акселерометра Y — вниз", en: "Accelerometer Y axis down"}
    instrument: dividing_head
    action: mount
    args: {axis: accel_y, pointing: down}
  - id: axy_down_before
    kind: measure
    title: {ru: "Отсчёт ЦВY: акселерометр Y вниз, до подстройки", en: "Voltmeter Y (ЦВY) reading: accelerometer Y down, before the trim"}
    instrument: voltmeter_y
    samples: $samples
    name: axy_down_before
  - id: axy_before
    kind: compute
    title: {ru: "Нуль и масштаб акселерометра Y до подстройки", en: "Accelerometer Y zero and scale before the trim"}
    function: accelerometer_calibration
    inputs: {u_horizontal_v: $axy_zero_before, u_up_v: $axy_up_before, u_down_v: $axy_down_before, g_ms2: $site.g_ms2, reading_u_v: $axy_zero_before.u}
    calibration: {sensor: accel_y, phase: before}
    name: axy_before
  - id: axy_up_again
    kind: set
    title: {ru: "Ось акселерометра Y — снова вверх", en: "Accelerometer Y axis up again"}
    instrument: dividing_head
    action: mount
    args: {axis: accel_y, pointing: up}
  - id: axy_scale_trim
    kind: adjust
    title: {ru: "Подстройка масштаба акселерометра Y", en: "Scale trim of accelerometer Y"}
    instrument: voltmeter_y
    resistor: ptna_y_scale
    nominal: $accel_target.u_up_v
    tolerance: $accel_target.tolerance_v
    source: provisional
    unit: V
    name: axy_scale_trim
  - id: axy_up_after
    kind: measure
    title: {ru: "Отсчёт ЦВY: акселерометр Y вверх, после подстройки", en: "Voltmeter Y (ЦВY) reading: accelerometer Y up, after the trim"}
    instrument: voltmeter_y
    samples: $samples
    name: axy_up_after
  - id: axy_down_again
    kind: set
    title: {ru: "Ось акселерометра Y — снова вниз", en: "Accelerometer Y axis down again"}
    instrument: dividing_head
    action: mount
    args: {axis: accel_y, pointing: down}
  - id: axy_down_after
    kind: measure
    title: {ru: "Отсчёт ЦВY: акселерометр Y вниз, после подстройки", en: "Voltmeter Y (ЦВY) reading: accelerometer Y down, after the trim"}
    instrument: voltmeter_y
    samples: $samples
    name: axy_down_after
  - id: axy_after
    kind: compute
    title: {ru: "Нуль и масштаб акселерометра Y после подстройки", en: "Accelerometer Y zero and scale after the trim"}
    function: accelerometer_calibration
    inputs: {u_horizontal_v: $axy_zero_after, u_up_v: $axy_up_after, u_down_v: $axy_down_after, g_ms2: $site.g_ms2, reading_u_v: $axy_zero_after.u}
    calibration: {sensor: accel_y, phase: after}
    name: axy_after
  - id: axy_zero_check
    kind: check
    title: {ru: "Нуль акселерометра Y после подстройки", en: "Zero of the accelerometer Y after trimming"}
    value: $axy_after.zero_v
    nominal: 0
    tolerance: $zero_tolerance_v
    source: provisional
    standard_uncertainty: $axy_after.zero_u_v
    unit: V
    name: axy_zero
  - id: axy_scale_check
    kind: check
    title: {ru: "Масштаб акселерометра Y после подстройки", en: "Scale of the accelerometer Y after trimming"}
    value: $axy_after.scale_v_per_ms2
    nominal: $accel_scale_v_per_ms2
    tolerance: $accel_target.scale_tolerance_v_per_ms2
    source: provisional
    standard_uncertainty: $axy_after.scale_u_v_per_ms2
    unit: V/(m/s²)
    name: axy_scale
  - id: spindle_vertical_again
    kind: set
    title: {ru: "Шпиндель делительной головки — снова вертикально", en: "Dividing head spindle vertical again"}
    instrument: dividing_head
    action: spindle
    value: vertical
  - id: verticality_again_xz
    kind: entry
    title: {ru: "Отсчёт квадранта перед калибровкой ДУС: вертикальность шпинделя в плоскости XZ", en: "Quadrant reading before the rate sensor (ДУС) calibration: the spindle's verticality in the XZ plane"}
    instrument: quadrant
    action: angle
    args: {subject: spindle, plane: xz}
    name: verticality_again_xz
  - id: check_verticality_again_xz
    kind: check
    title: {ru: "Вертикальность шпинделя перед калибровкой ДУС, плоскость XZ", en: "Verticality of the spindle before the rate sensor (ДУС) calibration, XZ plane"}
    value: $verticality_again_xz
    nominal: 0
    tolerance: $verticality_deg
    source: provisional
    standard_uncertainty: $accuracy.quadrant_u_deg
    unit: deg
    on_fail: abort
  - id: verticality_again_yz
    kind: entry
    title: {ru: "Отсчёт квадранта перед калибровкой ДУС: вертикальность шпинделя в плоскости YZ", en: "Quadrant reading before the rate sensor (ДУС) calibration: the spindle's verticality in the YZ plane"}
    instrument: quadrant
    action: angle
    args: {subject: spindle, plane: yz}
    name: verticality_again_yz
  - id: check_verticality_again_yz
    kind: check
    title: {ru: "Вертикальность шпинделя перед калибровкой ДУС, плоскость YZ", en: "Verticality of the spindle before the rate sensor (ДУС) calibration, YZ plane"}
    value: $verticality_again_yz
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
  - id: dusx_east
    kind: set
    title: {ru: "Ось канала X ДУС — по линии Восток–Запад", en: "The rate sensor (ДУС) channel X axis East–West"}
    instrument: dividing_head
    action: angle
    value: $head_settings.dus_x_east_deg
    text:
      ru: "Ось канала X ДУС — по линии Восток–Запад: отсчёт делительной головки вычислен по начальному азимуту гирокомпаса."
      en: "The axis of the rate sensor (ДУС) channel X East–West: the dividing head's setting is computed from the gyrocompass's initial azimuth."
  - id: dusx_zero_before
    kind: measure
    title: {ru: "Отсчёт ЦВX: нуль канала X ДУС до компенсации", en: "Voltmeter X (ЦВX) reading: rate sensor (ДУС) channel X zero before the compensation"}
    instrument: voltmeter_x
    samples: $samples
    name: dusx_zero_before
  - id: dusx_zero_trim
    kind: adjust
    samples: $samples  # the ДУС's noise, 1 mV a reading, is as large as the trim's window
    title: {ru: "Компенсация нуля канала X ДУС", en: "Zero compensation of the rate sensor (ДУС) channel X"}
    instrument: voltmeter_x
    resistor: updus_x
    nominal: 0
    tolerance: $zero_trim_tolerance_v
    source: provisional
    unit: V
    name: dusx_zero_trim
  - id: dusx_zero_after
    kind: measure
    title: {ru: "Отсчёт ЦВX: нуль канала X ДУС после компенсации", en: "Voltmeter X (ЦВX) reading: rate sensor (ДУС) channel X zero after the compensation"}
    instrument: voltmeter_x
    samples: $samples
    name: dusx_zero_after
  - id: dusx_target
    kind: compute
    title: {ru: "Заданное напряжение канала X ДУС в меридиане", en: "The rate sensor (ДУС) channel X target voltage in the meridian"}
    function: dus_target
    inputs: {lat_deg: $site.latitude_deg, scale_dph_per_v: $dus_scale_dph_per_v, relative_tolerance: $scale_tolerance, trim_tolerance: $scale_trim_tolerance, zero_v: $dusx_zero_after}
    name: dusx_target
  - id: dusx_north
    kind: set
    title: {ru: "Ось канала X ДУС — в плоскости меридиана", en: "The rate sensor (ДУС) channel X axis in the meridian plane"}
    instrument: dividing_head
    action: angle
    value: $head_settings.dus_x_north_deg
    text:
      ru: "Поворот на 90° по азимуту: ось канала X ДУС — в плоскости меридиана (на север)."
      en: "A 90° turn in azimuth: the axis of the rate sensor (ДУС) channel X in the meridian (to the North)."
  - id: dusx_meridian_before
    kind: measure
    title: {ru: "Отсчёт ЦВX: канал X ДУС в меридиане, до подстройки", en: "Voltmeter X (ЦВX) reading: rate sensor (ДУС) channel X in the meridian, before the trim"}
    instrument: voltmeter_x
    samples: $samples
    name: dusx_meridian_before
  - id: dusx_before
    kind: compute
    title: {ru: "Нуль и масштаб канала X ДУС до подстройки", en: "The rate sensor (ДУС) channel X zero and scale before the trim"}
    function: dus_calibration
    inputs: {u_east_west_v: $dusx_zero_before, u_meridian_v: $dusx_meridian_before, lat_deg: $site.latitude_deg, reading_u_v: $dusx_zero_before.u,
             u_zero_at_meridian_v: $dusx_zero_after}
    calibration: {sensor: dus_x, phase: before}
    name: dusx_before
  - id: dusx_scale_trim
    kind: adjust
    samples: $samples  # the ДУС's noise, 1 mV a reading, is as large as the trim's window
    title: {ru: "Подстройка масштаба канала X ДУС", en: "Scale trim of the rate sensor (ДУС) channel X"}
    instrument: voltmeter_x
    resistor: ptnd_x
    nominal: $dusx_target.u_meridian_v
    tolerance: $dusx_target.tolerance_v
    source: provisional
    unit: V
    name: dusx_scale_trim
  - id: dusx_meridian_after
    kind: measure
    title: {ru: "Отсчёт ЦВX: канал X ДУС в меридиане, после подстройки", en: "Voltmeter X (ЦВX) reading: rate sensor (ДУС) channel X in the meridian, after the trim"}
    instrument: voltmeter_x
    samples: $samples
    name: dusx_meridian_after
  - id: dusx_after
    kind: compute
    title: {ru: "Нуль и масштаб канала X ДУС после подстройки", en: "The rate sensor (ДУС) channel X zero and scale after the trim"}
    function: dus_calibration
    inputs: {u_east_west_v: $dusx_zero_after, u_meridian_v: $dusx_meridian_after, lat_deg: $site.latitude_deg, reading_u_v: $dusx_zero_after.u}
    calibration: {sensor: dus_x, phase: after}
    name: dusx_after
  - id: dusx_zero_check
    kind: check
    title: {ru: "Нуль канала X ДУС после подстройки", en: "Zero of the rate sensor (ДУС) channel X after trimming"}
    value: $dusx_after.zero_v
    nominal: 0
    tolerance: $zero_tolerance_v
    source: provisional
    standard_uncertainty: $dusx_after.zero_u_v
    unit: V
    name: dusx_zero
  - id: dusx_scale_check
    kind: check
    title: {ru: "Масштаб канала X ДУС после подстройки", en: "Scale of the rate sensor (ДУС) channel X after trimming"}
    value: $dusx_after.scale_dph_per_v
    nominal: $dus_scale_dph_per_v
    tolerance: $dusx_target.scale_tolerance_dph_per_v
    source: provisional
    standard_uncertainty: $dusx_after.scale_u_dph_per_v
    unit: (°/h)/V
    name: dusx_scale
  - id: dusy_east
    kind: set
    title: {ru: "Ось канала Y ДУС — по линии Восток–Запад", en: "The rate sensor (ДУС) channel Y axis East–West"}
    instrument: dividing_head
    action: angle
    value: $head_settings.dus_y_east_deg
    text:
      ru: "Ось канала Y ДУС — по линии Восток–Запад: отсчёт делительной головки вычислен по начальному азимуту гирокомпаса."
      en: "The axis of the rate sensor (ДУС) channel Y East–West: the dividing head's setting is computed from the gyrocompass's initial azimuth."
  - id: dusy_zero_before
    kind: measure
    title: {ru: "Отсчёт ЦВY: нуль канала Y ДУС до компенсации", en: "Voltmeter Y (ЦВY) reading: rate sensor (ДУС) channel Y zero before the compensation"}
    instrument: voltmeter_y
    samples: $samples
    name: dusy_zero_before
  - id: dusy_zero_trim
    kind: adjust
    samples: $samples  # the ДУС's noise, 1 mV a reading, is as large as the trim's window
    title: {ru: "Компенсация нуля канала Y ДУС", en: "Zero compensation of the rate sensor (ДУС) channel Y"}
    instrument: voltmeter_y
    resistor: updus_y
    nominal: 0
    tolerance: $zero_trim_tolerance_v
    source: provisional
    unit: V
    name: dusy_zero_trim
  - id: dusy_zero_after
    kind: measure
    title: {ru: "Отсчёт ЦВY: нуль канала Y ДУС после компенсации", en: "Voltmeter Y (ЦВY) reading: rate sensor (ДУС) channel Y zero after the compensation"}
    instrument: voltmeter_y
    samples: $samples
    name: dusy_zero_after
  - id: dusy_target
    kind: compute
    title: {ru: "Заданное напряжение канала Y ДУС в меридиане", en: "The rate sensor (ДУС) channel Y target voltage in the meridian"}
    function: dus_target
    inputs: {lat_deg: $site.latitude_deg, scale_dph_per_v: $dus_scale_dph_per_v, relative_tolerance: $scale_tolerance, trim_tolerance: $scale_trim_tolerance, zero_v: $dusy_zero_after}
    name: dusy_target
  - id: dusy_north
    kind: set
    title: {ru: "Ось канала Y ДУС — в плоскости меридиана", en: "The rate sensor (ДУС) channel Y axis in the meridian plane"}
    instrument: dividing_head
    action: angle
    value: $head_settings.dus_y_north_deg
    text:
      ru: "Поворот на 90° по азимуту: ось канала Y ДУС — в плоскости меридиана (на север)."
      en: "A 90° turn in azimuth: the axis of the rate sensor (ДУС) channel Y in the meridian (to the North)."
  - id: dusy_meridian_before
    kind: measure
    title: {ru: "Отсчёт ЦВY: канал Y ДУС в меридиане, до подстройки", en: "Voltmeter Y (ЦВY) reading: rate sensor (ДУС) channel Y in the meridian, before the trim"}
    instrument: voltmeter_y
    samples: $samples
    name: dusy_meridian_before
  - id: dusy_before
    kind: compute
    title: {ru: "Нуль и масштаб канала Y ДУС до подстройки", en: "The rate sensor (ДУС) channel Y zero and scale before the trim"}
    function: dus_calibration
    inputs: {u_east_west_v: $dusy_zero_before, u_meridian_v: $dusy_meridian_before, lat_deg: $site.latitude_deg, reading_u_v: $dusy_zero_before.u,
             u_zero_at_meridian_v: $dusy_zero_after}
    calibration: {sensor: dus_y, phase: before}
    name: dusy_before
  - id: dusy_scale_trim
    kind: adjust
    samples: $samples  # the ДУС's noise, 1 mV a reading, is as large as the trim's window
    title: {ru: "Подстройка масштаба канала Y ДУС", en: "Scale trim of the rate sensor (ДУС) channel Y"}
    instrument: voltmeter_y
    resistor: ptnd_y
    nominal: $dusy_target.u_meridian_v
    tolerance: $dusy_target.tolerance_v
    source: provisional
    unit: V
    name: dusy_scale_trim
  - id: dusy_meridian_after
    kind: measure
    title: {ru: "Отсчёт ЦВY: канал Y ДУС в меридиане, после подстройки", en: "Voltmeter Y (ЦВY) reading: rate sensor (ДУС) channel Y in the meridian, after the trim"}
    instrument: voltmeter_y
    samples: $samples
    name: dusy_meridian_after
  - id: dusy_after
    kind: compute
    title: {ru: "Нуль и масштаб канала Y ДУС после подстройки", en: "The rate sensor (ДУС) channel Y zero and scale after the trim"}
    function: dus_calibration
    inputs: {u_east_west_v: $dusy_zero_after, u_meridian_v: $dusy_meridian_after, lat_deg: $site.latitude_deg, reading_u_v: $dusy_zero_after.u}
    calibration: {sensor: dus_y, phase: after}
    name: dusy_after
  - id: dusy_zero_check
    kind: check
    title: {ru: "Нуль канала Y ДУС после подстройки", en: "Zero of the rate sensor (ДУС) channel Y after trimming"}
    value: $dusy_after.zero_v
    nominal: 0
    tolerance: $zero_tolerance_v
    source: provisional
    standard_uncertainty: $dusy_after.zero_u_v
    unit: V
    name: dusy_zero
  - id: dusy_scale_check
    kind: check
    title: {ru: "Масштаб канала Y ДУС после подстройки", en: "Scale of the rate sensor (ДУС) channel Y after trimming"}
    value: $dusy_after.scale_dph_per_v
    nominal: $dus_scale_dph_per_v
    tolerance: $dusy_target.scale_tolerance_dph_per_v
    source: provisional
    standard_uncertainty: $dusy_after.scale_u_dph_per_v
    unit: (°/h)/V
    name: dusy_scale
  - id: sa1_safe
    kind: set
    title: {ru: "SA1 в положение «a» по окончании", en: "SA1 back to «a» at the end"}
    instrument: sa1
    action: position
    value: a
