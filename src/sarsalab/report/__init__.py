"""Reporting: the figures and tables a reader compares with Rummery (1995), one module per
chapter (chapter2, chapter4, chapter5), with :mod:`sarsalab.report.robot_runs` holding what
the two robot chapters share.

:mod:`sarsalab.report.plots` builds matplotlib figures without pyplot; save them with
:func:`sarsalab.io.save_figure`.
"""
