schema: npo-procedure/1
id: campaign
version: "1.0.1"
title:
  ru: "Испытания макета НПО: калибровка, серии εN, углы на стенде КПА-5"
  en: "Tests of the engineering model of the ground orientation device (НПО): calibration, εN series, angles on the KPA-5 stand"
description:
  ru: >-
    Три этапа методики для одного прибора, каждый своим прогоном. Этап 2 повторяет каждое условие опыта
    при четырёх установках делительной головки, а не дважды при одной.
  en: >-
    The method's three stages for one device, each as a run of its own. Stage 2 repeats each test
    condition at the dividing head's four settings rather than twice at one.
instruments: []
parameters:
  turns: {value: 2, unit: turn, title: {ru: "Оборотов в каждую сторону", en: "Turns each way"}}
  azimuths_deg:
    value: [0, 90, 180, 270]
    unit: deg
    title: {ru: "Установки делительной головки на этапе 2", en: "Settings of the dividing head in stage 2"}
steps:
  - id: stage1
    kind: procedure
    title: {ru: "Этап 1. Калибровка акселерометров и ДУС", en: "Stage 1. Calibration of the accelerometers and the rate sensor (ДУС)"}
    file: stage1_calibration.yaml
  - id: stage2
    kind: procedure
    title: {ru: "Этап 2. Серии вращений и угол εN", en: "Stage 2. Rotation series and the angle εN"}
    file: stage2_eps_n.yaml
    parameters: {turns: $turns, azimuths_deg: $azimuths_deg, repeats: 1}
  - id: stage3
    kind: procedure
    title: {ru: "Этап 3. Углы Эйлера–Крылова на стенде КПА-5", en: "Stage 3. Euler–Krylov angles on the KPA-5 stand"}
    file: stage3_kpa5.yaml
    parameters: {turns: $turns}
