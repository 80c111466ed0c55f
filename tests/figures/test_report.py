"""The report above the figures: claims consistency for every figure, report files, resume."""

import json
import math
import re

import pytest

import isostat.ensemble.engine as ens
import isostat.ensemble.executors as executors
from isostat.figures import claims
from isostat.figures.runner import ReportContradiction, figure_modules, run_reproduce, write_report

ALL = tuple(range(1, 15))


@pytest.mark.parametrize("number", ALL)
def test_every_paragraph_agrees_with_its_table(reproduce_test_run, number):
    _, reports = reproduce_test_run
    rep = reports[number]
    assert isinstance(rep, claims.FigureReport), type(rep).__name__
    assert claims.contradictions(rep) == []
    assert rep.claims, "a claims report has claim records"
    assert rep.samples, "the realisation counts of the figure's ensembles are stated"
    for c in rep.claims:
        assert c.verdict in claims.VERDICTS and c.rule and c.reason, c.claim_id


def test_registry_is_explicit_and_complete():
    mods = figure_modules()
    assert list(mods) == list(ALL)
    for number, mod in mods.items():
        assert mod.NUMBER == number and mod.NAME and mod.TITLE
        src = open(mod.__file__).read()
        assert "importlib" not in src
        # The runner sits above the figures: they never import it (not even lazily).
        assert "isostat.figures.runner" not in src, f"figure {number} imports the runner"


@pytest.mark.parametrize("number", ALL)
def test_presets_carry_no_engine_settings(number):
    for name, params in figure_modules()[number].PRESETS.items():
        assert not {"executor", "workers", "scheduler"} & set(params), (number, name)


# --------------------------------------------------------------------------- report files


def test_report_html_has_summary_contents_and_linked_images(reproduce_test_run):
    out, reports = reproduce_test_run
    page = (out / "report.html").read_text()
    top = page.index("<h2>Verdicts</h2>")
    assert top < page.index("<h2>Contents</h2>") < page.index("<section")
    for number, rep in reports.items():
        name = figure_modules()[number].NAME
        rel = f"fig{number:02d}_{name}/figure.png"
        assert f"<section id='fig{number:02d}'>" in page
        assert f"<a href='{rel}'" in page and (out / rel).exists()
        assert f"href='#fig{number:02d}'>Figure {number}: " in page       # contents entry
        if isinstance(rep, claims.FigureReport):
            for c in rep.claims:       # a summary row per claim, its verdict coloured
                assert re.search(r"<td class='v' style='background:#[0-9a-f]{6}'>"
                                 + re.escape(c.verdict) + "</td>", page)
    # figures get the page width, not a 60em text column
    assert "figure img{display:block;width:auto;max-width:100%" in page
    assert "max-width:60em" not in page


def test_report_json_holds_every_claim_record(reproduce_test_run):
    out, reports = reproduce_test_run
    data = json.loads((out / "report.json").read_text())
    for number, rep in reports.items():
        entry = data[str(number)]
        assert {"title", "numbers", "rows", "samples", "preset", "figure"} <= set(entry)
        if isinstance(rep, claims.FigureReport):
            assert entry["claims"] == json.loads(json.dumps([c.to_dict() for c in rep.claims]))
            assert entry["samples"] == rep.samples


def test_report_md_has_summary_and_sample_columns(reproduce_test_run):
    out, reports = reproduce_test_run
    md = (out / "report.md").read_text()
    assert md.index("## Verdicts") < md.index("## Contents") < md.index("## Figure 1:")
    for number, rep in reports.items():
        if isinstance(rep, claims.FigureReport):
            for c in rep.claims:
                assert f"| {', '.join(map(str, c.samples)) or '—'} | **{c.verdict}** |" in md


