"""The JSON contract of the command line: one schema per ``isostat <command> --json``.

Every JSON document the CLI prints is an object in one **envelope**:

==================  =============================================================
``schema_version``  ``"MAJOR.MINOR"`` of this contract (:data:`SCHEMA_VERSION`);
                    the major number changes when a field is removed or changes
                    meaning, the minor one when fields are added.
``command``         the sub-command that printed it.
(fields)            the command's own fields, listed below.
``warnings``        list of ``{"code", "message"}`` (plus ``"point"`` in a
                    sweep): everything that makes the result less than it
                    seems (also printed on stderr).  Codes: :data:`WARNING_CODES`.
``null_reasons``    ``{JSON pointer: reason}`` for **every** ``null`` in the
                    document (NaN and infinities are written as ``null``).
==================  =============================================================

A sweep (comma lists, :mod:`isostat.cli._sweep`) prints one document of schema
``sweep``: the envelope around ``{"sweep": {"axes", "points"}, "points":
[record, ...]}``, each record in its command's schema.

The schemas are JSON Schema (draft 2020-12) documents restricted to the
keywords the small validator :func:`validate` implements (``type``,
``properties``, ``required``, ``items``, ``enum``, ``minimum``, ``maximum``,
``additionalProperties`` as a schema); ``description`` and ``deprecated`` are
annotations.  Fields marked deprecated are aliases kept for one release.
:func:`markdown` renders ``docs/cli-json.md`` from this module (a test keeps
the two equal).  Standard library only: importing it costs nothing.
"""

from __future__ import annotations

__all__ = ["SCHEMA_VERSION", "SCHEMAS", "WARNING_CODES", "DEPRECATED", "schema_for", "validate",
           "unexplained_nulls", "markdown"]

#: Version of the JSON contract (``isostat.cli._common.SCHEMA_VERSION`` repeats it; a test
#: keeps the two equal).
SCHEMA_VERSION = "1.2"

#: Warning codes and when they are raised.
WARNING_CODES = {
    "cone_wraps": "distribution: the influence cone at a requested height h spans h + 1 > W "
                  "sites, so it wraps the periodic width (not the paper's measurement).",
    "too_few_samples": "fewer samples than the asked statistic needs (a standard error needs "
                       "2; susceptibility's 95% bootstrap interval about 10; distribution's "
                       "cutoff errors 5).",
    "fit_window_not_reached": "a fit window (distribution's power law, ladder's decay length) "
                              "holds too few data points, or extends beyond the data.",
    "range_exceeded": "distribution: at a requested height the nonzero |dy| of one "
                      "realisation span more decades (about 300) than float64 row scaling "
                      "holds; the smallest values are flushed to zero, so the weight at dy = 0 "
                      "and the low part of P_h are not exact there.",
    "not_converged": "packing: force balance was not reached within the step budget.",
    "not_saturated": "crossover: an O_v's largest height is below 2 saturation lengths, so its "
                     "plateau and l are extrapolated (raise --max-height).",
    "untrusted_solves": "crossover: samples whose accurate solve failed its trust check "
                        "(refinement not converging); they are kept in the averages.",
    "long_run": "the run's estimate before any work (memory, time) says it takes more than a "
                "minute; runs estimated past the hour, or past the available memory, are "
                "refused unless --force-size.",
}

#: Deprecated field -> (command, successor, note).  Kept for one release.
DEPRECATED = {
    "log10_Dy_sem": ("susceptibility", "log10_Dy_mean_err",
                     "it is log10 of the standard error Dy_sem, not an uncertainty in decades; "
                     "use Dy_sem for the standard error and log10_Dy_mean_err (decades) or "
                     "log10_Dy_mean_ci95 for the uncertainty of log10_Dy_mean"),
    "D_stderr": ("ladder", "D_sem", "renamed for the package-wide _sem suffix"),
}


def _t(kind, description: str = "", **extra) -> dict:
    """A field schema; ``kind`` is a JSON type or a list; 'number' admits null (a NaN)."""
    kinds = [kind] if isinstance(kind, str) else list(kind)
    if "number" in kinds and "null" not in kinds:
        kinds.append("null")
    out = {"type": kinds[0] if len(kinds) == 1 else kinds}
    if description:
        out["description"] = description
    out.update(extra)
    return out


def _deprecated(name: str, kind) -> dict:
    command, successor, note = DEPRECATED[name]
    return _t(kind, f"DEPRECATED alias (removed after the next release): use {successor}; {note}.",
              deprecated=True)


NUM, INT, STR, BOOL = "number", "integer", "string", "boolean"
PAIR = {"type": "array", "items": {"type": ["number", "null"]}, "minItems": 2, "maxItems": 2}

_WARNING = {"type": "object", "required": ["code", "message"],
            "properties": {"code": _t(STR, "stable identifier (see the warning codes)"),
                           "message": _t(STR, "human-readable explanation"),
                           "point": _t(STR, "sweep point, e.g. 'ov=0.01,height=24'")}}

ENVELOPE = {
    "schema_version": _t(STR, "MAJOR.MINOR of the JSON contract"),
    "command": _t(STR, "the sub-command that printed the document"),
    "warnings": {"type": "array", "items": _WARNING,
                 "description": "warnings that matter (also on stderr)"},
    "null_reasons": {"type": "object", "additionalProperties": {"type": "string"},
                     "description": "JSON pointer -> why that field is null"},
}

_ENSEMBLE = {
    "executor": _t(STR, "where the samples ran: auto, serial, processes, dask"),
    "computed_blocks": _t(INT, "sample blocks computed in this invocation"),
    "resumed_blocks": _t(INT, "sample blocks read back from --resume"),
}


def _command(fields: dict, required: list[str], description: str) -> dict:
    props = {**ENVELOPE, **fields}
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", "type": "object",
            "description": description, "properties": props,
            "required": list(ENVELOPE) + required}


SUSCEPTIBILITY = _command({
    "width": _t(INT, "sites per row W"), "height": _t(INT, "rows H (boundary rows included)"),
    "ov": _t(NUM, "density of overconstraints O_v"), "p_sym": _t(NUM, "probability of S"),
    "samples": _t(INT, "disorder realisations"), "seed": _t(INT, "master seed"),
    "Dy_mean": _t(NUM, "<D_y> (null when beyond float64: use log10_Dy_mean)"),
    "Dy_median": _t(NUM, "median of D_y"),
    "log10_Dy_mean": _t(NUM, "log10 <D_y>"),
    "Dy_sem": _t(NUM, "standard error of the mean <D_y> (same units as D_y)"),
    "log10_Dy_mean_err": _t(NUM, "uncertainty of log10_Dy_mean in decades: "
                                 "Dy_sem / (<D_y> ln 10)"),
    "log10_Dy_sem": _deprecated("log10_Dy_sem", NUM),
    "log10_Dy_median": _t(NUM, "log10 of the median D_y"),
    "mean_log10_Dy": _t(NUM, "<log10 D_y> over samples with D_y > 0 (typical value)"),
    "std_log10_Dy": _t(NUM, "standard deviation of log10 D_y over those samples"),
    "D_mean": _t(NUM, "<D>, D = sum |delta|^2"), "log10_D_mean": _t(NUM, "log10 <D>"),
    "zero_fraction": _t(NUM, "fraction of samples with D_y = 0", minimum=0, maximum=1),
    "log10_Dy_mean_ci95": dict(PAIR, description="95% percentile-bootstrap interval of "
                                                 "log10 <D_y> (decades)"),
    "solver": _t(STR, "solver(s) used, comma-separated"),
    "max_residual": _t(NUM, "largest relative residual of the solves"),
    "untrusted_samples": _t(INT, "samples that failed the solver's trust checks"),
    **_ENSEMBLE, "seconds": _t(NUM, "wall time of this invocation (s)"),
}, ["width", "height", "ov", "p_sym", "samples", "seed", "Dy_mean", "log10_Dy_mean", "Dy_sem",
    "log10_Dy_mean_err", "log10_Dy_mean_ci95", "D_mean", "zero_fraction", "solver",
    "untrusted_samples", "seconds"],
    "Disorder-averaged susceptibility D_y = sum dy^2 of the boundary shift (model §5).")

