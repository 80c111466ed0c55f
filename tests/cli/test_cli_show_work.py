"""Every command shows its work: --progress, --quiet, --log FILE and --plot FILE."""

import json

import pytest

from tests.cli_helpers import run_cli

#: A tiny run of every ensemble command (the numba kernels are shared with other tests).
TINY_SUS = ["susceptibility", "--width", "4", "--height", "5", "--samples", "3", "--workers", "1"]

#: The first bytes of each format --plot writes.
MAGIC = {".png": b"\x89PNG\r\n\x1a\n", ".pdf": b"%PDF-", ".svg": b"<?xml"}

#: Fields that differ between two identical runs (wall times).
TIMINGS = ("seconds",)


def _strip(doc):
    return {k: v for k, v in doc.items() if k not in TIMINGS}


def test_progress_goes_to_stderr_and_leaves_the_json_on_stdout_unchanged():
    code, plain, _ = run_cli(TINY_SUS + ["--json"])
    assert code == 0
    code, shown, err = run_cli(TINY_SUS + ["--json", "--progress"])
    assert code == 0
    assert _strip(json.loads(shown)) == _strip(json.loads(plain))
    assert "3/3 samples" in err                 # the bar's last line, on stderr only
    assert "3/3 samples" not in shown


def test_progress_is_off_when_stderr_is_not_a_terminal():
    code, _, err = run_cli(TINY_SUS + ["--json"])
    assert code == 0
    assert "3/3 samples" not in err


def test_quiet_writes_nothing_on_stderr_on_success_and_keeps_warnings_in_the_json():
    code, out, err = run_cli(TINY_SUS + ["--json", "--quiet"])
    assert code == 0
    assert err == ""
    codes = [w["code"] for w in json.loads(out)["warnings"]]
    assert "too_few_samples" in codes          # 3 samples: said in the JSON, not on stderr


def test_quiet_still_reports_errors():
    code, _, err = run_cli(["susceptibility", "--width", "1", "--height", "5", "--quiet"])
    assert code == 2 and "error" in err


def test_quiet_and_progress_exclude_each_other():
    code, _, err = run_cli(TINY_SUS + ["--quiet", "--progress"])
    assert code == 2 and "not allowed with argument" in err


def test_log_records_command_provenance_progress_warnings_and_status(tmp_path):
    import isostat

    log = tmp_path / "run.log"
    log.write_text("an earlier run\n")
    code, _, _ = run_cli(TINY_SUS + ["--seed", "7", "--log", str(log), "--quiet"])
    assert code == 0
    text = log.read_text()
    assert text.startswith("an earlier run\n")             # appended, as log.lammps users expect
    assert "command: isostat susceptibility --width 4 --height 5" in text
    assert f"isostat: {isostat.__version__} (git " in text
    assert "python: " in text and "numpy: " in text and "numba: " in text
    assert "seed: 7" in text
    assert "started 20" in text                           # the start time, ISO 8601 UTC
    assert "] 3/3 samples" in text                        # the progress line, time-stamped
    assert "warning: 3 samples" in text                   # the warnings too
    assert "status: 0 (success), elapsed " in text


def test_log_records_a_failure(tmp_path):
    log = tmp_path / "run.log"
    code, _, _ = run_cli(["susceptibility", "--width", "4", "--height", "5", "--ov", "2",
                          "--log", str(log)])
    assert code == 2
    text = log.read_text()
    assert "error: " in text and "ov" in text
    assert "status: 2 (bad input)" in text


def test_an_unwritable_log_is_refused_before_any_work(tmp_path):
    code, _, err = run_cli(TINY_SUS + ["--log", str(tmp_path / "missing" / "run.log")])
    assert code == 2 and "--log" in err


@pytest.mark.parametrize("path", ["out.jpg", "out", "out.png.txt"])
def test_plot_with_another_suffix_is_refused_before_any_work(tmp_path, path):
    code, out, err = run_cli(TINY_SUS + ["--plot", str(tmp_path / path)])
    assert code == 2
    assert "--plot" in err and ".png, .pdf or .svg" in err
    assert out == ""                                      # refused before the run


def _plotted(tmp_path, argv, suffix):
    target = tmp_path / f"plot{suffix}"
    code, out, err = run_cli(argv + ["--plot", str(target), "--quiet"])
    assert code == 0, err
    data = target.read_bytes()
    assert data.startswith(MAGIC[suffix]), data[:16]
    assert len(data) > 1000
    if suffix == ".svg":
        assert b"<svg" in data[:2000]
    return out


