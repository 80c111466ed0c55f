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
the two equal); every field, nested ones included (:func:`fields`), has a
description, and :func:`undescribed` lists the fields of a printed document
that the schema does not describe (``tests/cli/test_schema_coverage.py`` runs
every command through it).  Standard library only: importing it costs nothing.
"""

from __future__ import annotations

__all__ = ["SCHEMA_VERSION", "SCHEMAS", "WARNING_CODES", "DEPRECATED", "schema_for", "validate",
           "unexplained_nulls", "undescribed", "fields", "markdown"]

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
                      "realisation span more decades than the engine's per-value int64 "
                      "exponents hold (about 1.4e18 decades: not reached in practice; before "
                      "0.2 one float64 scale per row held about 300); the weight at dy = 0 "
                      "and the low part of P_h would not be exact there.",
    "not_converged": "packing: force balance was not reached within the step budget.",
    "not_saturated": "crossover: an O_v's largest height is below 2 saturation lengths, so its "
                     "plateau and l are extrapolated (raise --max-height).",
    "plateau_exponent_untrusted": "crossover: a diagnostic of the plateau exponent's fit "
                                  "failed (too few plateaus, one not saturated, chi2 p < "
                                  "0.01, failed replicates); the reasons follow.",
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


#: The isostaticity count of a disk packing, shared by ``packing`` and ``analyze``
#: (:meth:`isostat.packing.analysis.PackingAnalysis.record`).  Units: mean diameter d,
#: mean weight w (gravity), contact stiffness k in w/d.
_COUNT = {
    "grains": _t(INT, "disks N in the packing, rattlers included"),
    "contacts": _t(INT, "force-bearing contacts (overlap > 0) among the non-rattler grains, "
                        "floor contacts included"),
    "floor_contacts": _t(INT, "of those, contacts with the floor (0 for an isotropic packing)"),
    "rattlers": _t(INT, "grains with fewer than 2 force-bearing contacts (gravity) or fewer "
                        "than 3 (isotropic), removed iteratively: they carry no load"),
    "maxwell_count": _t(INT, "contacts an isostatic network of the n non-rattlers has: 2 n - 1 "
                             "(gravity: the floor's parallel bars leave the sideways "
                             "translation; isotropic: 2 n - 2 + 1, translations removed, the "
                             "box size added) (paper §2.1)"),
    "excess_contacts": _t(INT, "contacts - maxwell_count: 0 for an isostatic count, > 0 "
                               "hyperstatic (each excess contact of a rigid network is one "
                               "self-stress)"),
    "excess_coordination": _t(NUM, "Δz = 2 excess_contacts / n (n non-rattlers): the "
                                   "analogue of z - z_iso"),
    "weak_contacts": _t(INT, "contacts whose force is below 10 force_tol: not resolved by the "
                             "force tolerance (candidates to open under a small perturbation)"),
    "mean_overlap": _t(NUM, "mean overlap of the counted contacts (mean diameters)"),
    "max_overlap": _t(NUM, "largest overlap of the counted contacts (mean diameters)"),
    "floppy_modes": _t([INT, "null"], "mechanisms besides the declared zero modes (gravity: "
                                      "the sideways translation; 0 = rigid); null where the "
                                      "count is not computed (null_reasons says why)"),
    "isostatic": _t([BOOL, "null"], "no redundant contact and no floppy mode, with at least "
                                    "one contact (the rigidity count, not the Maxwell count "
                                    "alone)"),
    "rigid_clusters": _t([INT, "null"], "rigid clusters of the pebble game on the anchored "
                                        "contact framework, the floor's included (isotropic: "
                                        "1 when the network is rigid)"),
    "max_force_residual": _t(NUM, "max over grains of the net force |F_i|, evaluated afresh "
                                  "from the positions (units of the mean weight w; isotropic: "
                                  "of k d)"),
    "converged": _t(BOOL, "force balance reached: max_force_residual <= force_tol (isotropic: "
                          "and pressure_residual <= pressure_tol)"),
    "force_tol": _t(NUM, "force-balance tolerance for 'converged' (units of the mean weight w; "
                         "isotropic: of k d)"),
    "seconds": _t(NUM, "wall time of this invocation (s)"),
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
    "log10_Dy_mean_err": _t(NUM, "standard error of log10_Dy_mean in decades: m-out-of-n "
                                 "bootstrap extrapolation (isostat.stats.log10_mean_error), "
                                 "never below the ordinary bootstrap; matches the scatter of "
                                 "independent seeds where a few samples set <D_y> (issue 25)"),
    "log10_Dy_mean_err_method": _t(STR, "how log10_Dy_mean_err was obtained: 'm-out-of-n "
                                        "bootstrap extrapolation' or 'bootstrap' (too few "
                                        "samples to extrapolate)"),
    "log10_Dy_mean_err_delta": _t(NUM, "first-order (delta-method) error Dy_sem / (<D_y> ln "
                                       "10), decades: the value quoted before issue 25, "
                                       "optimistic when a few samples dominate"),
    "log10_Dy_mean_err_bootstrap": _t(NUM, "standard deviation of log10 of the mean over "
                                           "ordinary bootstrap resamples (decades)"),
    "Dy_effective_samples": _t(NUM, "(sum D_y)^2 / sum D_y^2: how many samples <D_y> "
                                    "effectively rests on (below 10: warning)"),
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
                                          "(= l ln 2 for the fit's form; below the first "
                                          "height interpolated from T = 0 at no free row)"),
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
    "nu_err": _t(NUM, "error of nu: SD of bootstrap replicates that refit ln l with the "
                      "data's weights (l/err)^2 (runaway fits left out), times "
                      "sqrt(n/(n-1))"),
    "nu_half": _t(NUM, "nu from the second definition of l"),
    "nu_half_err": _t(NUM, "its error, as nu_err"),
    "nu_mean": _t(NUM, "nu from the mean curve's l"),
    "nu_mean_err": _t(NUM, "its error, as nu_err"),
    "nu_fit_range": dict(PAIR, description="smallest and largest nu over fits that drop the "
                                           "smallest or largest O_v (fit-range systematic)"),
    "plateau_exponent": _t(NUM, "mu of log10 D_max ~ O_v^-mu (typical plateau)"),
    "plateau_exponent_err": _t(NUM, "its error: SD of bootstrap replicates that repeat the "
                                    "whole fit, the plateaus' weights (their linearised "
                                    "errors) recomputed in every replicate"),
    "plateau_exponent_trusted": _t(BOOL, "false when a diagnostic of the plateau fit fails "
                                         "(reasons in plateau_exponent_warnings)"),
    "plateau_exponent_warnings": {"type": "array", "items": {"type": "string"},
                                  "description": "why the plateau exponent is not trusted: "
                                                 "fewer than 3 plateaus, a plateau not "
                                                 "saturated, chi2 p < 0.01 against one power "
                                                 "law, over 5 % failed replicates (empty when "
                                                 "trusted)"},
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
                                                "over fit windows 0.6 of the mean log10 cutoff "
                                                "wide whose lower edge runs from 0.15 to 0.30 "
                                                "of it"),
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
                   "range_exceeded": _t(BOOL, "log10_spread beyond the engine's per-value int64 "
                                              "exponents (about 1.4e18 decades; never in "
                                              "practice): zero weight and the low part of P_h "
                                              "not exact")}}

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
    "rho_window_syst": _t(NUM, "window systematic of rho (the same family of windows as theta)"),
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
    "log10_Dz_mean_err": _t(NUM, "standard error of log10_Dz_mean in decades: m-out-of-n "
                                 "bootstrap extrapolation (isostat.stats.log10_mean_error), "
                                 "never below the ordinary bootstrap"),
    "log10_Dz_mean_err_method": _t(STR, "how log10_Dz_mean_err was obtained: 'm-out-of-n "
                                        "bootstrap extrapolation' or 'bootstrap' (too few "
                                        "samples to extrapolate)"),
    "log10_Dz_mean_err_delta": _t(NUM, "first-order (delta-method) error Dz_sem / (<D_z> ln "
                                       "10), decades: optimistic when a few samples dominate"),
    "log10_Dz_mean_err_bootstrap": _t(NUM, "standard deviation of log10 of the mean over "
                                           "ordinary bootstrap resamples (decades)"),
    "Dz_effective_samples": _t(NUM, "(sum D_z)^2 / sum D_z^2: how many samples <D_z> "
                                    "effectively rests on (below 10: warning)"),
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
    "fit_window_typical": {"type": "array", "items": {"type": "integer"},
                           "description": "x range of the typical value's fit (inclusive)"},
    "D_mean": _t(NUM, "<D>, D = sum |delta|^2"),
    "D_sem": _t(NUM, "standard error of D_mean"),
    "D_stderr": _deprecated("D_stderr", NUM),
    "mean_field_decay_length": _t(NUM, "(kappa^2 O_v)^-1/2, continuum mean field"),
    "mean_field_decay_length_discrete": _t(NUM, "lattice mean field"),
    "gap_decay_length": _t(NUM, "-1 / ln(1 - O_v), rare-gap prediction"),
    "kappa_squared": _t(NUM, "kappa^2 = 1/3: the on-site spring a diagonal leaves on the "
                             "horizontal displacement u once the vertical one is eliminated "
                             "(mean field: u'' = kappa^2 O_v u)"),
    "max_residual": _t(NUM, "largest relative residual of the realisations' linear solves"),
    "untrusted_samples": _t(INT, "realisations whose solve failed its trust check (kept in "
                                 "the averages; a warning says so)"),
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

_SIZE_ROW = {"type": "object",
             "required": ["size", "mean", "mean_error", "width", "width_error"],
             "properties": {
                 "size": _t(INT, "lattice size L (sites per side)"),
                 "mean": _t(NUM, "p_av(L): mean of the sample thresholds p* at this size"),
                 "mean_error": _t(NUM, "its standard error, width / sqrt(samples)"),
                 "width": _t(NUM, "sigma(L): standard deviation of the sample thresholds"),
                 "width_error": _t(NUM, "its standard error, width / sqrt(2 (samples - 1))"),
                 "p_inf_bonds_at_reference": _t(NUM, "P_inf at p = p_c_reference: mean share "
                                                     "of the lattice's bonds in the spanning "
                                                     "rigid cluster (0 when none spans), "
                                                     "canonical ensemble"),
                 "spanning_probability_at_reference": _t(NUM, "probability that a rigid "
                                                              "cluster spans at p = "
                                                              "p_c_reference (canonical)"),
                 "seconds": _t(NUM, "wall time of this size's sweeps (s)")}}

_FSS = {"type": "object", "description": "--sizes: the finite-size-scaling fit (Jacobs & "
                                         "Thorpe 1995): p_av(L) = p_c + A L^(-1/nu), sigma(L) "
                                         "= B L^(-1/nu); bootstrap errors over the samples of "
                                         "every size, both fits redone",
        "properties": {
            "p_c": _t(NUM, "threshold p_c of the infinite lattice (bond fraction)"),
            "p_c_error": _t(NUM, "its bootstrap standard deviation (statistical only)"),
            "nu": _t(NUM, "correlation-length exponent nu = 1 / inv_nu"),
            "nu_error": _t(NUM, "its bootstrap standard deviation"),
            "inv_nu": _t(NUM, "1/nu: minus the slope of log sigma(L) against log L"),
            "inv_nu_error": _t(NUM, "its bootstrap standard deviation"),
            "amplitude": _t(NUM, "A of p_av(L) = p_c + A L^(-1/nu): its sign says from which "
                                 "side p_av approaches p_c"),
            "chi2_mean": _t(NUM, "weighted chi^2 of the p_av(L) fit (dof degrees of freedom)"),
            "chi2_width": _t(NUM, "weighted chi^2 of the sigma(L) fit"),
            "dof": _t(INT, "degrees of freedom of each fit: sizes - 2"),
            "trusted": _t(BOOL, "false when any of the fit's own diagnostics fails (listed in "
                                "fss.warnings): with fewer than 4 sizes nothing tests the "
                                "scaling form"),
            "warnings": {"type": "array", "items": {"type": "string"},
                         "description": "why the fit is not trusted: fewer than 4 sizes, a chi2 "
                                        "p-value below 0.05, 1/nu's relative error above 10 %, "
                                        "p_c moving by more than 2 bootstrap errors without the "
                                        "smallest size, failed resamples (empty when trusted)"},
            "p_c_shift_error": _t(NUM, "bootstrap standard deviation of p_c - "
                                       "p_c_without_smallest (4 or more sizes)"),
            "p_chi2_mean": _t(NUM, "chi2 upper-tail p-value of the mean-threshold fit"),
            "p_chi2_width": _t(NUM, "chi2 upper-tail p-value of the width fit"),
            "p_c_without_smallest": _t(NUM, "the same fit without the smallest size (null with "
                                            "fewer than 4 sizes)"),
            "p_c_systematic": _t(NUM, "|p_c - p_c_without_smallest|: a gauge of the "
                                      "corrections to scaling that p_c_error does not contain "
                                      "(null with fewer than 4 sizes)")}}

PERCOLATION = _command({
    "size": _t(INT, "lattice size L, sites per side (--sweep with --sizes: the largest, or "
                    "--size)"),
    "samples": _t(INT, "lattices per p (--p) or per size (--sweep)"),
    "seed": _t(INT, "master seed"),
    "boundary": _t(STR, "open (spanning: bottom to top) or periodic (spanning: wrapping; "
                        "--sweep only)", enum=["open", "periodic"]),
    "spanning": _t(STR, "what counts as spanning, in words"),
    "fraction_of": _t(STR, "--p: what mean_fraction is a fraction of"),
    "p_c_reference": _t(NUM, "published threshold p_c = 0.6602 (Jacobs & Thorpe 1995), bond "
                             "fraction"),
    "p_c_reference_error": _t(NUM, "its published error (0.0004)"),
    "results": {"type": "array", "items": _P_ROW, "description": "--p: one row per p"},
    "thresholds": dict(_NUMS, description="--sweep: each sample's threshold p* = n*/m at "
                                          "`size` (n* bonds inserted when a rigid cluster "
                                          "first spans, m all lattice bonds)"),
    "threshold_unit": _t(STR, "--sweep: the unit of the thresholds, in words"),
    "n_lattice_bonds": _t(INT, "--sweep: m, the bonds of the full L x L lattice"),
    "pc_estimate": _t(NUM, "--sweep: the estimate of p_c: the mean threshold at `size` "
                           "(finite-size biased), or with --sizes the finite-size-scaling "
                           "p_c"),
    "pc_error": _t(NUM, "--sweep: its standard error (the mean's, or the scaling fit's "
                        "bootstrap error)"),
    "pc_method": _t(STR, "--sweep: how pc_estimate was obtained, in words"),
    "pc_err_method": _t(STR, "--sweep: how pc_error was obtained (with --sizes: the joint "
                             "bootstrap over samples that refits 1/nu and p_c in every "
                             "resample; validated against independent seeds by "
                             "benchmarks/validate_errors.py)"),
    "by_size": {"type": "array", "items": _SIZE_ROW,
                "description": "--sweep: one row per size, the threshold statistics"},
    "sizes": dict(_INTS, description="--sizes: the sizes L of the finite-size-scaling fit"),
    "thresholds_by_size": {"type": "object", "additionalProperties": _NUMS,
                           "description": "--sizes: size L (as a string) -> each sample's "
                                          "threshold p* at that size"},
    "fss": _FSS,
    "seconds": _t(NUM, "wall time of this invocation (s)"),
}, ["size", "samples", "seed"], "Rigidity percolation of the bond-diluted triangular lattice "
    "(`results`: one row per p in the --p mode; `thresholds`, `by_size` and with --sizes `fss` "
    "in the --sweep mode).")

_RIGIDITY_COUNT = {
    "type": ["object", "null"],
    "description": "--rigidity: the rigidity count of the contact network at the actual "
                   "positions (null: no non-rattler grain)",
    "properties": {
        "n_independent": _t(INT, "rank of the compatibility matrix (independent contacts)"),
        "n_redundant": _t(INT, "contacts - rank: self-stresses (redundant contacts)"),
        "floppy_modes": _t(INT, "mechanisms beyond the declared zero modes"),
        "isostatic": _t(BOOL, "no redundant contact and no floppy mode"),
        "rigid": _t(BOOL, "no floppy mode"),
        "zero_modes": _t(INT, "declared zero modes, not floppy (gravity: 1, the sideways "
                              "translation; isotropic: 2, the two translations)"),
        "method": _t(STR, "which route gave the rank: exact-rank (rational arithmetic at the "
                          "actual positions) or anchored-pebble-game (generic positions, "
                          "large piles)")}}

PACKING = _command({
    **_COUNT,
    "stiffness": _t(NUM, "contact stiffness k (units of w/d: mean weight per mean diameter)"),
    "load_ratio": _t(NUM, "w / (k d): the typical overlap a grain's weight makes; stiff "
                          "grains have load_ratio -> 0 (paper §2.1); null for isotropic"),
    "polydispersity": _t(NUM, "relative standard deviation of the disk diameters"),
    "width": _t(NUM, "lateral period (mean diameters); isotropic: the side of the square box"),
    "seed": _t(INT, "realisation seed"),
    "steps": _t(INT, "minimisation steps taken: FIRE steps (isotropic: plus the final "
                     "stage's L-BFGS iterations)"),
    "reason": _t([STR, "null"], "why the packing is not converged (null when it is)"),
    "engine": _t(STR, "relaxation engine: isostat or lammps", enum=["isostat", "lammps"]),
    "minimiser": _t(STR, "isotropic: minimiser of the final stage at the target pressure "
                         "(--minimiser): lbfgs (default; compiled L-BFGS, FIRE only if it "
                         "stops short; the ladder's last decade in three steps, by L-BFGS) "
                         "or fire; the ladder's decades are FIRE either way",
                    enum=["lbfgs", "fire"]),
    "force_evaluations": _t(INT, "isotropic: passes over the pair list (force evaluations), "
                                 "all stages: one per FIRE step plus every L-BFGS evaluation, "
                                 "line-search trials included"),
    "mpi_ranks": _t(INT, "--engine lammps: MPI ranks LAMMPS ran on"),
    "redundant_bonds": _t([INT, "null"], "self-stresses of the contact network: pebble game "
                                         "on the anchored framework, or the exact rank "
                                         "(isotropic)"),
    "rigidity": _RIGIDITY_COUNT,
    "perturbation": _t(STR, "--perturb-weight/--perturb-radius: which perturbation of the top "
                            "grain (paper §4.1)", enum=["weight", "radius"]),
    "perturbation_size": _t(NUM, "extra weight (units of w) or relative diameter change "
                                 "Δd / d"),
    "perturbed_grain": _t(INT, "index of the perturbed grain (the top grain)"),
    "contacts_opened": _t(INT, "load-bearing contacts lost by the re-relaxation, against the "
                               "unperturbed re-relaxed state (the null control)"),
    "contacts_formed": _t(INT, "load-bearing contacts gained"),
    "max_displacement": _t(NUM, "max_i |Δx_i| over grains (mean diameters)"),
    "perturbation_reach": _t(NUM, "largest distance from the perturbed grain of a contact "
                                  "opened or formed (mean diameters; 0 when none changed)"),
    "displacement_amplification": _t(NUM, "max_displacement over the perturbation's own "
                                          "elastic scale (Δw / k for a weight, |Δd| / 2 for a "
                                          "radius): >> 1 is the anomalous response"),
    "null_control_changes": _t(INT, "contacts that differ between the packing and its "
                                    "re-relaxation without perturbation (minimiser noise; "
                                    "not counted above)"),
    "perturbed_max_force_residual": _t(NUM, "max_i |F_i| after the re-relaxation (units of w)"),
    "perturbed_converged": _t(BOOL, "the re-relaxation met force_tol"),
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
    **_COUNT,
    "file": _t(STR, "the file read, as given"),
    "format": _t(STR, "the format actually read (lammps-dump, lammps-data, csv, npz, xyz, "
                      "gsd)"),
    "stiffness": _t(NUM, "contact stiffness k (units of w/d), from the file, the force dump or "
                         "--stiffness (null when unknown)"),
    "width": _t(NUM, "lateral period (mean diameters)"),
    "overlap_tol": _t(NUM, "overlap above which two grains are in contact (mean diameters)"),
    "contacts_source": _t(STR, "where the contact list comes from: geometry (overlaps) or "
                               "force-dump (--forces)", enum=["geometry", "force-dump"]),
    "residual_source": _t(STR, "where max_force_residual comes from: geometry (isostat's "
                               "contact law at the file's positions), file-forces (the file's "
                               "per-atom fx fy) or none", enum=["geometry", "file-forces",
                                                                "none"]),
    "timestep": _t([INT, "null"], "LAMMPS time step of the frame read (null for other "
                                  "formats)"),
    "dump_pairs": _t(INT, "--forces: grain-grain pairs the force dump lists with a positive "
                          "force"),
    "geometric_pairs": _t(INT, "--forces: grain-grain pairs whose overlap exceeds overlap_tol"),
    "marginal_pairs": _t(INT, "--forces: pairs in only one of the two lists whose overlap is "
                              "within the tolerance of 0 (undecidable at the printed "
                              "precision)"),
    "max_force_mismatch": _t(NUM, "--forces: max |f_dump - k δ| over the common pairs (units "
                                  "of w; null without a stiffness)"),
    "redundant_bonds": _t([INT, "null"], "self-stresses of the contact network: pebble game "
                                         "on the anchored framework (isotropic: exact rank, "
                                         "null above its grain limit)"),
    "susceptibility": _t(NUM, "--susceptibility: D = sum_i |u_i|^2 of the non-rattler grains' "
                              "elastic displacements for a unit upward shift of one floor "
                              "contact (model §5; mean diameters squared)"),
    "susceptibility_y": _t(NUM, "--susceptibility: D_y = sum_i u_y,i^2, the vertical part"),
    "solver": _t(STR, "--susceptibility: the elastic method that ran (e.g. direct:cholmod, "
                      "dense)"),
    "overconstrained_regions": _t(INT, "--regions: overconstrained regions (Laman circuits), "
                                       "one per redundant contact"),
    "overconstrained_bonds": _t(INT, "--regions: contacts in the union of those regions "
                                     "(they carry self-stress)"),
    "largest_region": _t(INT, "--regions: contacts in the largest region"),
    "regions_reaching_floor": _t(INT, "--regions: regions that include a floor contact"),
    "bulk_modulus_fixed_box": _t([NUM, "null"], "isotropic: B - P/2, as isostat packing "
                                                "--protocol isotropic"),
    "shear_modulus_fixed_box": _t([NUM, "null"], "isotropic: G + P/2, as isostat packing "
                                                 "--protocol isotropic"),
    "bulk_modulus_unstressed": _t([NUM, "null"], "isotropic: B of the contact network at rest "
                                                 "(stiffness term only)"),
    "shear_modulus_unstressed": _t([NUM, "null"], "isotropic: G of the contact network at rest "
                                                  "(stiffness term only)"),
    "shear_pure": _t([NUM, "null"], "isotropic: G for pure shear diag(1/2, -1/2)"),
    "shear_simple": _t([NUM, "null"], "isotropic: G for simple shear [[0, 1/2], [1/2, 0]]"),
    "unstable_modes": _t([INT, "null"], "isotropic: negative eigenvalues of the fixed-box "
                                        "Hessian besides the translations (0: a stable "
                                        "packing; -1: not counted)"),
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
    "width": _t(INT, "sites per row W (periodic)"),
    "height": _t(INT, "rows H in all, boundary rows 0-1 included"),
    "ov": _t(NUM, "density of overconstraints O_v: probability that a site is supported by "
                  "all three bonds below it (model §3)"),
    "p_sym": _t(NUM, "probability of configuration S among the isostatic ones"),
    "seed": _t(INT, "realisation seed"),
    "bonds": _t(INT, "contact bonds of the network (D, LL, LR bonds in use)"),
    "overconstrained_sites": _t(INT, "sites with three supporting bonds (each adds one "
                                     "redundant bond)"),
    "S": _t(INT, "free sites in configuration S (supported by LL and LR, symmetric)"),
    "L": _t(INT, "free sites in configuration L (supported by D and LL)"),
    "R": _t(INT, "free sites in configuration R (supported by D and LR)"),
    "total_weight": _t(NUM, "sum of the site weights w over the free rows (units of w)"),
    "boundary_reaction": _t(NUM, "total vertical force the free rows exert on the boundary "
                                 "rows 0-1; equals total_weight (force balance)"),
    "max_force": _t(NUM, "largest bond force (units of w; compressive forces are positive)"),
    "Dy": _t(NUM, "--displacement: D_y = sum of dy^2 over the free sites for a unit shift of "
                  "boundary site --i0 (model §5)"),
    "D": _t(NUM, "--displacement: D = sum of |delta|^2 (both components)"),
    "out": _t(STR, "--out: the .npz network file written"),
    "png": _t(STR, "--png: the picture written"),
}, ["width", "height", "ov", "seed", "bonds", "total_weight", "boundary_reaction"],
    "One generated contact network (model §3).")

RIGIDITY = _command({
    "source": _t(STR, "--graph: the GraphML framework read"),
    "width": _t(INT, "sites per row W of the generated network"),
    "height": _t(INT, "rows H in all, boundary rows included"),
    "ov": _t(NUM, "density of overconstraints O_v"), "seed": _t(INT, "realisation seed"),
    "overconstrained_sites": _t(INT, "sites with three supporting bonds"),
    "order": _t(STR, "order in which the pebble game inserts the bonds (the counts do not "
                     "depend on it; which bonds are called redundant does)",
                enum=["index", "reverse"]),
    "n_sites": _t(INT, "joints of the bar-joint framework"),
    "n_fixed": _t(INT, "of those, fixed joints (the rigid boundary)"),
    "n_bonds": _t(INT, "bars of the framework"),
    "redundant_bonds": _t(INT, "bars the (2,3) pebble game finds redundant: independent "
                               "self-stresses"),
    "floppy_modes": _t(INT, "independent mechanisms (zero-energy motions) left"),
    "isostatic": _t(BOOL, "no redundant bond and no floppy mode"),
    "rigid": _t(BOOL, "no floppy mode"),
    "rigid_clusters": _t(INT, "rigid clusters of the pebble game"),
    "largest_cluster_bonds": _t(INT, "bars in the largest rigid cluster"),
    "boundary_cluster_bonds": _t(INT, "bars in the cluster rigidly attached to the fixed "
                                      "joints (0 when none)"),
    "maxwell_excess": _t(INT, "m - dof: bars minus the degrees of freedom of the free joints "
                              "(> 0 hyperstatic, < 0 hypostatic; counting alone)"),
    "maxwell_verdict": _t(STR, "the Maxwell count alone, in words (isostatic, hyperstatic, "
                               "hypostatic); the pebble game's counts decide"),
    "regions_reaching_boundary": _t(INT, "--regions: overconstrained regions (one per "
                                         "redundant bond) that include a fixed joint (model "
                                         "§7)"),
    "mean_region_bonds": _t(NUM, "--regions: mean bars per overconstrained region"),
    "overconstrained_bonds": _t(INT, "--regions: bars in the union of the regions (they carry "
                                     "self-stress)"),
    "region_seconds": _t(NUM, "--regions: wall time of the region search (s, not in "
                              "'seconds')"),
    "seconds": _t(NUM, "wall time of the pebble game (s)"),
    "out": _t(STR, "--out: the GraphML file written"),
}, ["order", "n_sites", "n_bonds", "redundant_bonds", "floppy_modes", "isostatic", "rigid"],
    "Pebble-game rigidity of a network or GraphML framework.")

INSTABILITY = _command({
    "width": _t(INT, "sites per row W"), "height": _t(INT, "rows H in all, boundary rows "
                                                          "included"),
    "ov": _t(NUM, "density of overconstraints O_v"),
    "overload": _t(NUM, "extra weight dW on the loaded site for the rearrangement cascade "
                        "(units of the site weight w)"),
    "samples": _t(INT, "disorder realisations"), "seed": _t(INT, "master seed"),
    "p_sym": _t(NUM, "probability of configuration S"),
    "load_row": _t(INT, "row of the loaded site (the top row H - 1 unless --load-row)"),
    "critical_overload_median": _t(NUM, "median over realisations of the critical extra weight "
                                        "dW_c/w: the smallest overload that drives a loaded "
                                        "bond below the site tensile (configurations fixed; "
                                        "§4.1)"),
    "critical_overload_log10_median": _t(NUM, "log10 of that median (finite where the median "
                                              "underflows)"),
    "critical_overload_log10_mean": _t(NUM, "log10 <dW_c/w> over the realisations with a "
                                            "finite critical overload"),
    "critical_overload_mean_log10": _t(NUM, "<log10 dW_c/w> (typical value)"),
    "critical_overload_mean_log10_sem": _t(NUM, "its standard error (decades)"),
    "critical_overload_none_fraction": _t(NUM, "share of realisations with no finite critical "
                                               "overload (no bond is pushed toward tension)"),
    "critical_depth_mean": _t(NUM, "mean depth below the loaded site of the bond that fails "
                                   "first (rows)"),
    "exact_samples": _t(INT, "realisations whose critical overload is the correctly rounded "
                             "exact rational (every addition exact, no rescaling)"),
    "marginal_bonds_mean": _t(NUM, "mean number of marginal bonds per realisation: pushed "
                                   "toward tension while carrying zero force, so any dW > 0 "
                                   "opens them (exact ties of unit weights)"),
    "rearranged_sites_mean": _t(NUM, "mean number of sites whose configuration the overload "
                                     "changed (the rearrangement cascade)"),
    "rearranged_sites_sem": _t(NUM, "its standard error"),
    "rearranged_depth_mean": _t(NUM, "mean depth of the deepest rearranged site below the "
                                     "loaded one (rows; 0 without rearrangement)"),
    "rearranged_depth_sem": _t(NUM, "its standard error (rows)"),
    "rearranged_extent_mean": _t(NUM, "mean largest lateral offset of a rearranged site "
                                      "(columns; 0 without rearrangement)"),
    "rearranged_fraction": _t(NUM, "share of realisations where the overload rearranged sites"),
    "converged_samples": _t(INT, "realisations whose rearranged network ended compressive "
                                 "(the active-set solve converged for O_v > 0)"),
    "executor": _t(STR, "where the samples ran: auto, serial, processes, dask"),
    "seconds": _t(NUM, "wall time of this invocation (s)"),
}, ["width", "height", "ov", "overload", "samples", "seed", "critical_overload_median",
    "rearranged_fraction"], "Critical single-site overload and rearrangement cascades (§4.1).")

INFO = _command({
    "isostat_version": _t(STR, "version of the installed package"),
    "python": _t(STR, "Python version"),
    "python_implementation": _t(STR, "CPython, PyPy, ..."),
    "platform": _t(STR, "operating system and machine (platform.platform())"),
    "numpy": _t([STR, "null"], "NumPy version (null: not importable)"),
    "scipy": _t([STR, "null"], "SciPy version (null: not importable)"),
    "numba": _t(STR, "numba version"),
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
                     "description": "what backend 'auto' picks up to / above threshold_dof",
                     "properties": {
                         "small": _t(STR, "the direct back-end 'auto' uses up to threshold_dof "
                                          "degrees of freedom"),
                         "large": _t(STR, "the one it uses above"),
                         "threshold_dof": _t(INT, "degrees of freedom where the choice "
                                                  "changes")}},
    "dask": _t(BOOL, "whether dask.distributed is importable"),
    "dask_version": _t([STR, "null"], "dask version (null: not installed)"),
}, ["isostat_version", "python", "numba", "numba_threading_layer", "numba_num_threads",
    "kernel_cache_dir", "elastic_backends", "elastic_auto", "dask"],
    "Versions, numba threading and cache, optional back-ends.")

SWEEP = {"$schema": "https://json-schema.org/draft/2020-12/schema", "type": "object",
         "description": "A sweep over comma lists: one record per grid point.",
         "properties": {**ENVELOPE,
                        "sweep": {"type": "object", "required": ["axes", "points"],
                                  "description": "the grid that was run",
                                  "properties": {
                                      "axes": {"type": "object",
                                               "additionalProperties": {"type": "array"},
                                               "description": "swept parameter (its record "
                                                              "field name) -> its values, "
                                                              "in the order given"},
                                      "points": _t(INT, "grid points: the product of the "
                                                        "axes' lengths")}},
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
    lines += [f"| `{code}` | {_cell(text)} |" for code, text in WARNING_CODES.items()]
    lines += ["", "## Deprecated fields", "", "| field | command | successor | note |",
              "|---|---|---|---|"]
    lines += [f"| `{name}` | {cmd} | `{succ}` | {_cell(note)} |"
              for name, (cmd, succ, note) in DEPRECATED.items()]
    for command, schema in SCHEMAS.items():
        lines += ["", f"## `{command}`", "", schema.get("description", ""), "",
                  "| field | type | required | meaning |", "|---|---|---|---|"]
        lines += [f"| `{name}` | {_type_text(field)} | {'yes' if req else ''} | "
                  f"{_cell(field.get('description', ''))} |"
                  for name, field, req in fields(schema) if name.split(".")[0].split("[")[0]
                  not in ENVELOPE]
    return "\n".join(lines) + "\n"


def _cell(text: str) -> str:
    """A Markdown table cell: a ``|`` inside it (``|dy|``) escaped, or it ends the cell."""
    return text.replace("|", "\\|")


def fields(schema: dict, prefix: str = ""):
    """``(name, field schema, required)`` of every field of ``schema``, nested ones included.

    Names are dotted paths: ``heights[].theta`` for the fields of an array's items,
    ``fss.p_c`` for those of an object, ``thresholds_by_size.*`` for the values of a map
    (an object whose keys are data, ``additionalProperties``).
    """
    required = set(schema.get("required", ()))
    for name, field in schema.get("properties", {}).items():
        path = f"{prefix}{name}"
        yield path, field, name in required
        yield from _nested(field, path)


def _nested(field: dict, path: str):
    if "properties" in field:
        yield from fields(field, path + ".")
    items = field.get("items")
    if isinstance(items, dict) and "properties" in items:
        yield from fields(items, path + "[].")
    extra = field.get("additionalProperties")
    if isinstance(extra, dict) and "properties" in extra:
        yield from fields(extra, path + ".*.")


def undescribed(doc: dict, schema: dict | None = None) -> list[str]:
    """JSON pointers of the fields in ``doc`` that ``schema`` does not describe.

    A field is described when its name is among the ``properties`` of the object that
    holds it and that property has a non-empty ``description``; the keys of a map (an
    object with ``additionalProperties``) are data, not fields.  Array items are walked
    with ``items``.  ``schema`` defaults to the document's own (``schema_for(command)``);
    the points of a sweep document are walked with their command's schema.  Each missing
    field is reported once, at the pointer of its first occurrence.
    """
    is_sweep = isinstance(doc, dict) and "sweep" in doc and "points" in doc
    if schema is None:
        schema = SWEEP if is_sweep else schema_for(doc.get("command", ""), dim=doc.get("dim", 2))
    out: list[str] = []
    seen: set[str] = set()

    def missing(ptr: str, generic: str) -> None:
        if generic not in seen:
            seen.add(generic)
            out.append(ptr)

    def walk(obj, sch: dict, ptr: str, generic: str) -> None:
        if isinstance(obj, dict):
            props = sch.get("properties", {})
            extra = sch.get("additionalProperties")
            for key, value in obj.items():
                if key in props:
                    if not props[key].get("description"):
                        missing(f"{ptr}/{key}", f"{generic}/{key}")
                    walk(value, props[key], f"{ptr}/{key}", f"{generic}/{key}")
                elif isinstance(extra, dict):
                    walk(value, extra, f"{ptr}/{key}", generic + "/*")
                else:
                    missing(f"{ptr}/{key}", f"{generic}/{key}")
        elif isinstance(obj, list):
            items = sch.get("items")
            for i, value in enumerate(obj):
                walk(value, items if isinstance(items, dict) else {}, f"{ptr}/{i}",
                     generic + "/*")

    if is_sweep and schema is SWEEP:
        walk({k: v for k, v in doc.items() if k != "points"}, SWEEP, "", "")
        for k, rec in enumerate(doc["points"]):
            point = schema_for(doc.get("command", ""), dim=rec.get("dim", 2))
            walk(rec, point, f"/points/{k}", "/points/*")
    else:
        walk(doc, schema, "", "")
    return out