_NUMS = {"type": "array", "items": {"type": ["number", "null"]}}
_INTS = {"type": "array", "items": {"type": "integer"}}
_CROSSOVER_POINT = {
    "type": "object",
    "required": ["ov", "saturation_length", "saturation_length_err", "log10_Dy_plateau",
                 "samples"],
    "properties": {
        "ov": _t(NUM, "density of overconstraints O_v"),
        "heights": dict(_INTS, description="heights H of the D_y(H) curve (rows in all)"),
        "widths": dict(_INTS, description="width W of the networks at each height"),
        "samples": _t(INT, "realisations per height"),
        "log10_Dy_typical": dict(_NUMS, description="<log10 D_y> over realisations with "
                                                    "D_y > 0, per height (the typical curve)"),
        "log10_Dy_typical_err": dict(_NUMS, description="its bootstrap error (decades)"),
        "log10_Dy_mean": dict(_NUMS, description="log10 <D_y> over all realisations, per "
                                                 "height (the mean curve)"),
        "log10_Dy_mean_err": dict(_NUMS, description="its bootstrap error (decades)"),
        "zero_fraction": dict(_NUMS, description="share of realisations with D_y = 0, per "
                                                 "height"),
        "saturation_length": _t(NUM, "l (free rows): fit of the typical curve to "
                                     "P (1 - exp(-(H-2)/l))"),
        "saturation_length_err": _t(NUM, "its bootstrap error (free rows)"),
        "log10_Dy_plateau": _t(NUM, "P = log10 D_max of that fit (typical)"),
        "log10_Dy_plateau_err": _t(NUM, "its bootstrap error (decades)"),
        "saturation_length_mean": _t(NUM, "l of the same fit to the mean curve"),
        "saturation_length_mean_err": _t(NUM, "its bootstrap error"),
        "log10_Dy_plateau_mean": _t(NUM, "P of the mean curve's fit"),
        "saturation_length_half": _t(NUM, "second definition: free rows where the typical "
                                          "curve first reaches half its top value "
                                          "(= l ln 2 for the fit's form)"),
        "saturation_length_half_err": _t(NUM, "its bootstrap error"),
        "saturated": _t(BOOL, "the largest height is at least 2 l (free rows)"),
        "untrusted_samples": _t(INT, "samples whose accurate solve failed its trust check"),
        "max_float64_error": _t(NUM, "largest relative error of a plain float64 solve of "
                                     "the exact matrix (first refinement correction)"),
    }}

CROSSOVER = _command({
    "samples": _t(INT, "realisations per (O_v, H) point"), "seed": _t(INT, "master seed"),
    "max_height": _t(INT, "largest H (rows in all)"),
    "heights": dict(_INTS, description="heights of every curve"),
    "points": {"type": "array", "items": _CROSSOVER_POINT, "description": "one per O_v"},
    "nu": _t(NUM, "exponent of l ~ O_v^-nu (weighted fit of ln l on ln O_v)"),
    "nu_err": _t(NUM, "bootstrap error of nu"),
    "nu_half": _t(NUM, "nu from the second definition of l"),
    "nu_half_err": _t(NUM, "its bootstrap error"),
    "nu_mean": _t(NUM, "nu from the mean curve's l"),
    "nu_mean_err": _t(NUM, "its bootstrap error"),
    "nu_fit_range": dict(PAIR, description="smallest and largest nu over fits that drop the "
                                           "smallest or largest O_v (fit-range systematic)"),
    "plateau_exponent": _t(NUM, "mu of log10 D_max ~ O_v^-mu (typical plateau)"),
    "plateau_exponent_err": _t(NUM, "its bootstrap error"),
    "collapse_rms": _t(NUM, "rms distance of log10 D_y / log10 D_max against (H-2)/l from "
                            "1 - exp(-x), all points"),
    "width_ratio": _t(NUM, "W / H of every network"),
    "ladder_nu_typical": _t(NUM, "the exact ladder's typical decay exponent (0.67)"),
    "ladder_nu_mean": _t(NUM, "the exact ladder's mean decay exponent (0.86)"),
    "mean_field_nu": _t(NUM, "mean field (1/2)"),
    "untrusted_samples": _t(INT, "samples, all points, whose accurate solve was not trusted"),
    "max_float64_error": _t(NUM, "largest plain-float64 error over all samples"),
    "bytes_per_worker": _t(NUM, "estimated peak memory of one worker (largest sample), "
                                "bytes"),
    "workers": _t(INT, "local workers the memory check assumed"),
    **_ENSEMBLE, "seconds": _t(NUM, "wall time of the ensembles (s)"),
}, ["samples", "seed", "max_height", "heights", "points", "nu", "nu_err", "nu_fit_range",
    "collapse_rms", "untrusted_samples", "seconds"],
    "The saturation length l(O_v) of D_y(H) and its exponent nu (issue 27).")

_HEIGHT_ROW = {"type": "object", "required": ["h", "cone_sites", "zero_weight", "zero_weight_err",
                                              "theta", "theta_err", "theta_bootstrap_err",
                                              "fit_window", "log10_cutoff"],
               "properties": {
                   "h": _t(INT, "height above the perturbed site (rows)"),
                   "cone_sites": _t(INT, "cone sites pooled: min(h + 1, W) x samples"),
                   "zero_weight": _t(NUM, "fraction of cone sites with dy = 0"),
                   "theta": _t(NUM, "exponent of P_h(|dy|) ~ |dy|^-theta, dy > 0"),
                   "theta_err": _t(NUM, "standard error of theta"),
                   "theta_negative": _t(NUM, "the same for dy < 0"),
                   "theta_negative_err": _t(NUM, "its standard error"),
                   "theta_reason": _t([STR, "null"], "why theta is null (null when it is not)"),
                   "theta_negative_reason": _t([STR, "null"], "why theta_negative is null"),
                   "fit_window": dict(PAIR, description="log10 |dy| limits of the fit"),
                   "log10_cutoff": _t(NUM, "mean over samples of log10 max |dy| (delta_M(h))"),
                   "log10_cutoff_err": _t(NUM, "its standard error (decades)"),
                   "positive_fraction": _t(NUM, "fraction of moving sites with dy > 0"),
                   "theta_bootstrap_err": _t(NUM, "error of theta bootstrapped over "
                                                  "realisations (the independent unit)"),
                   "theta_window_syst": _t(NUM, "window systematic of theta: largest change "
                                                "over shifted fit windows (fractions 0.24..0.96 "
                                                "of the mean log10 cutoff)"),
                   "zero_weight_err": _t(NUM, "standard error of zero_weight over "
                                              "realisations"),
                   "zero_weight_moving": _t(NUM, "weight at dy = 0 over the realisations whose "
                                                 "row moved"),
                   "rho_local": _t(NUM, "rho from this height and the next one up only "
                                        "(P_h at fixed dy)"),
                   "rho_local_err": _t(NUM, "its bootstrap error over realisations"),
                   "log10_spread": _t(NUM, "largest spread (decades) between the largest and "
                                           "smallest nonzero |dy| of the row in one "
                                           "realisation"),
                   "range_exceeded": _t(BOOL, "log10_spread >= 300: float64 row scaling cannot "
                                              "hold the row exactly (zero weight and the low "
                                              "part of P_h not exact)")}}

