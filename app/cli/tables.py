"""Tables on the terminal: each column as wide as its widest cell, two spaces between columns, so
long names never run into the next column."""

from __future__ import annotations

from collections.abc import Sequence


def table_lines(header: Sequence[str], rows: Sequence[Sequence[str]], right: Sequence[int] = ()) -> list[str]:
    """The lines of a table; the columns numbered in ``right`` are aligned right (numbers)."""
    widths = [max([len(cell)] + [len(row[i]) for row in rows]) for i, cell in enumerate(header)]

    def line(cells: Sequence[str]) -> str:
        padded = [cell.rjust(w) if i in right else cell.ljust(w) for i, (cell, w) in enumerate(zip(cells, widths))]
        return "  ".join(padded).rstrip()

    return [line(header)] + [line(row) for row in rows]


def print_table(header: Sequence[str], rows: Sequence[Sequence[str]], right: Sequence[int] = ()) -> None:
    for text in table_lines(header, rows, right):
        print(text)
