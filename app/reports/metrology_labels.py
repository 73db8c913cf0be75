"""The protocol's words for the metrology of issue 12 — the reference chain, the calibration chain,
the complete budgets and the decision rules — in Russian and English, merged into `app.reports.labels`
(which checks that both languages have the same keys)."""

from __future__ import annotations

LABELS: dict[str, dict[str, str]] = {
    "ru": {
        "sighting": (
            "отсчёт по зеркалу платформы A = {reading}°, угол платформы при визировании ε = {platform}°, "
            "смещение зеркала δ_m = {offset}°: Ψ = A − ε − δ_m"
        ),
    },
    "en": {
        "sighting": (
            "mirror on the platform read at A = {reading}°, platform angle at the sighting ε = {platform}°, "
            "mirror offset δ_m = {offset}°: Ψ = A − ε − δ_m"
        ),
    },
}

TERMS: dict[str, dict[str, dict[str, str]]] = {}