DISTRIBUTION = _command({
    "width": _t(INT, "sites per row W"), "height": _t(INT, "rows H"),
    "samples": _t(INT, "disorder realisations"), "seed": _t(INT, "master seed"),
    "p_sym": _t(NUM, "probability of S"),
    "heights": {"type": "array", "items": _HEIGHT_ROW, "description": "one row per height h"},
    "log10_cutoff_growth_per_row": _t(NUM, "slope of log10 delta_M(h) against h (decades/row)"),
    "log10_cutoff_growth_per_row_err": _t(NUM, "its standard error"),
    "log10_cutoff_growth_per_row_reason": _t([STR, "null"], "why the growth rate is null"),
    "rho": _t(NUM, "exponent of P_h(dy) ~ h^-rho at fixed dy: one slope of log10 P_h against "
                   "log10 h fitted over every whole decade of dy inside the theta fit windows "
                   "of at least two heights (one intercept per decade)"),
    "rho_err": _t(NUM, "error of rho bootstrapped over realisations"),
    "rho_window_syst": _t(NUM, "window systematic of rho (the same shifted windows as theta)"),
    "rho_heights": {"type": "array", "items": {"type": "integer"},
                    "description": "heights that enter the rho fit"},
    "rho_prefactor": _t(NUM, "exponent of the amplitude A_h of P_h = A_h dy^-theta_h (each "
                             "height's own theta, dy in units of the shift) on the same decades"),
    "rho_prefactor_err": _t(NUM, "its bootstrap error (theta refitted on every resample)"),
    "theta_inf": _t(NUM, "theta_inf of the fit theta(h) = theta_inf - kappa / log10 delta_M(h) "
                         "(the scaling form of log10|dy| / log10 delta_M) over the heights whose "
                         "mean cutoff reaches 10^30"),
    "theta_inf_err": _t(NUM, "its standard error (each height's bootstrap error and window "
                             "systematic combined)"),
    "theta_inf_kappa": _t(NUM, "kappa of that fit"),
    "theta_inf_chi2_dof": _t(NUM, "chi2/dof of that fit (indicative: the heights share "
                                  "realisations)"),
    "theta_inf_heights": {"type": "array", "items": {"type": "integer"},
                          "description": "heights that enter the theta_inf fit"},
    "seconds": _t(NUM, "wall time (s)"),
}, ["width", "height", "samples", "seed", "p_sym", "heights", "log10_cutoff_growth_per_row",
    "rho", "rho_err", "seconds"], "P_h(dy) over the influence cone at chosen heights (model §5).")

SUSCEPTIBILITY_3D = _command({
    "width": _t(INT, "sites per layer edge W (W x W x H)"),
    "height": _t(INT, "layers H (boundary layers 0-1 included)"),
    "ov": _t(NUM, "density of overconstraints O_v (0: the exact engine)"),
    "p_sym": _t(NUM, "probability of an oblique triple (model §9)"),
    "samples": _t(INT, "disorder realisations"), "seed": _t(INT, "master seed"),
    "dim": _t(INT, "dimension: 3 (the body-centred pile of model §9)", minimum=3, maximum=3),
    "Dz_mean": _t(NUM, "<D_z>, D_z = sum over free sites of dz^2 (null when beyond float64: "
                       "use log10_Dz_mean)"),
    "Dz_median": _t(NUM, "median of D_z"),
    "log10_Dz_mean": _t(NUM, "log10 <D_z>"),
    "Dz_sem": _t(NUM, "standard error of the mean <D_z> (same units as D_z)"),
    "log10_Dz_mean_err": _t(NUM, "uncertainty of log10_Dz_mean in decades: "
                                 "Dz_sem / (<D_z> ln 10)"),
    "log10_Dz_median": _t(NUM, "log10 of the median D_z"),
    "mean_log10_Dz": _t(NUM, "<log10 D_z> over samples with D_z > 0 (typical value)"),
    "std_log10_Dz": _t(NUM, "standard deviation of log10 D_z over those samples"),
    "D_mean": _t(NUM, "<D>, D = sum |delta|^2"), "log10_D_mean": _t(NUM, "log10 <D>"),
    "zero_fraction": _t(NUM, "fraction of samples with D_z = 0", minimum=0, maximum=1),
    "log10_Dz_mean_ci95": dict(PAIR, description="95% percentile-bootstrap interval of "
                                                 "log10 <D_z> (decades)"),
    "log10_Dz_growth_per_layer": _t(NUM, "slope of log10 <sum of dz^2 over one layer> against "
                                         "the layer, along the pile, over growth_layers "
                                         "(decades per layer)"),
    "log10_Dz_growth_per_layer_err": _t(NUM, "its error, bootstrapped over realisations"),
    "growth_layers": dict(_INTS, description="first and last layer of that fit (H/4 .. H-1)"),
    "zero_force_share": _t(NUM, "mean share of support bonds that carry exactly zero force",
                           minimum=0, maximum=1),
    "oblique_fraction": _t(NUM, "mean share of free sites on an oblique triple (p_sym in "
                                "expectation)", minimum=0, maximum=1),
    "solver": _t(STR, "exact (the 3D exact streaming engine, O_v = 0 with --solver auto or "
                      "exact), else the elastic route's solver: rational, direct, pcg, cg, "
                      "dense or auto (isostat.lattice3d.elastic)"),
    "max_residual": _t(NUM, "exact engine: largest relative mismatch of the boundary reaction "
                            "and the total weight; elastic route: largest relative residual of "
                            "the solves"),
    "untrusted_samples": _t(INT, "samples that failed a trust check (0 for the exact engine; "
                                 "elastic: residual, forward error and, at O_v = 0, agreement "
                                 "with the exact engine)"),
    **_ENSEMBLE, "seconds": _t(NUM, "wall time of this invocation (s)"),
}, ["width", "height", "ov", "p_sym", "samples", "seed", "dim", "Dz_mean", "log10_Dz_mean",
    "Dz_sem", "log10_Dz_mean_err", "log10_Dz_mean_ci95", "D_mean", "zero_fraction",
    "log10_Dz_growth_per_layer", "zero_force_share", "solver", "untrusted_samples", "seconds"],
    "isostat susceptibility --dim 3: D_z = sum dz^2 of the boundary shift (0, 0, 1) of site "
    "(W//2, W//2, 1) in the 3D pile (model §9); O_v = 0 by the exact engine, O_v > 0 by the "
    "3D elastic solve.")

