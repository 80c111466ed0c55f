"""``isostat reproduce``: the paper's figures, the claims they test and the report.

==================  ============================================================
``runner``          runs the figures, writes ``report.md``/``.html``/``.json``
                    (formerly ``isostat.reproduce``)
``claims``          claims as data and the verdict rules (formerly ``isostat.claims``)
``data``            a figure's ``data.npz``/``data.json`` (formerly
                    ``isostat.figure_data``)
``_style``          the shared matplotlib set-up of the plot stages
==================  ============================================================

and one module per figure (``ladder``, ``model``, ``susceptibility``,
``divergence``, ``distributions``, ``overconstraints``, ``response``,
``pantographs``, ``rigidity_backbone``, ``stiffness``, ``instability``, ``crossover``;
the registry is :func:`isostat.figures.runner.figure_modules`), each a
*compute* stage (ensemble tasks of the library subpackages, run by
:func:`isostat.ensemble.run_ensemble`, then
:func:`isostat.figures.data.save_data`) and a *plot* stage that only reads the
saved data.  Figures may import every library subpackage and :mod:`isostat.plot`,
but no ``_``-prefixed name of another subpackage, and never the runner
(``docs/architecture.md``).  Names are loaded on first use.
"""

import lazy_loader as _lazy

#: Public names, by the module that defines them.
_API = {
    "claims": ["Verdict", "Kind", "Measured", "Judgement", "Claim", "Sentence", "FigureReport",
               "within", "at_least", "at_most", "fraction_holds", "ordered", "all_of",
               "fits_line", "not_comparable", "says", "contradictions", "fmt_pm", "fmt_count"],
    "data": ["save_data", "load_data"],
    "runner": ["list_figures", "run_reproduce", "estimated_resources", "figure_modules", "write_report", "check_report",
               "ReportContradiction", "paper_figure", "verdict_counts"],
}

#: The names ``isostat.<name>`` offers at the top level.
__entry_points__ = ("run_reproduce",)

__getattr__, __dir__, __all__ = _lazy.attach(__name__, submodules=set(_API), submod_attrs=_API)
