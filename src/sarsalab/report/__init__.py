"""Reporting: the figures (and, elsewhere, tables) a reader compares with Rummery (1995).

:mod:`sarsalab.report.plots` builds matplotlib figures without pyplot; save them with
:func:`sarsalab.io.save_figure`.
"""
