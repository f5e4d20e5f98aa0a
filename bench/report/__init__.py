"""Figures and statistics from run folders and tidy tables.

Three layers, as rliable has them:

* :mod:`bench.report.metrics`: pure metrics on arrays (IQM, optimality gap,
  probability of improvement, Wilson intervals, normalisation).
* :mod:`bench.report.stats` (with :mod:`bench.report.bootstrap`,
  :mod:`bench.report.curves`, :mod:`bench.report.summaries`): interval estimates
  from rliable's stratified bootstrap with a fixed seed; results are tidy DataFrames.
* :mod:`bench.report.plots`: functions that take tidy DataFrames (and an
  optional Axes) and return a matplotlib Figure.  They never save or show.

:mod:`bench.report.data` loads run folders and episodes tables (listing broken
runs instead of failing), :mod:`bench.report.build` wires everything into a
report (its prose in :mod:`bench.report.layout`), :mod:`bench.report.render` writes it as
Markdown + HTML (with :mod:`bench.report.videos`' clips); only it (and the ``bench report``
command) writes files.

Nothing heavy is imported here, so ``import bench.report`` stays cheap.
"""
