"""Claims as data: what the paper says, what we measured, and the verdict computed from the numbers.

A figure's report (:class:`FigureReport`) is a list of :class:`Claim` records
and a paragraph made of :class:`Sentence` records.  Each claim holds

* ``paper`` — the paper's statement, in its words where possible;
* ``measured`` — the numbers (:class:`Measured`: value, error, number of
  realisations, unit);
* ``verdict`` — one of :data:`VERDICTS`, computed from those numbers by a
  *rule* (:class:`Judgement`, from :func:`within`, :func:`at_least`,
  :func:`at_most`, :func:`fraction_holds`, :func:`ordered`, :func:`all_of`,
  :func:`fits_line` or :func:`not_comparable`), never typed by hand;
* ``rule`` and ``reason`` — the rule in words with its thresholds, and why
  this verdict follows from these numbers;
* ``kind`` — what the row is (:data:`KINDS`): a claim of the paper, a check of
  our method, a check against the literature, or a check of our own.

The verdicts (:data:`VERDICTS`) and what each one means:

==================  ==========================================================
``yes``             the numbers support the claim beyond the rule's threshold
``partly``          the claim holds in part — at some of the measured cases
                    (heights, curves, sizes) and is undecided at the others —
                    or only within a stated, justified systematic error
``inconclusive``    the errors admit both the claim and its negation (e.g. a
                    slope of +0.0014 ± 0.0033 for "decreases")
``no``              the numbers contradict the claim beyond the threshold
``not comparable``  the claim lies outside what was measured (the paper's
                    window or sizes not reached, the quantity not defined);
                    the reason says why
==================  ==========================================================

A *universal* claim ("every bond", "at any height") is judged on every
measured case: :func:`fraction_holds` (every case must hold) or
:func:`all_of` (one "no" makes the claim "no").

A sentence of the paragraph that says whether a claim holds is made by
:func:`says` from the claim record, so it names the claim it speaks about
(``about``) and the verdict it asserts (``asserts``); :func:`contradictions`
lists every sentence whose asserted verdict is not its claim's, and every free
sentence (``about=None``) that uses agreement words.  The runner refuses to
write a report that contradicts itself, and a test runs that check for every
figure.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Literal

__all__ = ["VERDICTS", "KINDS", "Verdict", "Kind", "Measured", "Judgement", "Claim", "Sentence",
           "FigureReport", "within", "at_least", "at_most", "fraction_holds", "ordered",
           "not_comparable", "all_of", "fits_line", "says", "contradictions", "fmt_pm",
           "fmt_count"]

Verdict = Literal["yes", "partly", "inconclusive", "no", "not comparable"]
#: The fixed vocabulary of verdicts (meanings: the module docstring).
VERDICTS: tuple[str, ...] = ("yes", "partly", "inconclusive", "no", "not comparable")

Kind = Literal["paper claim", "method check", "literature check", "our check"]
#: What a row of the table is: the paper's claim; a check of our method (solver accuracy,
#: exactness, counts that must hold by construction); a check against another paper; a
#: check of our own that the paper does not make.
KINDS: tuple[str, ...] = ("paper claim", "method check", "literature check", "our check")

#: Default thresholds, in combined standard errors: a difference up to YES_SIGMA is
#: agreement, beyond NO_SIGMA disagreement, in between the errors do not decide
#: ("inconclusive").
YES_SIGMA = 2.0
NO_SIGMA = 3.0


def fmt_pm(value: float, err: float, digits: int = 2) -> str:
    """``"0.98 ± 0.02"`` (or just the value when the error is not finite; "n/a" for no value)."""
    if value is None or not math.isfinite(value):
        return "n/a"
    if err is None or not math.isfinite(err):
        return f"{value:.{digits}f}"
    return f"{value:.{digits}f} ± {err:.{digits}f}"


def fmt_count(value) -> str:
    """An exact count as an integer (``"1784"``); "n/a" when not finite."""
    if value is None or not math.isfinite(float(value)):
        return "n/a"
    return str(int(round(float(value))))


def _fmt_num(value: float, digits: int) -> str:
    if value is None or not math.isfinite(value):
        return "n/a"
    if digits == 0:
        # digits=0 marks a count: an integer as an integer ("1784", not "2e+03")
        return fmt_count(value) if value == round(value) and abs(value) < 1e15 else f"{value:.3g}"
    if value != 0 and (abs(value) >= 10 ** (digits + 3) or abs(value) < 10 ** -digits):
        return f"{value:.{digits}e}"
    return f"{value:.{digits}f}"


@dataclass(frozen=True)
class Measured:
    """One measured number of a claim.

    Attributes
    ----------
    name : str
        What it is, e.g. ``"θ (h = 400)"``.
    value : float
    error : float
        One standard error (``nan``: none stated, e.g. an exact count).
    samples : int or None
        Independent realisations behind the value (``None``: not an ensemble
        quantity, e.g. a single constructed network).
    unit : str
    digits : int
        Decimals shown in text.
    """

    name: str
    value: float
    error: float = math.nan
    samples: int | None = None
    unit: str = ""
    digits: int = 3

    def __post_init__(self):
        object.__setattr__(self, "value", float(self.value))
        object.__setattr__(self, "error", float(self.error))
        if self.samples is not None:
            object.__setattr__(self, "samples", int(self.samples))

    @property
    def text(self) -> str:
        """``"θ = 0.872 ± 0.014 (n = 40)"``."""
        v = _fmt_num(self.value, self.digits)
        if math.isfinite(self.value) and math.isfinite(self.error):
            v += f" ± {_fmt_num(self.error, self.digits)}"
        unit = f" {self.unit}" if self.unit else ""
        n = f" (n = {self.samples})" if self.samples is not None else ""
        return f"{self.name} = {v}{unit}{n}"

    def to_dict(self) -> dict:
        return {"name": self.name, "value": _json_float(self.value),
                "error": _json_float(self.error), "samples": self.samples, "unit": self.unit}


def _json_float(x: float):
    return x if math.isfinite(x) else None


@dataclass(frozen=True)
class Judgement:
    """A verdict, the rule that produced it (in words, with thresholds) and the reason."""

    verdict: str
    rule: str
    reason: str

    def __post_init__(self):
        if self.verdict not in VERDICTS:
            raise ValueError(f"verdict must be one of {VERDICTS}, got {self.verdict!r}")


def _sigma(*errors: float) -> float:
    return math.sqrt(sum(e * e for e in errors if e is not None and math.isfinite(e)))


def within(value: float, error: float, target: float, *, target_error: float = 0.0,
           systematic: float = 0.0, yes: float = YES_SIGMA, no: float = NO_SIGMA,
           digits: int = 3) -> Judgement:
    """Is ``value ± error`` equal to ``target ± target_error``?

    ``σ_stat = sqrt(error² + target_error²)`` and, with a systematic error,
    ``σ = sqrt(σ_stat² + systematic²)``.  The difference ``d = |value - target|``:

    * ``d ≤ yes·σ_stat`` — "yes";
    * ``d ≤ yes·σ`` (only with a systematic) — "partly": the claim holds only
      within the systematic error (which the caller must state and justify);
    * ``d ≤ no·σ`` — "inconclusive": neither agreement nor disagreement is
      established;
    * beyond — "no".

    A value or error that is not finite is "not comparable" (nothing was
    measured that could agree or disagree).
    """
    systematic = systematic if systematic is not None and math.isfinite(systematic) else 0.0
    rule = (f"|measured − claimed| ≤ {yes:g}σ_stat: yes"
            + (f", ≤ {yes:g}σ: partly (only within the systematic)" if systematic else "")
            + f", ≤ {no:g}σ: inconclusive, else no (σ_stat: the statistical error"
            + (" and the claimed value's error" if target_error else "")
            + (f"; σ adds a systematic {_fmt_num(systematic, digits)} in quadrature"
               if systematic else "; σ = σ_stat") + ")")
    if not (math.isfinite(value) and math.isfinite(error) and math.isfinite(target)):
        return Judgement("not comparable", rule, "no finite measurement with an error")
    s_stat = _sigma(error, target_error)
    s = _sigma(error, target_error, systematic)
    d = abs(value - target)
    if s == 0:
        verdict = "yes" if d == 0 else "no"
        return Judgement(verdict, rule, f"exact values differ by {d:g}" if d else "equal")
    if d <= yes * s_stat:
        verdict = "yes"
    elif systematic and d <= yes * s:
        verdict = "partly"
    elif d <= no * s:
        verdict = "inconclusive"
    else:
        verdict = "no"
    def k(x):
        # one decimal, two where one would round onto a threshold (2.04σ is not "2.0σ")
        return f"{x:.2f}" if round(x, 1) in (yes, no) and x not in (yes, no) else f"{x:.1f}"

    reason = (f"{_fmt_num(value, digits)} vs {_fmt_num(target, digits)}: "
              + (f"{k(d / s_stat)}σ_stat apart (σ_stat = {_fmt_num(s_stat, digits)}), "
                 if systematic and s_stat > 0 else "")
              + f"{k(d / s)}σ apart (σ = {_fmt_num(s, digits)})")
    return Judgement(verdict, rule, reason)


def at_least(value: float, error: float, bound: float, *, yes: float = YES_SIGMA,
             digits: int = 3) -> Judgement:
    """Is the claim "value ≥ bound" supported?

    "yes" when ``value - yes·error ≥ bound``, "no" when ``value + yes·error <
    bound``, "inconclusive" in between (the error admits both the claim and its
    negation).  An error of 0 (an exact count) decides by the value alone.
    """
    return _one_sided(value, error, bound, yes, digits, sign=+1)


def at_most(value: float, error: float, bound: float, *, yes: float = YES_SIGMA,
            digits: int = 3) -> Judgement:
    """Is the claim "value ≤ bound" supported? (mirror of :func:`at_least`)."""
    return _one_sided(value, error, bound, yes, digits, sign=-1)


def _one_sided(value, error, bound, yes, digits, sign) -> Judgement:
    op = "≥" if sign > 0 else "≤"
    rule = (f"claim: value {op} {_fmt_num(bound, digits)}; yes if it holds by more than "
            f"{yes:g}σ, no if it fails by more than {yes:g}σ, inconclusive in between")
    if not math.isfinite(value):
        return Judgement("not comparable", rule, "no finite measurement")
    e = error if math.isfinite(error) else 0.0
    margin = sign * (value - bound)
    if margin - yes * e >= 0:
        verdict = "yes"
    elif margin + yes * e < 0:
        verdict = "no"
    else:
        verdict = "inconclusive"
    return Judgement(verdict, rule, f"{_fmt_num(value, digits)} ± {_fmt_num(e, digits)} vs "
                                    f"bound {_fmt_num(bound, digits)}")


def fraction_holds(holding: int, total: int, *, yes: float = 1.0, partly: float | None = None,
                   what: str = "cases", otherwise: str = "no") -> Judgement:
    """The fraction of cases where a claim holds.

    A *universal* claim ("every bond", "only compressive forces") is the
    default: "yes" when it holds in at least ``yes`` of the cases (default: all
    of them), "no" otherwise — 97 % of the bonds is not "every bond".  Give
    ``partly`` only for a claim that may hold in part (e.g. "curves saturate",
    where a curve not yet saturated is undecided, not a counterexample):
    "partly" when at least that fraction holds.  Below, the verdict is
    ``otherwise`` ("no"; "inconclusive" where a case that does not hold is
    undecided rather than a counterexample).  "not comparable" with no cases.
    """
    if otherwise not in ("no", "inconclusive"):
        raise ValueError(f"otherwise must be 'no' or 'inconclusive', got {otherwise!r}")
    rule = (f"fraction of {what} where it holds: ≥ {yes:g}: yes, "
            + (f"≥ {partly:g}: partly, else {otherwise}" if partly is not None else
               f"else {otherwise}" + (" (a claim for every case)" if otherwise == "no" else "")))
    if total <= 0:
        return Judgement("not comparable", rule, f"no {what}")
    f = holding / total
    verdict = ("yes" if f >= yes else
               "partly" if partly is not None and f >= partly else otherwise)
    return Judgement(verdict, rule, f"holds in {fmt_count(holding)} of {fmt_count(total)} {what} "
                                    f"({100 * f:.2f} %)")


def ordered(values, errors, *, increasing: bool = True, yes: float = YES_SIGMA,
            labels=None) -> Judgement:
    """A claimed ordering ``values[0] < values[1] < ...`` (or decreasing).

    Each consecutive step is "resolved" when it goes the claimed way by more than
    ``yes`` combined errors, "reversed" when it goes the other way by more than
    that, "equal" when two exact values are equal, "unresolved" otherwise.  Verdict: "yes" when every step is resolved, "no" when any step is
    reversed, "partly" when some steps are resolved and the others unresolved,
    "inconclusive" when no step is resolved.
    """
    vals = [float(v) for v in values]
    errs = [float(e) if math.isfinite(e) else 0.0 for e in errors]
    labels = list(labels) if labels is not None else [str(k) for k in range(len(vals))]
    rule = (f"claimed {'increasing' if increasing else 'decreasing'} order; yes if every step "
            f"goes that way by > {yes:g}σ, no if any goes the other way by > {yes:g}σ, "
            f"inconclusive if none is resolved, partly otherwise (an equal step of exact "
            f"values counts as unresolved)")
    if len(vals) < 2 or not all(math.isfinite(v) for v in vals):
        return Judgement("not comparable", rule, "fewer than two finite values")
    sign = 1.0 if increasing else -1.0
    steps = []
    for k in range(len(vals) - 1):
        d = sign * (vals[k + 1] - vals[k])
        s = _sigma(errs[k], errs[k + 1])
        steps.append("resolved" if d > yes * s else ("reversed" if d < -yes * s else
                                                     "equal" if d == 0 and s == 0 else
                                                     "unresolved"))
    verdict = ("no" if "reversed" in steps else "yes" if all(s == "resolved" for s in steps)
               else "partly" if "resolved" in steps else "inconclusive")

    def pm(k):
        return f"{vals[k]:.4g}" + (f" ± {errs[k]:.2g}" if errs[k] else "")

    detail = ", ".join(f"{labels[k]}→{labels[k + 1]}: {st} ({pm(k)} → {pm(k + 1)})"
                       for k, st in enumerate(steps))
    return Judgement(verdict, rule, detail)


def not_comparable(reason: str, rule: str = "the measurement cannot test the claim") -> Judgement:
    """A claim our data cannot test (say why: size out of reach, quantity not defined, ...)."""
    return Judgement("not comparable", rule, reason)


@dataclass(frozen=True)
class Claim:
    """One of the paper's claims, our measurement of it and the verdict.

    Attributes
    ----------
    claim_id : str
        Short stable key within the figure (``"theta"``, ``"zero_weight"``).
    paper : str
        The paper's statement.
    measured : tuple of Measured
    verdict : str
        One of :data:`VERDICTS`.
    rule : str
        How the verdict follows from the numbers (thresholds included).
    reason : str
        This verdict's reason, with the numbers.
    kind : str
        What the row is, one of :data:`KINDS` (default ``"paper claim"``; then
        ``paper`` is the paper's statement).
    """

    claim_id: str
    paper: str
    measured: tuple
    verdict: str
    rule: str
    reason: str
    kind: str = "paper claim"

    def __post_init__(self):
        if self.verdict not in VERDICTS:
            raise ValueError(f"claim {self.claim_id!r}: verdict must be one of {VERDICTS}, "
                             f"got {self.verdict!r}")
        if self.kind not in KINDS:
            raise ValueError(f"claim {self.claim_id!r}: kind must be one of {KINDS}, "
                             f"got {self.kind!r}")
        if not re.fullmatch(r"[A-Za-z0-9_.\-]+", self.claim_id):
            raise ValueError(f"claim_id must be a short key of letters, digits, _.-; "
                             f"got {self.claim_id!r}")
        object.__setattr__(self, "measured", tuple(self.measured))

    @classmethod
    def judged(cls, claim_id: str, paper: str, measured, judgement: Judgement, *,
               kind: str = "paper claim") -> "Claim":
        """The claim with the verdict, rule and reason of ``judgement``."""
        return cls(claim_id, paper, tuple(measured), judgement.verdict, judgement.rule,
                   judgement.reason, kind)

    @property
    def measurement(self) -> str:
        """The measured numbers as one line of text."""
        return "; ".join(m.text for m in self.measured)

    @property
    def samples(self) -> list[int]:
        """Realisation counts behind the measured numbers (distinct, in order)."""
        out = []
        for m in self.measured:
            if m.samples is not None and m.samples not in out:
                out.append(m.samples)
        return out

    def to_dict(self) -> dict:
        return {"claim_id": self.claim_id, "kind": self.kind, "paper": self.paper,
                "measured": [m.to_dict() for m in self.measured], "verdict": self.verdict,
                "rule": self.rule, "reason": self.reason}


@dataclass(frozen=True)
class Sentence:
    """One sentence of a figure's paragraph.

    ``about`` names the claim the sentence says holds or fails, and ``asserts``
    the verdict it states; a sentence that interprets without judging a claim
    has neither.
    """

    text: str
    about: str | None = None
    asserts: str | None = None

    def __post_init__(self):
        if (self.about is None) != (self.asserts is None):
            raise ValueError("a Sentence names both the claim it is about and the verdict it "
                             "asserts, or neither")
        if self.asserts is not None and self.asserts not in VERDICTS:
            raise ValueError(f"asserts must be one of {VERDICTS}, got {self.asserts!r}")


def says(claim: Claim, **text_by_verdict: str) -> Sentence:
    """The sentence for ``claim``'s verdict, chosen from texts keyed by verdict.

    Keys are the verdicts with ``_`` for the space (``yes``, ``partly``,
    ``inconclusive``, ``no``, ``not_comparable``), *every one of them* (a
    paragraph must have a sentence for every verdict its numbers can produce; an
    empty text says nothing).  The text may use ``{measurement}``, ``{reason}``
    and ``{name}`` / ``{value}`` / ``{error}`` / ``{samples}`` of the first
    measured number; any other ``{...}`` left in the text is an error.

    >>> c = Claim("z", "z = 4", (Measured("z", 4.01, 0.02, 10),), "yes", "r", "ok")
    >>> says(c, yes="z is {value:.2f} as claimed.", partly="", inconclusive="",
    ...      no="z differs.", not_comparable="").text
    'z is 4.01 as claimed.'
    """
    keys = {v.replace(" ", "_") for v in VERDICTS}
    missing = sorted(keys - set(text_by_verdict))
    unknown = sorted(set(text_by_verdict) - keys)
    if missing or unknown:
        raise ValueError(f"says() for claim {claim.claim_id!r}: "
                         + (f"no text for verdict(s) {missing} " if missing else "")
                         + (f"unknown verdict key(s) {unknown} " if unknown else "")
                         + f"(give one text for each of {sorted(keys)})")
    key = claim.verdict.replace(" ", "_")
    first = claim.measured[0] if claim.measured else Measured("", math.nan)
    template = text_by_verdict[key]
    try:
        text = template.format(measurement=claim.measurement, reason=claim.reason,
                               name=first.name, value=first.value, error=first.error,
                               samples=first.samples)
    except (KeyError, IndexError) as exc:
        raise ValueError(f"says() for claim {claim.claim_id!r}: the {key} text uses an unknown "
                         f"field {exc}: {template!r}") from None
    return Sentence(text, about=claim.claim_id, asserts=claim.verdict)


@dataclass(frozen=True)
class FigureReport:
    """A figure's comparison with the paper.

    Attributes
    ----------
    number : int
    title : str
    claims : tuple of Claim
        The table, one row per claim.
    sentences : tuple of Sentence
        The paragraph.
    numbers : dict
        Every measured number worth keeping, by name (finite floats or None).
    samples : dict
        Realisation counts of the figure's ensembles, e.g. ``{"realisations per
        height": 60}`` — printed with the table and on the figure.
    """

    number: int
    title: str
    claims: tuple
    sentences: tuple
    numbers: dict = field(default_factory=dict)
    samples: dict = field(default_factory=dict)

    def __post_init__(self):
        object.__setattr__(self, "claims", tuple(self.claims))
        object.__setattr__(self, "sentences", tuple(self.sentences))
        ids = [c.claim_id for c in self.claims]
        if len(set(ids)) != len(ids):
            raise ValueError(f"figure {self.number}: duplicate claim ids {ids}")

    @property
    def paragraph(self) -> str:
        return " ".join(s.text.strip() for s in self.sentences if s.text.strip())

    def claim(self, claim_id: str) -> Claim:
        for c in self.claims:
            if c.claim_id == claim_id:
                return c
        raise KeyError(f"figure {self.number} has no claim {claim_id!r}")

    def to_dict(self) -> dict:
        return {"number": self.number, "title": self.title,
                "claims": [c.to_dict() for c in self.claims], "paragraph": self.paragraph,
                "sentences": [s.__dict__ for s in self.sentences], "numbers": self.numbers,
                "samples": self.samples}


#: Words that state agreement or disagreement: a free sentence (one that names no
#: claim) must not use them — a judgement belongs to a claim and its verdict.
JUDGEMENT_WORDS = re.compile(
    r"\b(agree\w*|disagree\w*|consistent|inconsistent|confirm\w*|contradict\w*|"
    r"reproduce[sd]?|as (?:the paper|claimed)|holds?|fails?|within (?:the |our )?errors?|"
    r"(?:above|below) the paper|inconclusive|undecided|matches|as (?:\w+ )*implies)\b",
    re.IGNORECASE)

#: Words that state that a claim agrees or disagrees (a subset of JUDGEMENT_WORDS): a
#: sentence about an "inconclusive" or "not comparable" claim must not use them.
AGREEMENT_WORDS = re.compile(
    r"\b(agree\w*|disagree\w*|consistent|inconsistent|confirm\w*|contradict\w*|"
    r"as (?:the paper|claimed)|matches)\b", re.IGNORECASE)

#: Template text left unfilled: ``{reason}``, ``{value:.3f}`` (a field name in braces).
UNFILLED = re.compile(r"\{[A-Za-z_][A-Za-z0-9_]*(?:[:!][^{}]*)?\}")


def contradictions(report: FigureReport) -> list[str]:
    """Every way ``report``'s paragraph contradicts its table ([] when none).

    * a sentence about a claim the table does not have;
    * a sentence asserting a verdict other than its claim's;
    * a free sentence (``about=None``) that uses agreement words
      (:data:`JUDGEMENT_WORDS`): such a judgement must be tied to a claim;
    * a sentence about a claim whose verdict is "inconclusive" or "not
      comparable" that still uses agreement words: a claim the numbers do not
      decide is not said to agree or disagree;
    * template text left unfilled (:data:`UNFILLED`, e.g. ``{reason}``) in any
      sentence or claim text.
    """
    by_id = {c.claim_id: c for c in report.claims}
    out = []
    for c in report.claims:
        for what, text in (("claim", c.paper), ("rule", c.rule), ("reason", c.reason),
                           ("measurement", c.measurement)):
            m = UNFILLED.search(text)
            if m:
                out.append(f"figure {report.number}: claim {c.claim_id!r} has unfilled template "
                           f"text {m.group(0)!r} in its {what}: {text!r}")
    for s in report.sentences:
        m = UNFILLED.search(s.text)
        if m:
            out.append(f"figure {report.number}: unfilled template text {m.group(0)!r}: "
                       f"{s.text!r}")
        if s.about is not None:
            c = by_id.get(s.about)
            if c is None:
                out.append(f"figure {report.number}: sentence about unknown claim {s.about!r}: "
                           f"{s.text!r}")
            elif s.asserts != c.verdict:
                out.append(f"figure {report.number}: sentence asserts {s.asserts!r} but claim "
                           f"{s.about!r} is {c.verdict!r}: {s.text!r}")
            elif c.verdict in ("inconclusive", "not comparable"):
                m = AGREEMENT_WORDS.search(s.text)
                if m:
                    out.append(f"figure {report.number}: sentence about {c.verdict} claim "
                               f"{s.about!r} says it agrees or not ({m.group(0)!r}): {s.text!r}")
        else:
            m = JUDGEMENT_WORDS.search(s.text)
            if m:
                out.append(f"figure {report.number}: free sentence judges ({m.group(0)!r}) "
                           f"without naming a claim: {s.text!r}")
    return out


def all_of(judgements, labels=None, *, what: str = "cases") -> Judgement:
    """One verdict for a claim made of several tested cases (e.g. one per system size).

    The claim is meant for every case ("at any height"), so every case counts:
    "no" when any case is "no"; "yes" when every case is "yes"; "not
    comparable" when none is comparable; "inconclusive" when no case is "yes"
    or "partly" (the comparable ones all undecided); "partly" otherwise (it
    holds at some cases and is undecided or untestable at the others).  The
    reason lists each case's verdict and reason.
    """
    judgements = list(judgements)
    labels = list(labels) if labels is not None else [str(k) for k in range(len(judgements))]
    if len(labels) != len(judgements):
        raise ValueError(f"all_of: {len(labels)} labels for {len(judgements)} judgements")
    rule = (f"every one of the {what} tested by: {judgements[0].rule if judgements else '—'}; "
            f"no if any says no, yes if all say yes, inconclusive if none says yes or partly, "
            f"partly otherwise")
    verdicts = [j.verdict for j in judgements]
    comparable = [v for v in verdicts if v != "not comparable"]
    if not comparable:
        verdict = "not comparable"
    elif "no" in comparable:
        verdict = "no"
    elif len(comparable) == len(verdicts) and all(v == "yes" for v in verdicts):
        verdict = "yes"
    elif not any(v in ("yes", "partly") for v in comparable):
        verdict = "inconclusive"
    else:
        verdict = "partly"
    reason = "; ".join(f"{lab}: {j.verdict} ({j.reason})" for lab, j in zip(labels, judgements))
    return Judgement(verdict, rule, reason or f"no {what}")


#: p-value thresholds of :func:`fits_line`: a straight line is acceptable ("yes") when
#: its chi-square has p ≥ FIT_YES_P, rejected ("no") when p < FIT_NO_P, and the test does
#: not decide ("inconclusive") in between.
FIT_YES_P = 0.05
FIT_NO_P = 0.001


def fits_line(chi2_dof: float, dof: int, *, yes_p: float = FIT_YES_P,
              no_p: float = FIT_NO_P) -> Judgement:
    """Does a fitted law (e.g. ``log D_y ∝ H``) describe the points within their errors?

    ``p`` is the chi-square survival probability of ``chi2_dof · dof`` with
    ``dof`` degrees of freedom: "yes" for ``p ≥ yes_p``, "inconclusive" for
    ``p ≥ no_p``, "no" below; "not comparable" without a degree of freedom (two
    points always fit a line).
    """
    rule = (f"χ² test of the fit: p ≥ {yes_p:g}: yes, p ≥ {no_p:g}: inconclusive, else no")
    if not (dof >= 1 and math.isfinite(chi2_dof)):
        return Judgement("not comparable", rule, "no degree of freedom left to test the form")
    from scipy.special import gammaincc

    p = float(gammaincc(dof / 2.0, chi2_dof * dof / 2.0))
    verdict = "yes" if p >= yes_p else ("inconclusive" if p >= no_p else "no")
    return Judgement(verdict, rule, f"χ²/dof = {chi2_dof:.2f} with {dof} dof: p = {p:.2g}")