_HEIGHT_ROW_3D = {"type": "object", "required": ["h", "cone_sites", "zero_weight", "theta",
                                                 "theta_err", "fit_window", "log10_cutoff"],
                  "properties": {
                      "h": _t(INT, "height above the perturbed site (layers)"),
                      "cone_sites": _t(INT, "cone sites pooled: min(h + 1, W)^2 x samples "
                                            "(the square pyramid of the Q directions)"),
                      "zero_weight": _t(NUM, "fraction of cone sites with dz = 0 exactly"),
                      "theta": _t(NUM, "exponent of P_h(|dz|) ~ |dz|^-theta, dz > 0"),
                      "theta_err": _t(NUM, "standard error of theta"),
                      "theta_negative": _t(NUM, "the same for dz < 0"),
                      "theta_negative_err": _t(NUM, "its standard error"),
                      "theta_reason": _t([STR, "null"], "why theta is null"),
                      "theta_negative_reason": _t([STR, "null"], "why theta_negative is null"),
                      "fit_window": dict(PAIR, description="log10 |dz| limits of the fit"),
                      "log10_cutoff": _t(NUM, "mean over samples of log10 max |dz| of the "
                                              "layer (delta_M(h))"),
                      "log10_cutoff_err": _t(NUM, "its standard error (decades)"),
                      "positive_fraction": _t(NUM, "fraction of moving sites with dz > 0")}}

DISTRIBUTION_3D = _command({
    "width": _t(INT, "sites per layer edge W"), "height": _t(INT, "layers H"),
    "samples": _t(INT, "disorder realisations"), "seed": _t(INT, "master seed"),
    "p_sym": _t(NUM, "probability of an oblique triple"),
    "dim": _t(INT, "dimension: 3", minimum=3, maximum=3),
    "heights": {"type": "array", "items": _HEIGHT_ROW_3D, "description": "one row per height h"},
    "log10_cutoff_growth_per_layer": _t(NUM, "slope of log10 delta_M(h) against h "
                                             "(decades/layer)"),
    "log10_cutoff_growth_per_layer_err": _t(NUM, "its standard error"),
    "log10_cutoff_growth_per_layer_reason": _t([STR, "null"], "why the growth rate is null"),
    "zero_force_share": _t(NUM, "mean share of support bonds that carry exactly zero force",
                           minimum=0, maximum=1),
    "seconds": _t(NUM, "wall time (s)"),
}, ["width", "height", "samples", "seed", "p_sym", "dim", "heights",
    "log10_cutoff_growth_per_layer", "zero_force_share", "seconds"],
    "isostat distribution --dim 3: P_h(dz) over the influence cone of the 3D pile (model §9).")

INSTABILITY_3D = _command({
    "width": _t(INT, "sites per layer edge W"), "height": _t(INT, "layers H in all (boundary "
                                                              "layers 0-1 included)"),
    "ov": _t(NUM, "density of overconstraints (0: the 3D critical overload is isostatic only)",
             minimum=0, maximum=0),
    "samples": _t(INT, "disorder realisations"), "seed": _t(INT, "master seed"),
    "p_sym": _t(NUM, "probability of an oblique triple"),
    "dim": _t(INT, "dimension: 3", minimum=3, maximum=3),
    "load_layer": _t(INT, "layer of the loaded grain (the top layer H - 1)"),
    "load_site": {"type": "array", "items": {"type": "integer"},
                  "description": "(i, j) of the loaded grain: the top-centre (W//2, W//2)"},
    "critical_overload_median": _t(NUM, "median over samples of dW_c / w: the smallest extra "
                                        "weight on the loaded grain that drives a loaded bond "
                                        "below it tensile (configurations fixed)"),
    "critical_overload_log10_median": _t(NUM, "log10 of that median"),
    "critical_overload_log10_mean": _t(NUM, "log10 of the mean of dW_c / w"),
    "critical_overload_mean_log10": _t(NUM, "mean over samples of log10 dW_c / w"),
    "critical_overload_mean_log10_sem": _t(NUM, "its standard error (decades)"),
    "critical_overload_none_fraction": _t(NUM, "share of samples where no loaded bond is "
                                               "driven toward tension", minimum=0, maximum=1),
    "critical_depth_mean": _t(NUM, "mean depth (layers below the loaded grain) of the "
                                   "critical bond"),
    "critical_depth_decay_per_layer": _t(NUM, "decay of <log10 dW_c(depth)> (the minimum over "
                                              "the bonds of each layer) per layer of depth, "
                                              "over critical_depth_window (decades/layer)"),
    "critical_depth_decay_per_layer_err": _t(NUM, "its standard error from the per-sample "
                                                  "slopes"),
    "critical_depth_window": dict(PAIR, description="depths (layers) of the decay fit"),
    "marginal_bonds_mean": _t(NUM, "mean number of zero-force bonds driven toward tension "
                                   "(opened by any dW > 0, not in the minimum)"),
    "executor": _t(STR, "where the samples ran"), "seconds": _t(NUM, "wall time (s)"),
}, ["width", "height", "ov", "samples", "seed", "p_sym", "dim", "load_layer",
    "critical_overload_log10_median", "critical_overload_mean_log10",
    "critical_overload_none_fraction", "critical_depth_decay_per_layer", "seconds"],
    "isostat instability --dim 3: the critical overload of the top-centre grain of the 3D pile "
    "(model §9, O_v = 0), the 2D definition of isostat instability per layer.")

LADDER = _command({
    "length": _t(INT, "cells L"), "ov": _t(NUM, "probability of a diagonal per cell"),
    "samples": _t(INT, "realisations"), "seed": _t(INT, "master seed"),
    "decay_length_mean": _t(NUM, "decay length of <u(x)> (bond lengths)"),
    "decay_length_mean_uncertainty": _t(NUM, "bootstrap standard deviation (bond lengths)"),
    "fit_window_mean": {"type": "array", "items": {"type": "integer"},
                        "description": "x range of the mean's fit (inclusive)"},
    "decay_length_typical": _t(NUM, "decay length of exp<ln |u(x)|> (bond lengths)"),
    "decay_length_typical_uncertainty": _t(NUM, "bootstrap standard deviation"),
    "fit_window_typical": {"type": "array", "items": {"type": "integer"}},
    "D_mean": _t(NUM, "<D>, D = sum |delta|^2"),
    "D_sem": _t(NUM, "standard error of D_mean"),
    "D_stderr": _deprecated("D_stderr", NUM),
    "mean_field_decay_length": _t(NUM, "(kappa^2 O_v)^-1/2, continuum mean field"),
    "mean_field_decay_length_discrete": _t(NUM, "lattice mean field"),
    "gap_decay_length": _t(NUM, "-1 / ln(1 - O_v), rare-gap prediction"),
    "kappa_squared": _t(NUM), "max_residual": _t(NUM), "untrusted_samples": _t(INT),
}, ["length", "ov", "samples", "seed", "decay_length_mean", "decay_length_typical", "D_mean",
    "D_sem", "untrusted_samples"], "1-D ladder toy model: decay lengths (model §6).")

