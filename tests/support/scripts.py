"""Which words of a text are in the other language's script: the rule every test of the texts applies.

A Russian text may hold Latin letters only as designations (axis letters, SA1, ISO/IEC, PDF, a command);
an English one Cyrillic only as the Russian designation in parentheses after the English name: a rate
sensor (ДУС).
"""

from __future__ import annotations

import re

LATIN_WORD = re.compile(r"[A-Za-z][A-Za-z0-9_]*")
CYRILLIC_WORD = re.compile(r"[0-9]*[А-Яа-яЁё][А-Яа-яЁё0-9_XY]*")
UNITS_IN_LATIN = set("Vshm")
"""Single letters that are English unit symbols (В, с, ч, м in Russian): refused in a Russian text."""
LATIN_IN_RUSSIAN = {
    # designations and symbols that are Latin in Russian too
    "OX", "OY", "OZ", "XZ", "YZ", "SA1", "K_a", "g0", "sin", "cos", "tg", "Guide",
    # standards, formats and the commands a text names
    "ISO", "IEC", "ILAC", "G8", "GUM", "JCGM", "WGS", "PDF", "HTML", "PAdES", "CMS", "SHA", "p7s", "YAML", "CSV", "A", "B",
    "npo", "report", "verify", "users", "add", "serve", "sync", "Enter", "Ctrl", "C", "HP", "rev", "TLS",
    # the protocol numbers, Latin in both languages (NPO-2026-0001)
    "NPO",
    # an instrument's registers, checks and encodings, and a procedure's keys, that a driver's or the engine's error names
    "XY", "CRC", "ASCII", "STATUS", "sampling", "clock", "VISA",
}  # fmt: skip
DESIGNATIONS = {"ДУС", "ЦВX", "ЦВY", "1Г17", "НПО", "ПТНА", "УПДУС", "ПТНД"} | {
    f"{name}_{axis}" for name in ("ПТНА", "УПДУС", "ПТНД") for axis in "XY"
}


def foreign(text: str, lang: str) -> list[str]:
    """The words of ``text`` in the other language's script (markup, ``{values}``, the paths of
    files, `docs/protocols.md`, and symbols with subscripts, δ_m, left out)."""
    text = re.sub(r"<[^>]+>", " ", text)
    text = re.sub(r"[\w./-]+\.(?:md|yaml|sqlite|pdf|html|svg|csv|json)\b", " ", text)
    text = re.sub(r"[α-ωΑ-Ω]_[A-Za-z0-9]+", " ", text)  # a symbol with its subscript: δ_m
    text = re.sub(r"(?<!\w)--[a-z][a-z-]*", " ", text)  # a command's option: --certfile
    if lang == "ru":
        return [
            word
            for word in LATIN_WORD.findall(text)
            if word not in LATIN_IN_RUSSIAN and not (len(word) == 1 and word not in UNITS_IN_LATIN)
        ]
    outside = re.sub(r"\([^()]*\)", " ", text)
    inside = " ".join(re.findall(r"\(([^()]*)\)", text))
    return CYRILLIC_WORD.findall(outside) + [w for w in CYRILLIC_WORD.findall(inside) if w not in DESIGNATIONS]


SHOWN_TEXT = """() => {
  const page = document.querySelector('main').cloneNode(true);
  page.querySelectorAll('.mono, .id, script, style, input, svg').forEach(node => node.remove());
  const walker = document.createTreeWalker(page, NodeFilter.SHOW_TEXT);
  const words = [];
  while (walker.nextNode()) words.push(walker.currentNode.nodeValue);
  return words.join(' ');
}"""
"""A console page's text for `foreign`, folded parts too, each text node apart: identifiers (step paths,
station names, procedure ids, serial numbers, in monospace or marked ``id``) are codes, not words."""