def test_a_contradicting_paragraph_is_refused(tmp_path, monkeypatch, reproduce_test_run):
    mod = figure_modules()[4]
    real = mod.report

    def lying(workdir):
        rep = real(workdir)
        c = rep.claims[0]
        other = next(v for v in claims.VERDICTS if v != c.verdict)
        bad = claims.Sentence("The paper is right.", about=c.claim_id, asserts=other)
        return claims.FigureReport(rep.number, rep.title, rep.claims, rep.sentences + (bad,),
                                   rep.numbers, rep.samples)

    monkeypatch.setattr(mod, "report", lying)
    with pytest.raises(ReportContradiction, match=r"figure 4: the paragraph contradicts"):
        run_reproduce(tmp_path, figures=[4], preset="test")
    assert not (tmp_path / "report.html").exists()


def test_write_report_renders_claim_records(tmp_path):
    m = claims.Measured("x", 1.0, 0.1, 12)
    c = claims.Claim.judged("x", "x = 1", (m,), claims.within(1.0, 0.1, 1.0))
    new = claims.FigureReport(3, "new", (c,), (claims.says(c, yes="x is 1.", partly="",
                                                           inconclusive="", no="",
                                                           not_comparable=""),),
                              {"x": 1.0}, {"realisations": 12})
    write_report(tmp_path, [new], "test")
    md = (tmp_path / "report.md").read_text()
    assert "| paper claim | x = 1 | x = 1.000 ± 0.100 (n = 12) | 12 | **yes** |" in md
    page = (tmp_path / "report.html").read_text()
    assert "background:#c8e6c9'>yes</td>" in page
    data = json.loads((tmp_path / "report.json").read_text())
    assert data["3"]["rows"][0]["verdict"] == "yes"
    assert data["3"]["claims"][0]["measured"][0]["samples"] == 12


def test_the_runner_refuses_an_old_style_report():
    from isostat.figures.runner import check_report

    with pytest.raises(TypeError, match="claims.FigureReport"):
        check_report(object())


# --------------------------------------------------------------------------- runner behaviour


def test_dask_and_scheduler_are_mutually_exclusive(tmp_path):
    with pytest.raises(ValueError, match="mutually exclusive"):
        run_reproduce(tmp_path, figures=[4], preset="test", dask=True, scheduler="tcp://x:1")
    assert not any(tmp_path.iterdir())


def test_the_runner_engine_reaches_every_figure(tmp_path, monkeypatch):
    """`reproduce --workers N`: one engine, and every ensemble of every figure runs on it."""
    seen = []
    real = ens.run_ensemble

    real_batch = ens.run_ensembles

    def spy(task, samples, seed=0, **kw):
        seen.append((task.name, ens.active_engine(), kw.get("executor", "auto")))
        return real(task, samples, seed, **kw)

    def spy_batch(jobs, **kw):                          # run_ensembles: one entry per job
        jobs = list(jobs)
        for job in jobs:
            executor = "auto" if job.options is None else job.options.executor
            seen.append((job.task.name, ens.active_engine(), executor))
        return real_batch(jobs, **kw)

    for module in figure_modules().values():           # each figure imports them by name
        if hasattr(module, "run_ensemble"):
            monkeypatch.setattr(module, "run_ensemble", spy)
        if hasattr(module, "run_ensembles"):
            monkeypatch.setattr(module, "run_ensembles", spy_batch)
    run_reproduce(tmp_path, figures=[3, 4], preset="test", workers=1)
    assert seen
    engines = {id(e) for _, e, _ in seen}
    assert len(engines) == 1 and seen[0][1] is not None and seen[0][1].workers == 1
    assert {x for _, _, x in seen} == {"auto"}          # no figure picks its own executor


def _report_entries(out, numbers):
    data = json.loads((out / "report.json").read_text())
    return {n: {k: data[str(n)][k] for k in ("claims", "numbers", "samples", "rows")}
            for n in numbers}


class _Killed(BaseException):
    """Stands for SIGKILL: nothing after it runs (not even ``except Exception``)."""