_P_ROW = {"type": "object",
          "required": ["p", "spanning_probability", "spanning_probability_error",
                       "mean_fraction", "mean_fraction_error"],
          "properties": {"p": _t(NUM, "bond occupation probability"),
                         "spanning_probability": _t(NUM, "fraction of lattices spanned"),
                         "spanning_probability_error": _t(NUM, "binomial standard error"),
                         "mean_fraction": _t(NUM, "mean fraction of present bonds in the "
                                                  "spanning cluster"),
                         "mean_fraction_error": _t(NUM, "its standard error")}}

PERCOLATION = _command({
    "size": _t(INT, "lattice size L"), "samples": _t(INT), "seed": _t(INT),
    "boundary": _t(STR), "spanning": _t(STR), "fraction_of": _t(STR),
    "p_c_reference": _t(NUM, "published threshold"),
    "results": {"type": "array", "items": _P_ROW, "description": "one row per p"},
    "seconds": _t(NUM),
}, ["size", "samples", "seed"], "Rigidity percolation of the triangular lattice (`results`: "
    "one row per p in the --p mode).")

PACKING = _command({
    "grains": _t(INT, "disks N"), "stiffness": _t(NUM, "contact stiffness (weight / diameter)"),
    "load_ratio": _t(NUM, "weight / (stiffness x diameter)"),
    "polydispersity": _t(NUM), "width": _t(NUM, "lateral period (diameters)"),
    "seed": _t(INT), "contacts": _t(INT, "force-bearing contacts"),
    "floor_contacts": _t(INT), "maxwell_count": _t(INT, "2 n - 1 of the non-rattlers"),
    "rattlers": _t(INT), "excess_contacts": _t(INT), "excess_coordination": _t(NUM),
    "weak_contacts": _t(INT), "mean_overlap": _t(NUM, "diameters"),
    "max_overlap": _t(NUM, "diameters"), "force_tol": _t(NUM, "units of the mean weight"),
    "max_force_residual": _t(NUM, "units of the mean weight"), "converged": _t(BOOL),
    "steps": _t(INT), "seconds": _t(NUM),
    "reason": _t([STR, "null"], "why the packing is not converged (null when it is)"),
    "engine": _t(STR, "relaxation engine: isostat or lammps", enum=["isostat", "lammps"]),
    "redundant_bonds": _t([INT, "null"], "pebble game (isotropic: exact rank)"),
    "floppy_modes": _t([INT, "null"]),
    "isostatic": _t([BOOL, "null"]), "rigid_clusters": _t([INT, "null"]),
    "rigidity": {"type": ["object", "null"], "description": "pebble-game counts (--rigidity)"},
    "protocol": _t(STR, "isotropic (absent: gravity)", enum=["isotropic"]),
    "contact": _t(STR, "isotropic: contact law", enum=["harmonic", "hertz"]),
    "mixture": _t(STR, "isotropic: diameter mixture", enum=["bidisperse", "polydisperse"]),
    "pressure": _t(NUM, "isotropic: target pressure (units of the contact stiffness)"),
    "internal_pressure": _t(NUM, "isotropic: virial pressure of the final state"),
    "pressure_tol": _t(NUM, "isotropic: relative pressure tolerance"),
    "pressure_residual": _t(NUM, "isotropic: |P - p| / p"),
    "packing_fraction": _t(NUM, "isotropic: area fraction of the disks"),
    "bulk_modulus": _t([NUM, "null"], "isotropic: the packing's bulk modulus B = -A dP/dA "
                                      "(units of the stiffness): full Hessian (stiffness and "
                                      "contact-force terms) with non-affine relaxation, rattlers "
                                      "left out (issue 24; before 0.2.0 this field was the "
                                      "unstressed network's, now bulk_modulus_unstressed)"),
    "shear_modulus": _t([NUM, "null"], "isotropic: the packing's shear modulus G (stress-strain, "
                                       "area-preserving shear), mean of shear_pure and "
                                       "shear_simple (before 0.2.0: the unstressed network's, "
                                       "now shear_modulus_unstressed)"),
    "shear_pure": _t([NUM, "null"], "isotropic: G for pure shear diag(1/2, -1/2)"),
    "shear_simple": _t([NUM, "null"], "isotropic: G for simple shear [[0, 1/2], [1/2, 0]]"),
    "bulk_modulus_fixed_box": _t([NUM, "null"], "isotropic: curvature of the energy per area at "
                                                "the prescribed box along (1 + g) I, over 4: "
                                                "B - P/2"),
    "shear_modulus_fixed_box": _t([NUM, "null"], "isotropic: curvature of the energy per area "
                                                 "at the prescribed box along I + g S (mean of "
                                                 "the two shears): G + P/2"),
    "bulk_modulus_unstressed": _t([NUM, "null"], "isotropic: B of the contact network at rest "
                                                 "(stiffness term only, no contact-force term)"),
    "shear_modulus_unstressed": _t([NUM, "null"], "isotropic: G of the contact network at rest "
                                                  "(stiffness term only)"),
    "moduli_trusted": _t([BOOL, "null"], "isotropic: every elastic solve trusted"),
    "unstable_modes": _t([INT, "null"], "isotropic: negative eigenvalues of the fixed-box "
                                        "Hessian besides the translations (0: a stable "
                                        "packing; -1: not counted)"),
    "recomputed_max_force": _t(NUM, "isotropic: max |F_i| evaluated afresh (units of k)"),
}, ["grains", "stiffness", "seed", "contacts", "maxwell_count", "excess_contacts", "converged"],
    "One disk packing (under gravity, or with --protocol isotropic at a target pressure in a "
    "periodic box) and its isostaticity count (paper §2.1).")

