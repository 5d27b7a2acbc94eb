"""Progress: plain lines without a terminal (no carriage returns), a bar on a terminal."""

from __future__ import annotations

import io

from socialdrive import progress as progress_mod
from socialdrive.progress import Progress


def test_without_a_terminal_it_prints_a_line_every_twentieth(capsys):
    p = Progress(100, "evaluate DQN")
    for _ in range(100):
        p.update(1, collisions="5%")
    p.close()
    err = capsys.readouterr().err
    assert "\r" not in err
    lines = err.splitlines()
    assert [ln.split()[2] for ln in lines] == [f"{k}/100" for k in range(5, 101, 5)]
    assert all(ln.startswith("evaluate DQN: ") and ", collisions 5%" in ln for ln in lines)


def test_the_last_unit_is_always_reported_and_a_resume_counts_on(capsys):
    p = Progress(7, "DQN seed 0", initial=3)
    for _ in range(4):
        p.update(1)
    lines = capsys.readouterr().err.splitlines()
    assert [ln.split()[3] for ln in lines] == ["4/7", "5/7", "6/7", "7/7"]  # every = 1 here


def test_on_a_terminal_it_draws_a_bar(monkeypatch):
    class Tty(io.StringIO):
        def isatty(self):
            return True

    stream = Tty()
    monkeypatch.setattr(progress_mod.sys, "stderr", stream)
    p = Progress(10, "job")
    for _ in range(10):
        p.update(1)
    p.close()
    assert p.bar is not None and "\r" in stream.getvalue() and "10/10" in stream.getvalue()


def test_enabled_none_draws_on_a_terminal_only(capsys):
    p = Progress(10, "reading f", enabled=None)
    for _ in range(10):
        p.update(1)
    p.close()
    assert p.bar is None and capsys.readouterr().err == ""


def test_unit_scale_prints_megabytes(capsys):
    p = Progress(3_000_000, "reading f.csv", unit="B", unit_scale=True)
    p.update(1_500_000)
    p.update(1_500_000)
    lines = capsys.readouterr().err.splitlines()
    assert [ln.split(", ")[0] for ln in lines] == ["reading f.csv: 1.5/3.0 MB",
                                                   "reading f.csv: 3.0/3.0 MB"]


def test_the_demo_rates_print_plain_lines_into_a_pipe(capsys):
    """`run_many` (the demo's and `simulate`'s episodes) follows the convention: no carriage
    returns when stderr is not a terminal, a line per twentieth and the last."""
    from socialdrive.sim.highway.policies import make_policy
    from socialdrive.sim.outcome_rates import run_many

    outcomes = run_many(lambda s: make_policy("keep", seed=s), range(2), {"duration": 1})
    err = capsys.readouterr().err
    assert len(outcomes) == 2 and "\r" not in err
    assert [ln.split(", ")[0] for ln in err.splitlines()] == ["episodes: 1/2 ep", "episodes: 2/2 ep"]