def test_a_killed_reproduce_resumes_every_figures_work(tmp_path, monkeypatch,
                                                      reproduce_test_run):
    """Killed after a few blocks: the next run reuses them and ends with the same report."""
    figs = [3, 4]
    calls = []
    real = ens._run_block
    kill_after = 3      # blocks: figure 3's test preset has more (one per H and O_v at least)

    def dying(task, seed, start, stop, threads=None):
        if len(calls) == kill_after:
            raise _Killed()
        calls.append((task.name, start))
        return real(task, seed, start, stop, threads)

    # every executor path (this process, the adaptive choice, the pool) runs blocks by this name
    monkeypatch.setattr(ens, "_run_block", dying)
    monkeypatch.setattr(executors, "_run_block", dying)
    with pytest.raises(_Killed):
        run_reproduce(tmp_path, figures=figs, preset="test", workers=1)
    stored = sorted(tmp_path.glob("fig03_*/runs/*/blocks/block_*.npz"))
    assert len(stored) == kill_after
    assert not (tmp_path / "fig03_susceptibility" / "params.json").exists()

    computed = []

    def counting(task, seed, start, stop, threads=None):
        computed.append((task.name, start))
        return real(task, seed, start, stop, threads)

    monkeypatch.setattr(ens, "_run_block", counting)
    monkeypatch.setattr(executors, "_run_block", counting)
    run_reproduce(tmp_path, figures=figs, preset="test", workers=1)
    full, _ = reproduce_test_run
    total = len(list(full.glob("fig0[34]_*/runs/*/blocks/block_*.npz")))
    assert len(computed) == total - kill_after        # the stored blocks were not redone
    assert _report_entries(tmp_path, figs) == _report_entries(full, figs)


def test_reproduce_fig_updates_that_figure_and_keeps_the_rest(tmp_path, reproduce_test_run):
    import shutil

    full, _ = reproduce_test_run
    shutil.copytree(full / "fig03_susceptibility", tmp_path / "fig03_susceptibility")
    run_reproduce(tmp_path, figures=[4], preset="test")
    before = json.loads((tmp_path / "report.json").read_text())
    kept = tmp_path / "fig03_susceptibility"
    mtimes = {p.name: p.stat().st_mtime_ns for p in kept.iterdir() if p.is_file()}
    png4 = (tmp_path / "fig04_divergence" / "figure.png").stat().st_mtime_ns
    run_reproduce(tmp_path, figures=[4], preset="test", force=True)
    after = json.loads((tmp_path / "report.json").read_text())
    assert set(after) == {"3", "4"}
    assert after["3"] == before["3"] and after["4"]["claims"] == before["4"]["claims"]
    assert {p.name: p.stat().st_mtime_ns for p in kept.iterdir() if p.is_file()} == mtimes
    assert (tmp_path / "fig04_divergence" / "figure.png").stat().st_mtime_ns != png4
    page = (tmp_path / "report.html").read_text()
    assert "<section id='fig03'>" in page and "<section id='fig04'>" in page


@pytest.mark.slow
def test_sigkilled_reproduce_resumes_to_the_uninterrupted_report(tmp_path):
    """A real SIGKILL of a `reproduce` process mid-ensemble, then the same command again."""
    import os
    import signal
    import subprocess
    import sys
    import time

    code = ("import sys; from isostat.figures.runner import run_reproduce; "
            "run_reproduce(sys.argv[1], figures=[4, 11], preset='quick', workers=1)")
    killed = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-c", code, str(killed)])
    deadline = time.time() + 300
    while time.time() < deadline and proc.poll() is None:
        # H = 400: figure 4's last ensemble with several blocks (the cheaper heights' samples
        # share one block each, isostat.ensemble.task.block_size_for)
        if len(list(killed.glob("fig04_*/runs/H400/blocks/block_*.npz"))) >= 2:
            break
        time.sleep(0.02)
    assert proc.poll() is None, "finished before it could be killed"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert not (killed / "report.json").exists()
    blocks_before = {p: p.stat().st_mtime_ns
                     for p in killed.glob("fig04_*/runs/*/blocks/block_*.npz")}
    subprocess.run([sys.executable, "-c", code, str(killed)], check=True)
    for p, t in blocks_before.items():
        assert p.stat().st_mtime_ns == t, f"{p} was recomputed"
    fresh = tmp_path / "fresh"
    subprocess.run([sys.executable, "-c", code, str(fresh)], check=True)
    assert _report_entries(killed, [4, 11]) == _report_entries(fresh, [4, 11])


