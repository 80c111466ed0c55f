"""``isostat reproduce``: the paper's figures, the claims they test and the report.

One module per figure, each a *compute* stage (ensemble tasks, then
:func:`data.save_data`) and a *plot* stage that only reads the saved data;
:mod:`.claims` holds claims as data and the verdict rules, :mod:`.runner`
runs the figures and writes ``report.md``/``report.html``.  Names are loaded
on first use.
"""

import lazy_loader as _lazy

#: Public names, by the module that defines them.
_API = {
    "claims": ["Verdict", "Measured", "Judgement", "Claim", "Sentence", "FigureReport", "within",
               "at_least", "at_most", "fraction_holds", "ordered", "not_comparable", "says",
               "contradictions", "fmt_pm"],
    "data": ["save_data", "load_data"],
    "runner": ["list_figures", "run_reproduce", "figure_modules", "write_report", "check_report",
               "ReportContradiction"],
}

#: The names ``isostat.<name>`` offers at the top level.
__entry_points__ = ("run_reproduce",)

__getattr__, __dir__, __all__ = _lazy.attach(__name__, submodules=set(_API), submod_attrs=_API)
