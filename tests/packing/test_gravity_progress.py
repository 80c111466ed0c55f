"""Gravity piles report their FIRE runs chunk by chunk (issue 25, part 4), bit for bit."""

from __future__ import annotations

import numpy as np

from isostat.packing import _kernels as kern
from isostat.packing import gravity as gr
from tests.cli_helpers import run_cli


def _start(n=40, seed=3, k=500.0):
    """A fresh pile before any relaxation, as ``generate_packing`` sets it up."""
    rng = np.random.default_rng(seed)
    d = gr._draw_diameters(n, 0.1, rng)
    width = gr._default_width(n)
    pos = gr._initial_positions(d, width, rng)
    return pos, 0.5 * d, d ** 2, width, k


def test_chunked_fire_is_bit_identical_to_one_call_and_reports_between_chunks(monkeypatch):
    pos, radii, w, width, k = _start()
    one = pos.copy()
    ref = gr._fire(one, radii, w, k, width, kern.FIELD_GRAVITY, 1e-8, 100_000, trace_len=50)
    monkeypatch.setattr(gr, "FIRE_CHUNK_STEPS", 37)      # many chunks, ragged last one
    seen = []
    chunked = pos.copy()
    got = gr._fire(chunked, radii, w, k, width, kern.FIELD_GRAVITY, 1e-8, 100_000,
                   trace_len=50, report=lambda s, f: seen.append((s, f)))
    assert ref[0] > 5 * 37                                # the run spans many chunks
    assert chunked.tobytes() == one.tobytes()
    assert got[:5] == tuple(ref[:5]) and got[6] == ref[6]  # steps, max|F|, energy, counts
    assert got[5].tobytes() == ref[5].tobytes()            # the energy trace
    steps = [s for s, _ in seen]
    assert steps == list(range(37, ref[0], 37))           # one report per finished chunk
    assert all(f > 1e-8 for _, f in seen)                 # reported before convergence


def test_chunked_fire_stops_at_max_steps_like_one_call(monkeypatch):
    pos, radii, w, width, k = _start(seed=4)
    one, chunked = pos.copy(), pos.copy()
    ref = gr._fire(one, radii, w, k, width, kern.FIELD_GRAVITY, 1e-12, 150)
    monkeypatch.setattr(gr, "FIRE_CHUNK_STEPS", 40)
    got = gr._fire(chunked, radii, w, k, width, kern.FIELD_GRAVITY, 1e-12, 150,
                   report=lambda s, f: None)
    assert ref[0] == got[0] == 150 and not ref[6] and not got[6]
    assert chunked.tobytes() == one.tobytes()


class _Bar:
    """Records every note a relaxation stage shows (what Progress would draw)."""

    def __init__(self):
        self.note, self.notes = "k = 500 w/d", []

    def update(self, n=1):
        self.notes.append(self.note)


def test_a_relaxation_stage_shows_steps_and_max_force_after_every_chunk(monkeypatch):
    monkeypatch.setattr(gr, "FIRE_CHUNK_STEPS", 50)
    pos, radii, w, width, k = _start(seed=2)
    bar = _Bar()
    steps, fmax, _, converged, _ = gr._relax_stage(pos, radii, w, k, width, 1e-8, 100_000,
                                                   bar)
    chunks = [n for n in bar.notes if ": FIRE to max|F| " in n and " steps, max|F| = " in n]
    assert converged and steps > 4 * 50
    # every full chunk of every FIRE run of the stage is shown, with its step count so far
    assert len(chunks) >= steps // 50 - 2
    counts = [int(n.split(" w: ")[1].split(" steps")[0]) for n in chunks]
    assert counts == sorted(counts) and counts[-1] < steps


def test_packing_quiet_prints_nothing_and_logs_the_stages(tmp_path):
    log = tmp_path / "run.log"
    code, out, err = run_cli(["packing", "--grains", "30", "--seed", "2", "--quiet",
                              "--log", str(log), "--json"])
    assert code == 0 and err == ""                        # --quiet: nothing on stderr
    assert "packing 5/5 stages" in log.read_text()        # the bar's last line, logged


def test_packing_result_does_not_depend_on_progress():
    a = gr.generate_packing(30, seed=5)
    b = gr.generate_packing(30, seed=5, progress=True)
    assert a.positions.tobytes() == b.positions.tobytes() and a.steps == b.steps
