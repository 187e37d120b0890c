"""A report's numbers as the HTML page's tables: :class:`Table` and the two ways its cells
print a number (:func:`num`, :func:`pm`).

Each report module gives its own summaries' tables (its ``html_tables(summ)``, the family's
part of the interface :mod:`sarsalab.chapters` declares); :mod:`sarsalab.report.html` lays
them out.  This module imports nothing of the package.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Table", "num", "pm"]


@dataclass
class Table:
    """An HTML table: ``head`` the column names, ``rows`` of cells (a string, or
    ``(text, css class)``), ``note`` a line under it."""

    caption: str
    head: list[str]
    rows: list[list]
    note: str = ""


def num(v, fmt: str = ".3g") -> str:
    """``v`` with ``fmt``, or an en dash for None (and NaN)."""
    if v is None or (isinstance(v, float) and v != v):
        return "–"
    if isinstance(v, bool):
        return "yes" if v else "no"
    return format(v, fmt)


def pm(ms, fmt: str, spread: str = "sd") -> str:
    """``mean ± sd`` of a ``{"mean", "sd"}`` (or ``se``) dict; the mean alone without one."""
    if not isinstance(ms, dict):
        return num(ms, fmt)
    m, s = ms.get("mean"), ms.get(spread)
    if m is None:
        return "–"
    return num(m, fmt) if s is None else f"{num(m, fmt)} ± {num(s, fmt)}"
