"""The results browser's site builder (ippbench.webreport), without a browser: on a tiny real
results folder, every number the pages show is checked against the episode tables worked
out here by hand (pandas means, a merge of the paired missions), the site is replaced whole
or not at all, and the refusals match ``ippbench tables``'."""

from __future__ import annotations

import hashlib
import json
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from PIL import Image

from ippbench.aggregate import paired_difference
from ippbench.errors import IppbenchError
from ippbench.figures.panel import class_names, panel_title
from ippbench.results import load_episodes
from ippbench.webreport import build_report
from ippbench.webreport import site as site_module
from ippbench.webreport.data import MAX_COMPARED_VARIANTS, cell_pair_tasks

from cli_helpers import SMALL, assert_user_error, cli

pytestmark = pytest.mark.unit


def make_results(root: Path, main) -> Path:
    """Greedy and coverage on 3 small continuous Static missions, root seeds 0 and 1."""
    for seed in (0, 1):
        for planner in ("greedy", "coverage"):
            main("run", f"results_dir={root}", "n_missions=3", f"seed={seed}",
                 f"planner={planner}", *SMALL)
    return root


def _main(*args: str) -> None:
    """``ippbench ARGS`` in-process (a failure raises), leaving no Hydra state behind: the
    config groups a run registers are removed, as conftest's ``_no_leaked_config_groups``
    does for a test (a module fixture runs outside it)."""
    import sys

    from hydra.core.config_store import ConfigStore
    from hydra.core.global_hydra import GlobalHydra

    from ippbench.cli import main

    repo = ConfigStore.instance().repo
    before = set(repo)
    try:
        with pytest.MonkeyPatch.context() as mp:
            mp.setattr(sys, "argv", ["ippbench"])
            GlobalHydra.instance().clear()
            main(list(args))
    finally:
        GlobalHydra.instance().clear()
        for key in set(repo) - before - {"hydra"}:
            del repo[key]


def read_data(site: Path) -> dict:
    """The numbers of a built site, parsed back from ``assets/data.js``."""
    text = (site / "assets" / "data.js").read_text()
    prefix = "window.IPPBENCH = "
    assert text.startswith(prefix) and text.endswith(";\n")
    return json.loads(text[len(prefix):-2])


@pytest.fixture(scope="module")
def results(tmp_path_factory) -> Path:
    return make_results(tmp_path_factory.mktemp("report") / "results", _main)


@pytest.fixture(scope="module")
def built(results) -> tuple[Path, dict, dict]:
    out = results.parent / "site"
    done = build_report([results], out, n_panels=1, workers=1)
    return out, read_data(out), done


def test_site_has_every_page_and_plotly_once(built):
    out, _, done = built
    pages = ["index.html", "compare.html", "curves.html", "missions.html", "provenance.html"]
    for page in pages:
        html = (out / page).read_text()
        assert '<script src="assets/plotly.min.js"></script>' in html
        assert "http://" not in html and "https://" not in html  # nothing from the network
        assert len(html) < 5_000  # the bundle is referenced, not inlined
    bundles = [p for p in out.rglob("*") if p.is_file() and p.stat().st_size > 1_000_000]
    assert [p.relative_to(out) for p in bundles] == [Path("assets/plotly.min.js")]
    from plotly.offline import get_plotlyjs

    assert (out / "assets" / "plotly.min.js").read_text() == get_plotlyjs()
    assert done["bytes"] == sum(p.stat().st_size for p in out.rglob("*") if p.is_file())


def test_overview_is_mean_over_missions_then_seeds(built, results):
    _, data, _ = built
    ep = load_episodes([results])
    (cell,) = data["cells"]
    assert cell["id"] == "continuous/static"
    rows = {r["key"]: r for r in cell["overview"]}
    assert set(rows) == {"greedy (ours)", "coverage (ours)"}
    for label in ("greedy", "coverage"):
        sel = ep[ep["label"] == label]
        per_seed = [sel.loc[sel["seed"] == s, "ii"].mean() for s in (0, 1)]
        row = rows[f"{label} (ours)"]
        assert row["ii_mean"] == pytest.approx(100 * np.mean(per_seed), rel=1e-12)
        assert row["ii_std"] == pytest.approx(100 * np.std(per_seed, ddof=1), rel=1e-12)
        assert (row["n_seeds"], row["n_missions"]) == (2, 3)