def test_susceptibility_plot_of_a_sweep_over_heights(tmp_path):
    _plotted(tmp_path, ["susceptibility", "--width", "4", "--height", "5,6", "--ov", "0,0.1",
                        "--samples", "3", "--workers", "1", "--csv"], ".png")


def test_susceptibility_plot_of_one_run_as_pdf(tmp_path):
    _plotted(tmp_path, TINY_SUS, ".pdf")


def test_instability_plot(tmp_path):
    _plotted(tmp_path, ["instability", "--width", "4", "--height", "5,6", "--overload", "0.5",
                        "--samples", "3", "--workers", "1"], ".svg")


def test_distribution_plot(tmp_path):
    _plotted(tmp_path, ["distribution", "--width", "8", "--height", "8", "--heights", "2,5",
                        "--samples", "3", "--workers", "1"], ".png")


def test_distribution_plot_of_a_sweep_is_refused_before_any_work(tmp_path):
    code, out, err = run_cli(["distribution", "--width", "8", "--height", "8,9", "--heights",
                              "2", "--plot", str(tmp_path / "d.png")])
    assert code == 2 and "--plot draws one distribution run" in err
    assert not (tmp_path / "d.png").exists()


def test_ladder_plot_of_one_run_and_of_a_sweep(tmp_path):
    _plotted(tmp_path, ["ladder", "--length", "8", "--ov", "0.3", "--samples", "4",
                        "--bootstrap", "5"], ".png")
    _plotted(tmp_path, ["ladder", "--length", "8", "--ov", "0.2,0.4", "--samples", "4",
                        "--bootstrap", "5"], ".pdf")


@pytest.mark.slow
def test_percolation_plots(tmp_path):
    _plotted(tmp_path, ["percolation", "--size", "4", "--p", "0.5,0.8", "--samples", "3",
                        "--workers", "1"], ".png")
    _plotted(tmp_path, ["percolation", "--sweep", "--sizes", "4,6", "--samples", "10",
                        "--workers", "1"], ".svg")


@pytest.mark.slow
def test_packing_plots_both_protocols(tmp_path):
    _plotted(tmp_path, ["packing", "--grains", "8"], ".png")
    _plotted(tmp_path, ["packing", "--protocol", "isotropic", "--grains", "8"], ".svg")


@pytest.mark.slow
def test_analyze_plot_honours_regions(tmp_path):
    pile = tmp_path / "pile.csv"
    code, _, err = run_cli(["packing", "--grains", "8", "--save", str(pile), "--quiet"])
    assert code == 0, err
    out = _plotted(tmp_path, ["analyze", str(pile), "--regions", "--json"], ".png")
    assert "overconstrained_regions" in json.loads(out)


@pytest.mark.slow
def test_plot_functions_draw_regions_in_orange(tmp_path):
    """--regions is honoured: the region's contacts get the orange halo (not in a run without)."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.collections import LineCollection

    from isostat import packing, plot

    # a soft pile: redundant contacts, so overconstrained regions exist
    pack = packing.generate_packing(10, stiffness=300.0, seed=3)
    with_regions = packing.analyze_packing(pack, regions=True)
    assert len(with_regions.regions) > 0
    without = packing.analyze_packing(pack)

    def orange(fig):
        return [c for ax in fig.axes for c in ax.collections
                if isinstance(c, LineCollection) and len(c.get_segments())
                and tuple(c.get_colors()[0][:3]) == matplotlib.colors.to_rgb("orange")]

    assert orange(plot.plot_contact_network(pack, with_regions))
    assert not orange(plot.plot_contact_network(pack, without))
    contacts = packing.find_contacts(pack)
    assert orange(plot.plot_forces_chains_clusters(pack, with_regions, contacts))
    assert not orange(plot.plot_forces_chains_clusters(pack, without, contacts))
    matplotlib.pyplot.close("all")


@pytest.mark.slow
def test_matplotlib_is_imported_only_when_a_plot_is_asked_for(tmp_path):
    import subprocess
    import sys

    script = ("import sys; from isostat.cli import main; "
              "code = main(sys.argv[1:]); print(code, 'matplotlib' in sys.modules)")
    argv = ["ladder", "--length", "8", "--ov", "0.3", "--samples", "4", "--bootstrap", "5",
            "--quiet"]
    plain = subprocess.run([sys.executable, "-c", script, *argv], capture_output=True,
                           text=True, check=True).stdout.split()[-2:]
    drawn = subprocess.run([sys.executable, "-c", script, *argv, "--plot",
                            str(tmp_path / "l.png")], capture_output=True, text=True,
                           check=True).stdout.split()[-2:]
    assert plain == ["0", "False"]
    assert drawn == ["0", "True"]