ANALYZE = _command({
    "file": _t(STR), "format": _t(STR), "stiffness": _t(NUM, "weight / diameter, if known"),
    "width": _t(NUM, "lateral period (diameters)"), "overlap_tol": _t(NUM, "mean diameters"),
    "contacts_source": _t(STR, "geometry or forces"), "residual_source": _t(STR),
    "timestep": _t([INT, "null"], "LAMMPS dump timestep"), "force_tol": _t(NUM),
    "converged": _t(BOOL), "grains": _t(INT), "contacts": _t(INT),
    "floor_contacts": _t(INT), "rattlers": _t(INT), "maxwell_count": _t(INT),
    "excess_contacts": _t(INT), "excess_coordination": _t(NUM), "weak_contacts": _t(INT),
    "mean_overlap": _t(NUM), "max_overlap": _t(NUM),
    "redundant_bonds": _t([INT, "null"], "pebble game (isotropic: exact rank, null above its "
                                         "grain limit)"),
    "floppy_modes": _t([INT, "null"]), "isostatic": _t([BOOL, "null"]),
    "rigid_clusters": _t([INT, "null"]),
    "max_force_residual": _t(NUM), "seconds": _t(NUM),
    "protocol": _t(STR, "how the file is read: gravity (a pile on a floor, periodic in x) or "
                        "isotropic (a square box periodic in x and y): --protocol, else the "
                        "file's metadata, else the format's default",
                   enum=["gravity", "isotropic"]),
    "contact": _t(STR, "isotropic: contact law (--contact, else the file's)",
                  enum=["harmonic", "hertz"]),
    "mixture": _t(STR, "isotropic: diameter mixture (the file's, else bidisperse when there "
                       "are two diameters)", enum=["bidisperse", "polydisperse"]),
    "polydispersity": _t(NUM, "isotropic: relative std of the diameters"),
    "internal_pressure": _t(NUM, "isotropic: virial pressure of the state read, evaluated "
                                 "afresh (units of the contact stiffness)"),
    "pressure_tol": _t(NUM, "isotropic: relative pressure tolerance for 'converged'"),
    "pressure_residual": _t(NUM, "isotropic: |P - p| / p"),
    "packing_fraction": _t(NUM, "isotropic: area fraction of the disks"),
    "bulk_modulus": _t([NUM, "null"], "isotropic: B, as isostat packing --protocol isotropic"),
    "shear_modulus": _t([NUM, "null"], "isotropic: G, as isostat packing --protocol isotropic"),
    "moduli_trusted": _t([BOOL, "null"], "isotropic: every elastic solve trusted"),
    "recomputed_max_force": _t(NUM, "isotropic: max |F_i| evaluated afresh (units of k)"),
    "png": _t(STR, "--png: the contact-network picture, written exactly at this path"),
    "plot": _t(STR, "--plot: the forces / force chains / rigid clusters picture, written "
                    "exactly at this path"),
    "vtu": _t(STR, "--save-vtu: the VTK XML UnstructuredGrid of the contact network, written "
                   "exactly at this path"),
    "vtu_seconds": _t(NUM, "--save-vtu: seconds to write it (not in 'seconds')"),
    "stress_xx": _t(NUM, "--stress: Love-Weber contact stress sigma_xx = W_xx / A, tension "
                         "positive (weight / diameter; A = width x height of the top grain)"),
    "stress_xy": _t(NUM, "--stress: sigma_xy (symmetric: central contact forces)"),
    "stress_yy": _t(NUM, "--stress: sigma_yy, tension positive (weight / diameter)"),
    "pressure": _t(NUM, "--stress: -(sigma_xx + sigma_yy) / 2, compressive positive; "
                        "isotropic: the target pressure (--pressure, else the file's; units "
                        "of the contact stiffness)"),
    "fabric_anisotropy": _t(NUM, "--stress: 2 (lambda_1 - lambda_2) of the fabric tensor "
                                 "(1/N_c) sum n n over all contacts, floor included (0 "
                                 "isotropic, 2 all parallel)"),
    "fabric_angle": _t(NUM, "--stress: major direction of the fabric from the x axis, "
                            "degrees in [0, 180) (90 vertical)"),
    "chains": _t(INT, "--chains: force chains (Peters et al. 2005: links within 45 degrees "
                      "of both grains' most compressive principal directions, both grains' "
                      "principal stress above the mean, compressive contacts only; at least "
                      "3 grains)"),
    "chain_length_mean": _t(NUM, "--chains: mean chain length in grains (null without chains)"),
    "chain_length_max": _t(INT, "--chains: longest chain in grains (0 without chains)"),
    "strong_contact_share": _t(NUM, "--chains: share of contacts with f > <f> (mean over "
                                    "compressive contacts)", minimum=0, maximum=1),
    "grains_in_chains": _t(NUM, "--chains: share of grains in a force chain", minimum=0,
                           maximum=1),
    "contact_definition": _t(STR, "which pairs are contacts: overlap, force or file (auto "
                                  "resolved)", enum=["overlap", "force", "file"]),
    "backbone_grains": _t(INT, "--check: non-rattlers after the count and force rules"),
    "backbone_contacts": _t(INT, "--check: contacts with f > 0 between non-rattlers"),
    "count_rattlers": _t(INT, "--check: rattlers of the contact-count rule (iterated)"),
    "force_rattlers": _t(INT, "--check: further grains whose contacts cannot balance their "
                              "load with compressive forces"),
    "unbalanced_grains": _t(INT, "--check: backbone grains whose given forces leave a residual "
                                 "above force_tol"),
    "backbone_maxwell_count": _t(INT, "--check: 2 n - 1 of the backbone"),
    "backbone_excess_contacts": _t(INT, "--check: backbone contacts - its Maxwell count"),
    "backbone_rank": _t(INT, "--check: rank of the backbone's compatibility matrix"),
    "backbone_rank_method": _t(STR, "--check: exact-rank or anchored-pebble-game"),
    "backbone_redundant": _t(INT, "--check: self-stresses of the backbone"),
    "backbone_floppy_modes": _t(INT, "--check: mechanisms of the backbone"),
    "backbone_pebble_redundant": _t(INT, "--check: redundant bonds of the pebble game"),
    "backbone_rigid_clusters": _t(INT, "--check: rigid clusters of the pebble game"),
    "moduli_allowed": _t(BOOL, "--check: the backbone is rigid, so elastic moduli are defined"),
    "moduli_reason": _t(STR, "--check: why moduli_allowed is false ('ok' when true)"),
    "checks": {"type": "array", "description": "--check: one row per physics check (a failed "
                                               "check does not change the exit status)",
               "items": {"type": "object", "properties": {
                   "name": _t(STR, "the check"),
                   "verdict": _t(STR, "yes when value <= threshold, no otherwise, not "
                                      "comparable when the check could not be made (the "
                                      "report's claims vocabulary)",
                                 enum=["yes", "no", "not comparable"]),
                   "value": _t(NUM, "the number checked (null when skipped)"),
                   "threshold": _t(NUM, "pass threshold"),
                   "detail": _t(STR, "what was compared")}}},
    "trace_perturbation": _t(STR, "--remove-contact/--add-load: which perturbation",
                             enum=["remove-contact", "add-load"]),
    "trace_floppy_before": _t(INT, "--remove-contact/--add-load: floppy modes before (exact "
                                   "rank to 1000 grains, else anchored pebble game)"),
    "trace_floppy_after": _t(INT, "--remove-contact/--add-load: floppy modes after"),
    "trace_redundant_before": _t(INT, "--remove-contact/--add-load: redundant contacts before"),
    "trace_redundant_after": _t(INT, "--remove-contact/--add-load: redundant contacts after"),
    "trace_clusters_lost": _t(INT, "--remove-contact: rigid clusters (pebble game on the "
                                   "anchored framework, recomputed) that lose rigidity"),
    "trace_mechanism_grains": _t(INT, "--remove-contact: grains moving in the new mechanism "
                                      "(0 when none appears)"),
    "trace_forces_defined": _t(BOOL, "--remove-contact/--add-load: the new forces are "
                                     "determined (false for a mechanism or an unbalanced "
                                     "sideways load)"),
    "trace_reason": _t(STR, "--remove-contact/--add-load: which solve gave the forces, or why "
                            "they are undefined"),
    "trace_max_delta_force": _t(NUM, "--remove-contact/--add-load: max |delta f| over the "
                                     "contacts (mean weights; null when undefined)"),
    "trace_balance_residual": _t(NUM, "--remove-contact/--add-load: max over grains of "
                                      "|A^T df + dF| / max |dF| (<= 1e-9, checked; null when "
                                      "undefined)"),
    "trace_decay_rate": _t(NUM, "--remove-contact/--add-load: -slope of log max|delta f| per "
                                "unit distance bin vs distance from the perturbation (per "
                                "diameter; null when undefined or < 3 bins)"),
}, ["file", "format", "grains", "contacts", "maxwell_count", "excess_contacts", "converged"],
    "The contact network of a packing read from a file (the same counts as packing).")

