"""`socialdrive voi-map`: the VOI over a grid of config knobs, its resumption and its heat map.

The map's mechanics are tested without the look-ahead planners (`planners=False`, `--no-planners`:
a cell is one `socialdrive voi`, whose planners tests/sim/batch/test_planner.py and
tests/studies/voi/test_endpoints.py test)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from socialdrive.cli import app
from socialdrive.sim.batch.episodes import run_batch_episodes
from socialdrive.studies.voi import value_map as vm
from socialdrive.studies.voi.value import OUTCOMES, VoiSettings
from tests.cli.refusal import refused


def test_parse_axis_values_ranges_and_none():
    a = vm.parse_axis("tv_passer_max_decel=none,3,2.5")
    assert a.key == "tv_passer_max_decel" and a.values == (None, 3, 2.5)
    r = vm.parse_axis("tv_reaction_time=[0.3,0.8], [1,2]")
    assert r.values == ([0.3, 0.8], [1, 2])
    assert r.label([0.3, 0.8]) == "[0.3, 0.8]" and a.label(None) == "none"
    assert vm.parse_axis("tv_intention=yielding,passing").values == ("yielding", "passing")


@pytest.mark.parametrize(("text", "needle"), [
    ("tv_count", "KEY=V1,V2"), ("nope=1,2", "unknown config key 'nope'"),
    ("tv_anticipation=0,[1", "value '\\[1' is not a number"), ("tv_anticipation=1,1", "repeated"),
])
def test_parse_axis_refuses(text, needle):
    with pytest.raises(ValueError, match=needle):
        vm.parse_axis(text)


def test_a_cell_out_of_range_is_refused_before_any_work():
    with pytest.raises(ValueError, match="tv_anticipation=2.*tv_anticipation"):
        vm.MapSettings(VoiSettings(planners=False, episodes=10), (vm.parse_axis("tv_anticipation=0,2"),))


@pytest.fixture(scope="module")
def small_map(tmp_path_factory):
    out = tmp_path_factory.mktemp("map") / "map.csv"
    settings = vm.MapSettings(VoiSettings(planners=False, episodes=50, seed=2, config={"duration": 8}),
                              (vm.parse_axis("tv_intention=yielding,passing"),
                               vm.parse_axis("tv_passer_max_decel=none,2")))
    return settings, out, vm.run_map(settings, out)


def test_each_row_is_its_cell(small_map):
    """A row's rates are those of its cell's config, run independently of the map; forced
    passers make the oracle the cautious rule, forced yielders the trusting one."""
    settings, out, table = small_map
    assert list(table["tv_intention"]) == ["yielding", "yielding", "passing", "passing"]
    assert list(table["tv_passer_max_decel"]) == ["none", "2", "none", "2"]
    for _, row in table.iterrows():
        decel = None if row["tv_passer_max_decel"] == "none" else 2
        config = {"duration": 8, "tv_intention": row["tv_intention"], "tv_passer_max_decel": decel}
        got = run_batch_episodes("trusting", 50, config=config, seed=2)
        assert row["trusting_success"] == pytest.approx(100 * np.mean([o.outcome == "success"
                                                                        for o in got]), abs=1e-3)
        same = "trusting" if row["tv_intention"] == "yielding" else "cautious"
        for k in OUTCOMES:
            assert row[f"oracle_{k}"] == row[f"{same}_{k}"]
        assert row["voi_lo"] <= row["voi_success"] <= row["voi_hi"]
    assert pd.read_csv(out)["cell"].tolist() == table["cell"].tolist()


def test_a_rerun_reuses_the_rows_and_new_settings_recompute(small_map, tmp_path, monkeypatch):
    settings, out, table = small_map
    copy = tmp_path / "map.csv"
    copy.write_bytes(out.read_bytes())
    calls = []
    real = vm.cell_row
    monkeypatch.setattr(vm, "cell_row", lambda s, c: calls.append(c) or real(s, c))
    again = vm.run_map(settings, copy)
    assert calls == []
    pd.testing.assert_frame_equal(again.reset_index(drop=True), pd.read_csv(out), check_dtype=False)
    other = vm.MapSettings(VoiSettings(planners=False, episodes=20, seed=2, config={"duration": 8}), settings.axes)
    with pytest.raises(ValueError, match="holds 4 rows of an earlier map that this one would "
                                         "drop: tv_intention=yielding tv_passer_max_decel=none "
                                         "\\(with other episodes\\);.*--force"):
        vm.run_map(other, copy)  # other settings replace every row: only with force
    assert calls == []
    vm.run_map(other, copy, force=True)
    assert len(calls) == 4


def test_an_interrupted_map_keeps_its_finished_cells(tmp_path, monkeypatch):
    settings = vm.MapSettings(VoiSettings(planners=False, episodes=20, config={"duration": 5}),
                              (vm.parse_axis("tv_anticipation=0,0.5,1"),))
    out = tmp_path / "map.csv"
    real, calls = vm.cell_row, []

    def interrupt_second(s, c):
        calls.append(c["tv_anticipation"])
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(s, c)

    monkeypatch.setattr(vm, "cell_row", interrupt_second)
    with pytest.raises(KeyboardInterrupt):
        vm.run_map(settings, out)
    assert pd.read_csv(out)["tv_anticipation"].tolist() == [0]
    calls.clear()
    monkeypatch.setattr(vm, "cell_row", lambda s, c: calls.append(c["tv_anticipation"]) or real(s, c))
    table = vm.run_map(settings, out)
    assert calls == [0.5, 1]
    assert table["tv_anticipation"].tolist() == ["0", "0.5", "1"]


def test_cli_writes_csv_png_md(tmp_path):
    out = tmp_path / "m.csv"
    res = CliRunner().invoke(app, ["voi-map", "--no-planners", "--episodes", "20", "--config", '{"duration": 5}',
                                   "--axis", "tv_anticipation=0,1", "--axis",
                                   "tv_passer_max_decel=none,2", "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert res.output.count("voi_success=") == 4
    md = (tmp_path / "m.md").read_text()
    assert md.startswith("command: ") and md.count("\n| ") == 5  # header + 4 cells
    from PIL import Image

    img = np.asarray(Image.open(tmp_path / "m.png").convert("L"), dtype=float)
    assert img.shape[0] > 100 and img.std() > 10  # drawn, not blank


@pytest.mark.parametrize(("args", "needle"), [
    (["--axis", "tv_count"], "KEY=V1,V2"),
    (["--axis", "tv_anticipation=0,1", "--out-name"], "No such option"),
    (["--axis", "tv_anticipation=0,9"], "tv_anticipation"),
    (["--axis", "a=1", "--axis", "b=1", "--axis", "c=1", "--axis", "d=1"], "unknown config key"),
])
def test_cli_bad_input_exit_2(tmp_path, args, needle):
    if "--out-name" in args:
        res = CliRunner().invoke(app, ["voi-map", *args])
        assert res.exit_code == 2 and needle in res.output
        return
    refused(["voi-map", "--episodes", "5", "--out", str(tmp_path / "m.csv"), *args], needle,
            absent="voi_success=")


def test_cli_out_must_be_csv(tmp_path):
    refused(["voi-map", "--axis", "tv_anticipation=0", "--out", str(tmp_path / "m.txt")],
            ".csv", absent="voi_success=")


def test_a_rerun_that_would_drop_rows_of_the_map_is_refused_without_force(tmp_path):
    """tv_count=1,2 then 2,3 would lose the row of 1; another axis every row: both refused
    before any cell runs, naming the rows; --force replaces them (reusing the row of 2)."""
    out = tmp_path / "m.csv"
    base = ["voi-map", "--no-planners", "--episodes", "4", "--config", '{"duration": 5}', "--out", str(out)]
    res = CliRunner().invoke(app, [*base, "--axis", "tv_count=1,2"])
    assert res.exit_code == 0, res.output
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    refused([*base, "--axis", "tv_count=2,3"],
            f"--out {out} holds 1 row of an earlier map that this one would drop: tv_count=1;",
            "--force", absent="voi_success=")
    refused([*base, "--axis", "tv_anticipation=0,1"],
            "holds 2 rows of an earlier map that this one would drop (its axes: tv_count; this "
            "map's: tv_anticipation): tv_count=1; tv_count=2;", absent="voi_success=")
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before
    res = CliRunner().invoke(app, [*base, "--axis", "tv_count=2,3", "--force"])
    assert res.exit_code == 0, res.output
    assert "tv_count=2: voi_success=" in res.output and res.output.count("(reused)") == 1
    assert pd.read_csv(out)["tv_count"].tolist() == [2, 3]
    assert (tmp_path / "m.md").read_text().count("\n| ") == 3  # header + the 2 cells


def test_four_axes_draw_a_grid_of_panels_each_cell_in_its_place():
    """Axes a (rows), b (columns), c (panels across), d (panels down): 16 cells whose
    voi_success is 8a + 4b + 2c + d, so each panel's grid is known by hand."""
    import matplotlib.pyplot as plt

    axes = [vm.Axis(k, (0, 1)) for k in ("tv_count", "tv_gap", "tv_speed", "fv_speed")]
    rows = []
    for a, b, c, d in np.ndindex(2, 2, 2, 2):
        v = 8.0 * a + 4 * b + 2 * c + d
        rows.append({"tv_count": str(a), "tv_gap": str(b), "tv_speed": str(c), "fv_speed": str(d),
                     "voi_success": v, "voi_lo": v - 1, "voi_hi": v + 1})
    fig = vm.map_figure(pd.DataFrame(rows), axes)
    try:
        panels = [ax for ax in fig.axes if ax.get_title()]
        assert len(panels) == 4
        for ax in panels:
            title = ax.get_title()  # "tv_speed = c, fv_speed = d"
            c, d = (int(part.split("= ")[1]) for part in title.split(", "))
            grid = ax.get_images()[0].get_array()
            np.testing.assert_array_equal(grid, [[2 * c + d, 4 + 2 * c + d],
                                                 [8 + 2 * c + d, 12 + 2 * c + d]])
    finally:
        plt.close(fig)