def test_compare_holds_every_ordered_pair_as_paired_difference(built, results):
    _, data, _ = built
    ep = load_episodes([results])
    (cell,) = data["cells"]
    assert cell["metrics"] == ["ii", "unc", "mll", "rmse"]
    ab = cell["pairs"]["greedy (ours)"]["coverage (ours)"]
    ba = cell["pairs"]["coverage (ours)"]["greedy (ours)"]
    g = ep[ep["label"] == "greedy"].set_index(["seed", "mission_index"])["ii"]
    c = ep[ep["label"] == "coverage"].set_index(["seed", "mission_index"])["ii"]
    d = (g - c.reindex(g.index)).to_numpy()  # 6 paired missions, by hand
    assert ab["ii"]["n"] == 6 and ab["ii"]["n_seeds"] == 2
    assert ab["ii"]["mean"] == pytest.approx(100 * d.mean(), rel=1e-12)
    assert ab["ii"]["poi"] == pytest.approx(np.mean((d > 0) + 0.5 * (d == 0)))
    assert ba["ii"]["mean"] == pytest.approx(-ab["ii"]["mean"], rel=1e-12)
    assert ab["ii"]["lo"] <= ab["ii"]["mean"] <= ab["ii"]["hi"]
    for metric in cell["metrics"]:  # exactly the project's function, ×100
        want = paired_difference(ep, metric, {"label": "greedy", "formulation": "ours"},
                                 {"label": "coverage", "formulation": "ours"})
        for key in ("mean", "lo", "hi", "seed_std"):
            assert ab[metric][key] == 100 * want[key]
        for key in ("poi", "poi_lo", "poi_hi", "n", "n_unscored"):
            assert ab[metric][key] == want[key]


def test_pairs_stop_at_the_variant_limit():
    rows = [{"mission": "m", "mission_hash": "h", "protocol": "p", "seed": 0,
             "mission_index": 0, "label": f"v{i}", "formulation": "ours", "ii": 0.1 * i}
            for i in range(MAX_COMPARED_VARIANTS + 2)]
    variants = [{"key": f"v{i} (ours)", "label": f"v{i}", "formulation": "ours"}
                for i in range(MAX_COMPARED_VARIANTS + 2)]
    keys, tasks, left_out = cell_pair_tasks(pd.DataFrame(rows), variants, ["ii"])
    k = MAX_COMPARED_VARIANTS
    assert len(keys) == len(tasks) == k * (k - 1)
    assert left_out == [f"v{k} (ours)", f"v{k + 1} (ours)"]


def test_curves_and_missions_hold_every_finished_mission(built, results):
    _, data, _ = built
    ep = load_episodes([results])
    (cell,) = data["cells"]
    assert {c["key"]: c["n"] for c in cell["curves"]} == {"greedy (ours)": 6,
                                                          "coverage (ours)": 6}
    for c in cell["curves"]:
        assert c["mean"][0] == pytest.approx(1.0)  # the prior's Unc. is 1 by definition
        assert all(lo <= m <= hi for lo, m, hi in zip(c["lo"], c["mean"], c["hi"],
                                                      strict=True))
    cols, rows = data["missions"]["columns"], data["missions"]["rows"]
    assert len(rows) == len(ep) == 12
    got = {(r[cols.index("label")], r[cols.index("seed")], r[cols.index("mission_index")]):
           r[cols.index("ii")] for r in rows}
    for _, r in ep.iterrows():
        assert got[(r["label"], r["seed"], r["mission_index"])] == r["ii"]


def test_panels_are_drawn_for_mission_0_of_every_run_of_the_first_seed(built):
    out, data, done = built
    assert done["panels"] == 2  # 2 variants, mission 0 of root seed 0
    assert set(data["panels"]) == {"continuous/static/0/0"}
    assert data["panel_seed"] == 0
    for drawn in data["panels"].values():
        assert {p["key"] for p in drawn} == {"greedy (ours)", "coverage (ours)"}
        for p in drawn:
            with Image.open(out / p["file"]) as im:
                assert im.format == "PNG" and im.size[0] > 1000