def test_figure4_legend_and_table_quote_one_fit(reproduce_test_run, monkeypatch):
    """The legend and the table used to give different slope errors for one fit."""
    from isostat.figures import divergence

    out, reports = reproduce_test_run
    legends = []

    def capture(fig, workdir):
        for ax in fig.axes:
            leg = ax.get_legend()
            if leg is not None:
                legends.extend(t.get_text() for t in leg.get_texts())
        import matplotlib.pyplot as plt

        plt.close(fig)

    monkeypatch.setattr(divergence, "save_figure", capture)     # the name the figure calls
    divergence.plot(out / "fig04_divergence")
    rep = reports[4]
    slope = rep.claim("exponential_growth").measured[0]
    quoted = [t for t in legends if "slope" in t]
    assert len(quoted) == 2
    assert f"{slope.value:.4f} ± {slope.error:.4f}" in quoted[0]
    typical = rep.claim("typical_rate").measured[1]
    assert f"{typical.value:.4f} ± {typical.error:.4f}" in quoted[1]


def test_figure3_states_its_sample_count_on_the_figure_and_table(reproduce_test_run):
    out, reports = reproduce_test_run
    rep = reports[3]
    n = json.loads((out / "fig03_susceptibility" / "data.json").read_text())["samples"]
    assert rep.samples["realisations per point"] == n
    assert all(c.samples for c in rep.claims)
    for cid in ("rise", "faster_for_larger_H", "saturation", "divergence_ov0"):
        assert rep.claim(cid).samples == [n], cid
    md = (out / "report.md").read_text()
    assert f"realisations per point: {n}" in md


def test_cli_refuses_dask_with_scheduler(capsys):
    from isostat.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["reproduce", "4", "--dask", "--scheduler", "tcp://127.0.0.1:1", "--out", "/tmp/x"])
    assert exc.value.code == 2
    assert "not allowed with argument --dask" in capsys.readouterr().err


@pytest.mark.slow
def test_reproduce_on_a_dask_local_cluster_gives_the_same_report(tmp_path, reproduce_test_run):
    pytest.importorskip("distributed")
    messages = []
    run_reproduce(tmp_path, figures=[3, 4], preset="test", dask=True, workers=2,
                  log=messages.append)
    assert any("dask LocalCluster (2 workers)" in m for m in messages)
    full, _ = reproduce_test_run
    assert _report_entries(tmp_path, [3, 4]) == _report_entries(full, [3, 4])


# --------------------------------------------------------------------------- what each row is


def _report_texts(out):
    """report.md, and report.html with its embedded images and markup removed."""
    md = (out / "report.md").read_text()
    page = (out / "report.html").read_text()
    page = re.sub(r"src='data:image/png;base64,[^']*'", "", page)
    page = re.sub(r"<style>.*?</style>", "", page, flags=re.S)
    text = re.sub(r"<[^>]+>", " ", page)
    return md, text


def test_the_report_has_no_unfilled_template_text(reproduce_test_run):
    out, _ = reproduce_test_run
    for name, text in zip(("report.md", "report.html"), _report_texts(out)):
        left = claims.UNFILLED.findall(text)
        assert not left, f"{name}: unfilled template text {left[:5]}"


def test_the_report_has_no_internal_references(reproduce_test_run):
    out, _ = reproduce_test_run
    for name, text in zip(("report.md", "report.html"), _report_texts(out)):
        hit = re.search(r"\b(?:issue|PR|ticket)s? ?#?\d+", text, re.IGNORECASE)
        assert hit is None, f"{name}: internal reference {hit.group(0)!r}"


def test_counts_print_as_integers_in_the_report(reproduce_test_run):
    out, reports = reproduce_test_run
    md, _ = _report_texts(out)
    assert not re.search(r"\b\de[+-]0\d = \de[+-]0\d\b", md)
    for rep in reports.values():
        for c in rep.claims:
            for m in c.measured:
                if m.digits == 0 and math.isfinite(m.value) and m.value == int(m.value):
                    assert f"{m.name} = {int(m.value)}" in c.measurement, (rep.number, m.name)