def test_more_than_four_axes_are_refused():
    axes = tuple(vm.Axis(k, (1,)) for k in ("tv_count", "tv_gap", "tv_speed", "fv_speed", "fv_gap"))
    with pytest.raises(ValueError, match="1 to 4 --axis"):
        vm.MapSettings(VoiSettings(episodes=5, planners=False), axes)
    assert vm.MAX_AXES == 4  # the CLI's help says "1 to 4"


def test_the_planner_map_colours_voi_planner_and_the_table_lists_it():
    """`metric="voi_planner"`: each cell's grid value is its voi_planner, not voi_success; the
    markdown gives voi_planner with its interval beside voi_success."""
    import matplotlib.pyplot as plt

    axes = [vm.Axis("tv_count", (1, 2))]
    table = pd.DataFrame([{"tv_count": str(k), "voi_success": -1.0 * k, "voi_lo": -2.0,
                           "voi_hi": 0.0, "voi_planner": 3.0 * k, "voi_planner_lo": 1.0,
                           "voi_planner_hi": 5.0} for k in (1, 2)])
    fig = vm.map_figure(table, axes, metric="voi_planner")
    try:
        np.testing.assert_array_equal(fig.axes[0].get_images()[0].get_array(), [[3.0], [6.0]])
    finally:
        plt.close(fig)
    settings = vm.MapSettings(VoiSettings(episodes=5, planners=False), tuple(axes))
    md = vm.map_markdown(table.assign(trusting_success=99.0), settings, "command: x\n")
    assert "| voi_success | voi_planner |" in md and "+6.00 [+1.00, +5.00]" in md