NETWORK = _command({
    "width": _t(INT), "height": _t(INT), "ov": _t(NUM), "p_sym": _t(NUM), "seed": _t(INT),
    "bonds": _t(INT), "overconstrained_sites": _t(INT), "S": _t(INT), "L": _t(INT),
    "R": _t(INT), "total_weight": _t(NUM), "boundary_reaction": _t(NUM),
    "max_force": _t(NUM), "Dy": _t(NUM), "D": _t(NUM), "out": _t(STR), "png": _t(STR),
}, ["width", "height", "ov", "seed", "bonds", "total_weight", "boundary_reaction"],
    "One generated contact network.")

RIGIDITY = _command({
    "source": _t(STR), "width": _t(INT), "height": _t(INT), "ov": _t(NUM), "seed": _t(INT),
    "overconstrained_sites": _t(INT), "order": _t(STR, enum=["index", "reverse"]),
    "n_sites": _t(INT), "n_fixed": _t(INT), "n_bonds": _t(INT), "redundant_bonds": _t(INT),
    "floppy_modes": _t(INT), "isostatic": _t(BOOL), "rigid": _t(BOOL),
    "rigid_clusters": _t(INT), "largest_cluster_bonds": _t(INT),
    "boundary_cluster_bonds": _t(INT), "maxwell_excess": _t(INT), "maxwell_verdict": _t(STR),
    "seconds": _t(NUM), "out": _t(STR),
}, ["order", "n_sites", "n_bonds", "redundant_bonds", "floppy_modes", "isostatic", "rigid"],
    "Pebble-game rigidity of a network or GraphML framework.")

INSTABILITY = _command({
    "width": _t(INT), "height": _t(INT), "ov": _t(NUM), "overload": _t(NUM, "units of w"),
    "samples": _t(INT), "seed": _t(INT), "p_sym": _t(NUM), "load_row": _t(INT),
    "critical_overload_median": _t(NUM, "median critical extra weight dW/w"),
    "critical_overload_log10_median": _t(NUM), "critical_overload_log10_mean": _t(NUM),
    "critical_overload_mean_log10": _t(NUM, "<log10 dW_c/w> (typical value)"),
    "critical_overload_mean_log10_sem": _t(NUM, "its standard error (decades)"),
    "critical_overload_none_fraction": _t(NUM, "samples with no finite critical overload"),
    "critical_depth_mean": _t(NUM, "rows"), "exact_samples": _t(INT),
    "marginal_bonds_mean": _t(NUM), "rearranged_sites_mean": _t(NUM),
    "rearranged_sites_sem": _t(NUM), "rearranged_depth_mean": _t(NUM, "rows"),
    "rearranged_depth_sem": _t(NUM), "rearranged_extent_mean": _t(NUM),
    "rearranged_fraction": _t(NUM, "samples where the overload rearranged sites"),
    "converged_samples": _t(INT), "executor": _t(STR), "seconds": _t(NUM),
}, ["width", "height", "ov", "overload", "samples", "seed", "critical_overload_median",
    "rearranged_fraction"], "Critical single-site overload and rearrangement cascades (§4.1).")

INFO = _command({
    "isostat_version": _t(STR), "python": _t(STR), "python_implementation": _t(STR),
    "platform": _t(STR), "numpy": _t([STR, "null"]), "scipy": _t([STR, "null"]),
    "numba": _t(STR),
    "numba_threading_layer": _t(STR, "the active layer, or 'not started (serial kernels)'"),
    "numba_threading_layer_requested": _t(STR, "NUMBA_THREADING_LAYER setting"),
    "numba_num_threads": _t(INT, "NUMBA_NUM_THREADS"),
    "kernel_cache_dir": _t([STR, "null"], "where numba caches the compiled kernels"),
    "elastic_backends": {"type": "array", "items": {"type": "string",
                                                    "enum": ["cholmod", "pardiso", "cholespy",
                                                             "superlu"]},
                         "description": "direct back-ends importable here, best first"},
    "elastic_backends_missing": {"type": "object", "additionalProperties": {"type": "string"},
                                 "description": "back-end -> why it is not importable"},
    "elastic_auto": {"type": "object", "required": ["small", "large", "threshold_dof"],
                     "description": "what backend 'auto' picks up to / above threshold_dof"},
    "dask": _t(BOOL, "whether dask.distributed is importable"),
    "dask_version": _t([STR, "null"]),
}, ["isostat_version", "python", "numba", "numba_threading_layer", "numba_num_threads",
    "kernel_cache_dir", "elastic_backends", "elastic_auto", "dask"],
    "Versions, numba threading and cache, optional back-ends.")

SWEEP = {"$schema": "https://json-schema.org/draft/2020-12/schema", "type": "object",
         "description": "A sweep over comma lists: one record per grid point.",
         "properties": {**ENVELOPE,
                        "sweep": {"type": "object", "required": ["axes", "points"],
                                  "properties": {"axes": {"type": "object"},
                                                 "points": {"type": "integer"}}},
                        "points": {"type": "array", "items": {"type": "object"},
                                   "description": "each point's record, in its command's "
                                                   "schema"}},
         "required": list(ENVELOPE) + ["sweep", "points"]}

#: Schema of each command's ``--json`` document.
SCHEMAS = {"susceptibility": SUSCEPTIBILITY, "crossover": CROSSOVER, "distribution": DISTRIBUTION,
           "ladder": LADDER, "percolation": PERCOLATION, "packing": PACKING, "analyze": ANALYZE,
           "network": NETWORK, "rigidity": RIGIDITY, "instability": INSTABILITY, "info": INFO,
           "sweep": SWEEP, "susceptibility --dim 3": SUSCEPTIBILITY_3D,
           "distribution --dim 3": DISTRIBUTION_3D, "instability --dim 3": INSTABILITY_3D}

#: Schema of a command without its own entry: the envelope only.
GENERIC = _command({}, [], "A command without a detailed schema yet: the envelope only.")


def schema_for(command: str, dim: int = 2) -> dict:
    """The schema of ``isostat <command> --json`` (the bare envelope if none is written);
    ``dim=3``: of ``isostat <command> --dim 3 --json`` (records with ``dim: 3``)."""
    if dim == 3:
        return SCHEMAS.get(f"{command} --dim 3", GENERIC)
    return SCHEMAS.get(command, GENERIC)


_TYPES = {"object": dict, "array": list, "string": str, "boolean": bool, "null": type(None)}


def _is(value, kind: str) -> bool:
    if kind == "integer":
        return isinstance(value, int) and not isinstance(value, bool)
    if kind == "number":
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    return isinstance(value, _TYPES[kind])


