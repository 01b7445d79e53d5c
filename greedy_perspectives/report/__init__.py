"""The reproduction report: ``REPORT.md``, LaTeX tables and figures from a results folder.

:func:`write_report` reads the run files a sweep wrote under ``<out>/runs`` (see
:func:`greedy_perspectives.experiments.reproduce_tasks` for the experiment groups) and writes

- ``<out>/REPORT.md``: how it was produced, Table I (scenarios), Table II in the paper's layout in
  ``authors-code`` mode (the authors' code, quirks included: what matching the published numbers
  looks like) and in ``paper`` mode (the paper's method: our headline), the paper's claims as a
  checklist, the systematic differences from the published numbers with each isolated effect
  measured, timing and scaling, and the figures;
- ``<out>/tables/*.tex``: the same tables as LaTeX ``tabular`` environments;
- ``<out>/README-block.md``: README.md's results block (:mod:`.readme`; ``greedy-perspectives report
  readme`` puts it into README.md);
- ``<out>/figures/*.png`` and ``*.gif`` (unless ``figures=False``).

Every number is computed from the run files (and the scenario files), except the published ones,
which come from :mod:`greedy_perspectives.paper`. Given identical run files the tables are
identical: the date, machine and wall time appear in the header only. Missing runs (a partial
sweep) leave their cells as "not run".

The data flow, one module each: :mod:`.data` (the run files, indexed) -> :mod:`.tables` (Table
I, Table II and the other tables, as Markdown and LaTeX) and :mod:`.claims` (the checklist, one
check per claim) -> :mod:`.prose` (computed paragraphs) -> :mod:`.compose` (REPORT.md,
:func:`write_report`). :mod:`.rerender` is the only part that builds an oracle or renders (the
Split views, the own-camera re-scoring, the figures' first-person views); :mod:`.plots` picks
the figures and feeds :mod:`greedy_perspectives.figures`.
"""

from __future__ import annotations

from .claims import (
                     BARELY_PCT,
                     CHECKS,
                     FAILS,
                     GAIN_TOL_PP,
                     HOLDS,
                     LINEAR_R2,
                     NOTRUN_MARK,
                     SIMILAR_PCT,
                     SLOWS_FACTOR,
                     VIEW_FRACTION,
                     Claim,
                     Evidence,
                     claims,
                     claims_table,
)
from .compose import HEADER_END, SECTIONS, compose, write_report
from .data import (
                     MODE_TITLES,
                     MODES,
                     NOT_RUN,
                     ReportData,
                     first_start,
                     load_report_data,
                     load_scenarios,
                     plan_inputs,
                     scaling_label,
                     scaling_rows,
)
from .plots import make_figures
from .prose import deviation_text, scaling_note
from .readme import BLOCK_FILE, ReadmeError, readme_block, update_readme
from .rerender import Rerenderer, rescore_own_cameras, split_views, view_fractions
from .tables import (
                     FORMATION_TOL,
                     MISS,
                     OK,
                     Cell,
                     Table,
                     coverage_table,
                     deviations_table,
                     formation_quirks_table,
                     formation_table,
                     scaling_table,
                     table_i,
                     table_ii,
                     table_ii_cells,
                     timing_table,
)

#: Old private name (tests imported it before the report became a package).
_scaling_rows = scaling_rows

__all__ = ["write_report", "Table", "ReportData", "table_ii", "claims", "HEADER_END", "NOT_RUN",
           "SIMILAR_PCT", "BARELY_PCT", "GAIN_TOL_PP", "FORMATION_TOL", "LINEAR_R2", "SLOWS_FACTOR",
           "VIEW_FRACTION", "MODES",
           # added with the package layout
           "MODE_TITLES", "Cell", "Claim", "Evidence", "CHECKS", "HOLDS", "FAILS", "NOTRUN_MARK", "OK", "MISS",
           "SECTIONS", "compose", "table_i", "table_ii_cells", "claims_table", "coverage_table", "deviations_table",
           "formation_quirks_table", "formation_table", "scaling_table", "timing_table", "load_report_data",
           "load_scenarios", "scaling_rows", "scaling_label", "first_start", "plan_inputs", "deviation_text",
           "scaling_note", "make_figures", "Rerenderer", "split_views", "view_fractions", "rescore_own_cameras",
           "BLOCK_FILE", "ReadmeError", "readme_block", "update_readme"]
