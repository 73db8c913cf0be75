schema: npo-procedure/1
id: console_test
version: "1.0"
title: {ru: "Проверка пульта", en: "Console test"}
description: {ru: "Шаги без приборов для тестов пульта.", en: "Steps without instruments, for the console's tests."}
instruments: []
parameters:
  limit: {value: 5.0, unit: V, title: {ru: "Верхний предел", en: "Upper limit"}}
  points: {value: [1, 2], title: {ru: "Точки", en: "Points"}}
steps:
  - id: mount
    kind: instruction
    text: {ru: "Установите прибор", en: "Mount the device"}
  - id: points
    kind: loop
    title: {ru: "Точки", en: "Points"}
    matrix: {point: $points}
    steps:
      - id: u
        kind: entry
        name: u
        prompt: {ru: "Напряжение в точке {point}", en: "Voltage at point {point}"}
        unit: V
        type: number
        low: -10
        high: 10
      - id: angle
        kind: entry
        name: angle
        prompt: {ru: "Угол в точке {point}", en: "Angle at point {point}"}
        unit: deg
        type: angle
        low: 0
        high: 360
      - id: check_u
        kind: check
        value: $u
        low: 0
        high: $limit
        source: provisional
        unit: V
