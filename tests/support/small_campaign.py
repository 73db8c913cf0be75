"""The shipped campaign made small (one turn, two stage-2 conditions at one head setting, two stage-3
positions) for the tests that kill, stop and resume it: the shipped stages copied beside it, so a
test's folder holds the whole of what it runs."""

from __future__ import annotations

import shutil
from pathlib import Path

from app.procedures.shipped import procedure_path

STAGES = ("stage1_calibration", "stage2_eps_n", "stage3_kpa5")

CAMPAIGN = """\
schema: npo-procedure/1
id: campaign
version: "1.0"
title: {ru: "Кампания", en: "Campaign"}
instruments: []
parameters:
  turns: {value: 1}
  repeats: {value: 1}
  speeds_dps: {value: [6.0]}
  delays_s: {value: [0.0, 0.5]}
  noise_levels_v: {value: [0.002]}
  azimuths_deg: {value: [0]}
  psi_values: {value: [0, 180]}
  theta_values: {value: [15]}
  phi_values: {value: [-15]}
steps:
  - id: stage1
    kind: procedure
    file: stage1_calibration.yaml
  - id: stage2
    kind: procedure
    file: stage2_eps_n.yaml
    parameters: {turns: $turns, repeats: $repeats, speeds_dps: $speeds_dps, delays_s: $delays_s, noise_levels_v: $noise_levels_v, azimuths_deg: $azimuths_deg}
  - id: stage3
    kind: procedure
    file: stage3_kpa5.yaml
    parameters: {turns: $turns, psi_values: $psi_values, theta_values: $theta_values, phi_values: $phi_values}
"""


def campaign_files(folder: Path) -> Path:
    """The small campaign and the shipped stages it includes, written into ``folder``; its path."""
    for name in STAGES:
        shutil.copy(procedure_path(name), folder / f"{name}.yaml")
    (folder / "campaign.yaml").write_text(CAMPAIGN, encoding="utf-8")
    return folder / "campaign.yaml"