def test_the_figures_panels_are_the_reports_byte_for_byte(built, results, tmp_path):
    """The report's panels are what make_figures draws for the same missions, so reproduce
    may copy them (same replay, same renderer, same PNG settings)."""
    from ippbench.figures import make_figures

    out, data, _ = built
    written = make_figures([results], tmp_path / "figures", 0, panel_seed=0)
    figure_pngs = {p.read_bytes() for p in written if p.name.startswith("panel_")
                   and p.suffix == ".png"}
    report_pngs = {(out / p["file"]).read_bytes() for drawn in data["panels"].values()
                   for p in drawn}
    assert len(report_pngs) == 2 and report_pngs == figure_pngs


def test_panels_the_figures_drew_are_copied_not_replayed(results, tmp_path, monkeypatch):
    from ippbench.figures.report import panel_stem
    from ippbench.webreport import panels as panels_module

    ep = load_episodes([results])
    row = ep[(ep["label"] == "greedy") & (ep["seed"] == 0)].iloc[0]
    figure = tmp_path / "figures" / f"{panel_stem(row, 0)}.png"
    figure.parent.mkdir()
    figure.write_bytes(b"the figure's panel")
    other = tmp_path / "figures" / "panel_of_another_run_m0.png"
    other.write_bytes(b"not this report's")
    replayed = []

    def render(task):
        replayed.append(task[2]["label"])
        return b"replayed"

    monkeypatch.setattr(panels_module, "render_panel", render)
    calls = []
    out = tmp_path / "site"
    build_report([results], out, n_panels=1, workers=1,
                 drawn=lambda: calls.append(1) or [figure, other])
    data = read_data(out)
    files = {p["key"]: (out / p["file"]).read_bytes()
             for drawn in data["panels"].values() for p in drawn}
    assert files == {"greedy (ours)": b"the figure's panel", "coverage (ours)": b"replayed"}
    assert replayed == ["coverage"] and calls == [1]


def test_provenance_names_every_run_with_its_file_digests(built, results):
    _, data, _ = built
    runs = data["provenance"]["runs"]
    assert len(runs) == 4
    for r in runs:
        run_dir = results / r["dir"]
        for name, digest in r["sha256"].items():
            assert digest == hashlib.sha256((run_dir / name).read_bytes()).hexdigest()
        assert set(r["sha256"]) == {"config.yaml", "episodes.parquet", "steps.parquet"}
        assert r["commands"] and r["commands"][0].startswith("ippbench run ")
        assert re.fullmatch(r"[0-9a-f]{8}", r["config_hash"])


def test_only_the_selected_missions_are_reported(results, tmp_path):
    ep = load_episodes([results])
    chosen = ep[ep["mission_index"] < 2]  # as a table's selection of 2 missions per seed
    out = tmp_path / "site"
    build_report([results], out, n_panels=0, workers=1, only=chosen)
    data = read_data(out)
    assert len(data["missions"]["rows"]) == len(chosen) == 8
    (cell,) = data["cells"]
    assert {c["n"] for c in cell["curves"]} == {4}
    assert {r["n_missions"] for r in cell["overview"]} == {2}
    want = paired_difference(chosen, "ii", {"label": "greedy"}, {"label": "coverage"})
    assert cell["pairs"]["greedy (ours)"]["coverage (ours)"]["ii"]["mean"] == \
        100 * want["mean"]


def test_a_rebuild_replaces_the_report_whole(results, tmp_path):
    out = tmp_path / "site"
    build_report([results], out, n_panels=0, workers=1)
    (out / "stale.txt").write_text("from the old report")
    build_report([results], out, n_panels=0, workers=1)
    assert not (out / "stale.txt").exists()
    assert [p.name for p in tmp_path.iterdir()] == ["site"]  # no temporary folder left


def test_a_failed_build_leaves_the_old_report(results, tmp_path, monkeypatch):
    out = tmp_path / "site"
    build_report([results], out, n_panels=0, workers=1)
    before = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()}

    def broken(*args, **kwargs):
        raise IppbenchError("a replay departs from its record")

    monkeypatch.setattr(site_module, "render_panels", broken)
    with pytest.raises(IppbenchError, match="departs"):
        build_report([results], out, n_panels=1, workers=1)
    assert {p: p.read_bytes() for p in out.rglob("*") if p.is_file()} == before
    assert [p.name for p in tmp_path.iterdir()] == ["site"]