def validate(doc, schema: dict, path: str = "") -> list[str]:
    """Errors of ``doc`` against ``schema`` (empty list: valid).  See the module docstring."""
    errors: list[str] = []
    kinds = schema.get("type")
    if kinds is not None:
        kinds = [kinds] if isinstance(kinds, str) else kinds
        if not any(_is(doc, k) for k in kinds):
            return [f"{path or '/'}: expected {' or '.join(kinds)}, got {type(doc).__name__}"]
    if "enum" in schema and doc not in schema["enum"]:
        errors.append(f"{path or '/'}: {doc!r} not one of {schema['enum']}")
    if isinstance(doc, (int, float)) and not isinstance(doc, bool):
        if "minimum" in schema and doc < schema["minimum"]:
            errors.append(f"{path}: {doc} < minimum {schema['minimum']}")
        if "maximum" in schema and doc > schema["maximum"]:
            errors.append(f"{path}: {doc} > maximum {schema['maximum']}")
    if isinstance(doc, dict):
        for key in schema.get("required", ()):
            if key not in doc:
                errors.append(f"{path}/{key}: required field missing")
        props = schema.get("properties", {})
        extra = schema.get("additionalProperties")
        for key, value in doc.items():
            if key in props:
                errors += validate(value, props[key], f"{path}/{key}")
            elif isinstance(extra, dict):
                errors += validate(value, extra, f"{path}/{key}")
            elif extra is False:
                errors.append(f"{path}/{key}: unexpected field")
    if isinstance(doc, list):
        if "minItems" in schema and len(doc) < schema["minItems"]:
            errors.append(f"{path}: fewer than {schema['minItems']} items")
        if "maxItems" in schema and len(doc) > schema["maxItems"]:
            errors.append(f"{path}: more than {schema['maxItems']} items")
        if "items" in schema:
            for i, value in enumerate(doc):
                errors += validate(value, schema["items"], f"{path}/{i}")
    return errors


def unexplained_nulls(doc: dict) -> list[str]:
    """JSON pointers of the nulls in ``doc`` that its ``null_reasons`` do not explain."""
    reasons = doc.get("null_reasons", {})
    out: list[str] = []

    def walk(obj, path: str) -> None:
        if obj is None and path not in reasons:
            out.append(path)
        elif isinstance(obj, dict):
            for k, v in obj.items():
                if not (path == "" and k == "null_reasons"):
                    walk(v, f"{path}/{k}")
        elif isinstance(obj, list):
            for i, v in enumerate(obj):
                walk(v, f"{path}/{i}")

    walk(doc, "")
    if doc.get("command") and "points" in doc and "sweep" in doc:
        out = [p for p in out if not p.startswith("/points/")]
        for k, rec in enumerate(doc["points"]):
            out += [f"/points/{k}{p}" for p in unexplained_nulls(rec)]
    return out


def _type_text(schema: dict) -> str:
    kinds = schema.get("type", "any")
    kinds = [kinds] if isinstance(kinds, str) else kinds
    return " or ".join(kinds)


def markdown() -> str:
    """``docs/cli-json.md``: the contract as a Markdown page (a docs site can include it)."""
    lines = ["# The JSON contract of `isostat <command> --json`", "",
             "<!-- generated by isostat.cli.schemas.markdown(); tests/cli/test_cli_contract.py checks "
             "that it is current -->", "",
             f"Schema version **{SCHEMA_VERSION}**.", "",
             "Every JSON document the CLI prints is one object in this envelope:", "",
             "| field | meaning |", "|---|---|",
             "| `schema_version` | `MAJOR.MINOR` of this contract: the major number changes "
             "when a field is removed or changes meaning, the minor one when fields are added |",
             "| `command` | the sub-command that printed it |",
             "| *(fields)* | the command's own fields, listed below |",
             "| `warnings` | list of `{code, message}` (plus `point` in a sweep): everything that "
             "makes the result less than it seems; also printed on stderr |",
             "| `null_reasons` | `{JSON pointer: reason}` for **every** `null` in the document "
             "(NaN and infinities are written as `null`) |", "",
             "Scripts should check `schema_version` (same major number) and `warnings`; a "
             "field may be `null` only with an entry in `null_reasons`.", "",
             "**Sweeps.** Comma lists for a command's main parameters (`isostat susceptibility "
             "--ov 0,0.01,0.02 --height 12,24,50`) run every point of the grid (one process "
             "pool, one `--resume` directory with a sub-directory per point) and print one "
             "table, one JSON document of schema `sweep` (the envelope around "
             "`{sweep: {axes, points}, points: [record, ...]}`, each record in its command's "
             "schema) with `--json`, or CSV with `--csv` (one row per point, or per point and "
             "height/probability).", "",
             "A figure-3 study (D_y over a grid of O_v and H) is one command:", "",
             "```console",
             "$ isostat susceptibility --width 64 --ov 0,0.01,0.02 --height 12,24,50 "
             "--samples 100 --resume fig3 --csv > fig3.csv",
             "```", "",
             "The schemas live in `isostat.cli.schemas` (`SCHEMAS`, `schema_for(command)`, "
             "`validate(doc, schema)`); they are JSON Schema (draft 2020-12) restricted to "
             "`type`, `properties`, `required`, `items`, `enum`, `minimum`, `maximum`, "
             "`minItems`, `maxItems` and `additionalProperties`, with `description` and "
             "`deprecated` as annotations. Extra fields may appear (minor versions add "
             "fields).", "",
             "## Names", "",
             "The same quantity has the same name in every command: `width`, `height` "
             "(lattice sites and rows), `ov`, `p_sym`, `samples`, `seed`, `seconds` (wall "
             "time of this invocation). Uncertainties say what they are:", "",
             "| suffix | meaning | examples |", "|---|---|---|",
             "| `X_sem` | standard error of the mean of X, in X's units | `Dy_sem`, `D_sem` |",
             "| `log10_X_mean_err` | uncertainty of `log10_X_mean` in decades (propagated "
             "s.e.m.) | `log10_Dy_mean_err` |",
             "| `X_ci95` | 95% interval `[low, high]` in X's units | `log10_Dy_mean_ci95` "
             "(decades) |",
             "| `X_err` | standard error of a fitted or averaged parameter X | `theta_err`, "
             "`log10_cutoff_err` |",
             "| `X_uncertainty` | bootstrap standard deviation of X | "
             "`decay_length_mean_uncertainty` |",
             "| `X_error` | standard error (percolation's historical name; same meaning as "
             "`_err`) | `spanning_probability_error` |", "",
             "## Loading saved arrays", "",
             "`--save PATH` writes `PATH.npz` (arrays) and `PATH.json` (parameters, "
             "provenance); `isostat.io.load(PATH)` returns both "
             "(`result.arrays`, `result.metadata`).", "",
             "## Warning codes", "", "| code | raised when |", "|---|---|"]
    lines += [f"| `{code}` | {text} |" for code, text in WARNING_CODES.items()]
    lines += ["", "## Deprecated fields", "", "| field | command | successor | note |",
              "|---|---|---|---|"]
    lines += [f"| `{name}` | {cmd} | `{succ}` | {note} |"
              for name, (cmd, succ, note) in DEPRECATED.items()]
    for command, schema in SCHEMAS.items():
        lines += ["", f"## `{command}`", "", schema.get("description", ""), "",
                  "| field | type | required | meaning |", "|---|---|---|---|"]
        required = set(schema.get("required", ()))
        for name, field in schema["properties"].items():
            if name in ENVELOPE:
                continue
            lines.append(f"| `{name}` | {_type_text(field)} | "
                         f"{'yes' if name in required else ''} | "
                         f"{field.get('description', '')} |")
            items = field.get("items", {})
            for sub, sfield in items.get("properties", {}).items():
                lines.append(f"| `{name}[].{sub}` | {_type_text(sfield)} | "
                             f"{'yes' if sub in items.get('required', ()) else ''} | "
                             f"{sfield.get('description', '')} |")
    return "\n".join(lines) + "\n"