def test_rows_say_what_they_are_and_the_summary_counts_paper_claims_apart(reproduce_test_run):
    from isostat.figures.runner import paper_figure, verdict_counts

    out, reports = reproduce_test_run
    md = (out / "report.md").read_text()
    counts = verdict_counts(reports.values())
    n_paper = sum(counts["paper claim"].values())
    assert n_paper and f"Paper claims: {n_paper} rows" in md
    others = sum(sum(v.values()) for k, v in counts.items() if k != "paper claim")
    assert others, "the figures have method, literature or own checks"
    assert n_paper + others == sum(len(r.claims) for r in reports.values())
    summary = md[md.index("## Verdicts"):md.index("## Contents")]
    for number, rep in reports.items():
        fig = paper_figure(number)
        assert fig and fig != "—"
        assert f"Paper's figure: {fig}." in md
        for c in rep.claims:
            assert c.kind in claims.KINDS
            assert (f"| [{number}](#fig{number:02d}) | {fig} | {c.kind} | "
                    f"{c.paper.replace('|', chr(92) + '|')} | **{c.verdict}** |") in summary
            # the old "(method)" / "(our check)" prefixes are the kind column now
            assert not re.match(r"\((?:method|our \w+|issue \d+)", c.paper), c.paper
    page = (out / "report.html").read_text()
    assert "<th>paper's figure</th><th>row</th><th>claim</th>" in page
    assert "<em>inconclusive</em>" in page                     # the legend


def test_every_figure_names_the_papers_figure():
    numbers = {n: getattr(mod, "PAPER_FIGURE", None) for n, mod in figure_modules().items()}
    assert all(isinstance(v, str) and v for v in numbers.values()), numbers
    # read from the paper's LaTeX (figure environments in order): onedim is its 6th figure,
    # results_ab the 8th, results_cd the 9th, deltaov the 11th
    assert numbers[1].startswith("Fig. 6") and numbers[3].startswith("Fig. 8")
    assert numbers[4].startswith("Fig. 9 a") and numbers[5].startswith("Fig. 9 b")
    assert numbers[6] == "Fig. 11" and numbers[8] == "Fig. 10"
    assert numbers[12].startswith("beyond the paper") and numbers[13] == "beyond the paper"


def test_figure5_theta_is_not_compared_outside_the_papers_window(reproduce_test_run):
    _, reports = reproduce_test_run
    c = reports[5].claim("theta")
    # the test preset's cutoff is far below 1e30: the paper's window is not reached (at this
    # size not even a scaled window has bins; the quick preset's h = 398 says "not reached")
    assert c.verdict == "not comparable"
    assert ("is not reached" in c.reason or "no power-law fit" in c.reason) and \
        "1e10..1e30" in c.rule
    assert "0.15 to 0.30" in c.rule                      # the window family, stated


def test_universal_claims_use_every_case(reproduce_test_run):
    _, reports = reproduce_test_run
    # figure 2: "every contact carries a nonzero force" is "no" with any zero-force bond
    rep2 = reports[2]
    zero = rep2.numbers["zero_force_bonds"]
    assert rep2.claim("positive").verdict == ("yes" if zero == 0 else "no")
    # figure 11: "deeper in taller piles" looks at every step of H, not first against last
    c = reports[11].claim("tiny_overload_rearranges")
    heights = [m.name.split("H = ")[1] for m in c.measured if m.name.startswith("depth reach")]
    steps = re.findall(r"H = (\d+)→H = (\d+):", c.reason)
    assert "every step" in c.rule and steps == list(zip(heights, heights[1:]))
    # figure 11: the rate sentence states its σ and the realisations behind it
    rate = reports[11].claim("rate_equals_cutoff_growth")
    text = next(s.text for s in reports[11].sentences if s.about == rate.claim_id)
    if rate.verdict in ("yes", "inconclusive"):
        assert "the test's σ =" in text and "realisations" in text and "resolves only" in text
    assert "matches" not in text and "implies" not in text