@pytest.mark.usefixtures("isolate_cli")
def test_report_refuses_pooled_variants_like_tables(capsys, results, tmp_path):
    pooled = tmp_path / "pooled"
    make_results(pooled, _main)
    # the same label for a second greedy variant (per_cost=false): two variants, one label
    _main("run", f"results_dir={pooled}", "n_missions=3", "seed=0", "planner=greedy",
          "planner.params.per_cost=false", *SMALL)
    code_t, _, err_t = cli(capsys, "tables", str(pooled), "--out", str(tmp_path / "t"))
    code_r, _, err_r = cli(capsys, "report", str(pooled), "--out", str(tmp_path / "r"))
    assert_user_error(code_t, err_t, "different variants")
    assert_user_error(code_r, err_r, "different variants")
    assert err_r.strip().splitlines()[-1] == err_t.strip().splitlines()[-1]
    assert not (tmp_path / "r").exists()


@pytest.mark.usefixtures("isolate_cli")
@pytest.mark.parametrize("args, pattern", [
    (["--panels", "-1"], "--panels must be an integer >= 0, got '-1'"),
    (["--panels", "two"], "--panels must be an integer >= 0, got 'two'"),
    (["--bogus"], "unrecognized arguments: --bogus"),
])
def test_report_mistakes_are_one_line(capsys, results, tmp_path, args, pattern):
    code, _, err = cli(capsys, "report", str(results), "--out", str(tmp_path / "r"), *args)
    assert_user_error(code, err, pattern)
    assert not (tmp_path / "r").exists()


@pytest.mark.usefixtures("isolate_cli")
def test_report_refuses_paths_and_folders_it_must_not_touch(capsys, results, tmp_path):
    code, _, err = cli(capsys, "report", str(tmp_path / "nowhere"))
    assert_user_error(code, err, "does not exist")
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "thesis.tex").write_text("precious")
    code, _, err = cli(capsys, "report", str(results), "--out", str(mine))
    assert_user_error(code, err, "holds something other than an ippbench report")
    assert [p.name for p in mine.iterdir()] == ["thesis.tex"]
    afile = tmp_path / "afile"
    afile.write_text("x")
    code, _, err = cli(capsys, "report", str(results), "--out", str(afile))
    assert_user_error(code, err, "is a file, not a folder")


@pytest.mark.usefixtures("isolate_cli")
def test_report_help_is_its_own_usage(capsys):
    code, out, _ = cli(capsys, "report", "-h")
    assert code == 0
    assert out.startswith("usage: ippbench report") and "--panels N" in out
    code, out, _ = cli(capsys, "--help")
    assert "report RESULTS_DIR" in out


def test_panel_titles_and_class_names():
    row = {"label": "greedy", "planner": "greedy", "formulation": "ours",
           "mission": "continuous", "protocol": "static", "seed": 3}
    assert panel_title(row, 7, 0.31768).endswith("mission 7 · final Unc. ×100 = 31.77")
    raleigh = {"mission": {"terrain": {"path": "data:landcover_raleigh"}}}
    assert class_names(raleigh, 3) == ["non-vegetated (developed, water, sediment)",
                                       "forest",
                                       "open vegetation (agriculture, herbaceous, shrubland)"]
    assert class_names({"mission": {"terrain": {"path": None}}}, 3) == [
        "class 0", "class 1", "class 2"]
    assert class_names(raleigh, 4) == ["class 0", "class 1", "class 2", "class 3"]


def test_panel_colorbars_say_what_they_measure_and_name_classes(tmp_path):
    from ippbench.figures.panel import plot_mission_panel
    from ippbench.replay import replay_mission

    root = tmp_path / "discrete"
    _main("run", f"results_dir={root}", "n_missions=1", "mission=discrete", *SMALL)
    (run_dir,) = {p.parent for p in root.rglob("episodes.parquet")}
    replay = replay_mission(run_dir, 0)
    names = ["water", "forest", "field"]
    fig = plot_mission_panel(replay, "t", names)
    fig.canvas.draw()
    bars = [ax for ax in fig.axes if ax.get_label() == "<colorbar>"]
    assert len(bars) == 4
    wanted = set(replay.mission.spec.interesting_classes)
    marked = [f"{n} *" if i in wanted else n for i, n in enumerate(names)]
    for bar in bars[:2]:  # truth and class map: one tick per class, named
        assert [t.get_text() for t in bar.get_yticklabels()] == marked
    assert [bar.get_ylabel() for bar in bars[2:]] == ["P(cell interesting)", "entropy [nats]"]
    with pytest.raises(ValueError, match="2 class names for 3 classes"):
        plot_mission_panel(replay, "t", names[:2])
