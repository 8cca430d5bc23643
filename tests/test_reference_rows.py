"""Reference rows of a table and one planner benchmarked against them.

A tiny experiment (coverage and greedy under prev on the small continuous and discrete
missions, Static, root seed 3, 3 missions) is run with the sweeps ``ippbench reproduce``
runs and exported with ``--export-reference``, once per module. Against its rows:
``ippbench reproduce tiny planner=…`` runs only the named planner; its paired differences
equal a hand computation from the rows; a user's plugin written by ``ippbench
new-planner`` appears as an extra row, and an edit of its code recomputes; a damaged file,
other missions and bad input are each one line with nothing written.

The plugin is made importable for the sweeps' subprocesses as pip would install it
(the package folder and a ``.dist-info`` with its entry point on ``PYTHONPATH``), and
registered in this process as the registry reads that entry point (the same distribution
name and version, so both sides compute one code identity). About 30 s.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from ippbench import reference
from ippbench import reproduce as rp
from ippbench.errors import IppbenchError
from ippbench.planners.greedy import GreedyPlanner
from ippbench.registry import PlannerEntry, registry

from cli_helpers import SMALL, assert_user_error, cli

pytestmark = [pytest.mark.unit, pytest.mark.usefixtures("isolate_cli")]

#: The sweeps run in this process's launcher, one job after another (no worker pool).
LAUNCH = [*SMALL[1:], "hydra/launcher=basic"]
PLUGIN, DIST = "bench_probe", "ippbench-bench-probe"
LOCAL = "bench_local_only"


class LocalPlanner(GreedyPlanner):
    """A planner only this process knows (``register()``, no entry point)."""

    name = LOCAL
TINY = ("title: tiny\ntables: [table1]\nruns:\n"
        "  - {planner: 'coverage,greedy', formulation: prev, mission: 'continuous,discrete',"
        " protocol: static}\n"
        "quick: {seeds: [3], n_missions: 3}\n")


def install_plugin(root: Path) -> Path:
    """The scaffolded plugin under ``root`` with the ``.dist-info`` pip would write (its
    metadata, top-level package and entry point); returns the planner module's file."""
    from ippbench.scaffold import write_package

    write_package(PLUGIN, root / "src")
    site = root / "site"
    shutil.copytree(root / "src" / PLUGIN, site / PLUGIN)
    info = site / f"{DIST.replace('-', '_')}-0.1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {DIST}\nVersion: 0.1.0\n")
    (info / "top_level.txt").write_text(f"{PLUGIN}\n")
    (info / "entry_points.txt").write_text(
        f"[ippbench.planners]\n{PLUGIN} = {PLUGIN}.planner:BenchProbePlanner\n")
    return site / PLUGIN / "planner.py"


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """The tiny experiment's results, their reference rows and the installed plugin."""
    from hydra.core.config_store import ConfigStore

    store, before = ConfigStore.instance().repo, set(ConfigStore.instance().repo)
    tmp = tmp_path_factory.mktemp("reference")
    (tmp / "conf" / "experiment").mkdir(parents=True)
    (tmp / "conf" / "experiment" / "tiny.yaml").write_text(TINY)
    mp = pytest.MonkeyPatch()
    mp.setattr(rp, "conf_dir", lambda: tmp / "conf")
    planner_py = install_plugin(tmp / "plugin")
    site = str(planner_py.parents[1])
    mp.setenv("PYTHONPATH", os.pathsep.join(filter(None, [site, os.environ.get("PYTHONPATH")])))
    mp.syspath_prepend(site)
    # what the registry reads from the entry point when the package is installed before
    # the process starts; a planner registered in this process only is another case
    registry._entries[PLUGIN] = PlannerEntry(PLUGIN, f"{PLUGIN}.planner:BenchProbePlanner",
                                             f"entry point of {DIST}", (DIST, "0.1.0"))
    registry.register(LOCAL, LocalPlanner, source="register() in a test")
    out, ref = tmp / "out", tmp / "ref"
    exp = rp.load_experiment("tiny")
    for cmd in rp.sweep_commands(exp, True, (out / "results").resolve(), LAUNCH):
        subprocess.run(cmd, check=True, capture_output=True, timeout=300)
    rp.reproduce(["tiny", "--quick", "--out", str(out), "--export-reference",
                  "--reference", str(ref)])
    yield {"tmp": tmp, "out": out, "ref": ref, "planner_py": planner_py}
    registry._entries.pop(PLUGIN, None)
    registry._entries.pop(LOCAL, None)
    mp.undo()
    for key in set(store) - before - {"hydra"}:
        del store[key]


def bench(capsys, tiny, *args: str, out: Path | None = None, ref: Path | None = None
          ) -> tuple[int, str, str]:
    return cli(capsys, "reproduce", "tiny", "--quick", "--out", str(out or tiny["out"]),
               "--reference", str(ref or tiny["ref"]), *LAUNCH, *args)


def results_rows(out: Path) -> pd.DataFrame:
    return pd.concat([pd.read_parquet(f) for f in (out / "results").rglob("episodes.parquet")],
                     ignore_index=True)


def test_export_writes_the_rows_with_their_digests_and_missions(tiny):
    """The manifest's SHA-256 are those of the files' bytes; the rows are the 2 planners x
    2 cells x 3 missions of the run, their steps 0..n_steps each; every cell carries the
    mission hash its rows were flown with."""
    folder = tiny["ref"] / "tiny"
    man = json.loads((folder / "manifest.json").read_text())
    for name in ("episodes.parquet", "steps.parquet"):
        assert man["files"][name]["sha256"] == hashlib.sha256(
            (folder / name).read_bytes()).hexdigest()
    eps = pd.read_parquet(folder / "episodes.parquet")
    steps = pd.read_parquet(folder / "steps.parquet")
    assert list(eps.columns) == list(reference.EPISODE_COLUMNS)
    assert len(eps) == 12 and man["files"]["episodes.parquet"]["rows"] == 12
    assert len(steps) == int((eps["n_steps"] + 1).sum())
    assert man["profile"] == {"seeds": [3], "n_missions": 3}
    run = results_rows(tiny["out"])
    hashes = run.groupby(["mission", "protocol"])["mission_hash"].unique()
    assert {(c["mission"], c["protocol"]): c["mission_hash"] for c in man["cells"]} == \
        {k: v[0] for k, v in hashes.items()}
    assert sorted((v["label"], v["formulation"]) for v in man["variants"]) == \
        [("coverage", "prev"), ("greedy", "prev")]
    ref = reference.load_reference("tiny", tiny["ref"])
    pd.testing.assert_frame_equal(ref.episodes, eps)


def test_paired_differences_equal_a_hand_computation(tiny, capsys):
    """`planner=greedy planner.label=mine` (greedy scoring per move) runs only its own 6
    missions; its difference against each reference planner is the mean over the paired
    missions of (its II − theirs) x 100, computed here with pandas from the rows."""
    n_before = len(results_rows(tiny["out"]))
    code, _, err = bench(capsys, tiny, "planner=greedy", "planner.label=mine",
                           "planner.params.per_cost=false")
    assert code == 0, err
    rows = results_rows(tiny["out"])
    assert len(rows) == n_before + 6 and (rows["label"] == "mine").sum() == 6
    mine = rows[rows["label"] == "mine"]
    ref = pd.read_parquet(tiny["ref"] / "tiny" / "episodes.parquet")
    got = pd.read_csv(tiny["out"] / "tiny_mine" / "paired.csv")
    assert len(got) == 4  # 2 cells x (coverage, greedy)
    keys = ["mission", "protocol", "seed", "mission_index"]
    for r in got.itertuples():
        theirs = ref[(ref["label"] == r.b_label) & (ref["mission"] == r.mission)]
        m = mine.merge(theirs, on=keys, suffixes=("_a", "_b"))
        assert r.n == len(m) == 3 and r.a_label == "mine"
        assert r.mean == pytest.approx(100 * (m["ii_a"] - m["ii_b"]).mean(), abs=1e-9)
        assert r.lo <= r.mean <= r.hi
        assert r.flags == "few pairs (n<10); one seed"
    tex = (tiny["out"] / "tiny_mine" / "table1.tex").read_text()
    row = next(ln for ln in tex.splitlines() if ln.startswith(r" & mine$^\dagger$ (prev)"))
    cont = mine[mine["mission"] == "continuous"]["ii"].mean() * 100
    assert row.split(" & ")[2].startswith(f"{cont:.1f}")
    assert "Greedy (prev)" in tex and "Coverage (prev)" in tex
    md = (tiny["out"] / "tiny_mine" / "paired.md").read_text()
    assert md.count("| mine (prev) − ") == 4 and md.count("| A − B (ii ×100) |") == 1
    figures = {p.name for p in (tiny["out"] / "tiny_mine" / "figures").iterdir()}
    assert {"unc_curves_continuous_static.png", "forest_ii.png"} <= figures


def test_a_users_plugin_is_an_extra_row_and_an_edit_recomputes(tiny, capsys):
    """The scaffolded planner, run by name, gets its row and its paired differences; after
    an edit of its code (name, version and parameters unchanged) the same command runs
    its missions again under a new identity and compares those rows only."""
    code, _, err = bench(capsys, tiny, f"planner={PLUGIN}")
    assert code == 0, err
    folder = tiny["out"] / f"tiny_{PLUGIN}"
    tex = (folder / "table1.tex").read_text()
    assert r" & bench\_probe$^\dagger$ (prev)" in tex
    first = pd.read_csv(folder / "paired.csv")
    assert sorted(first["b_label"]) == ["coverage", "coverage", "greedy", "greedy"]
    runs = {p.parent for p in (tiny["out"] / "results").rglob("episodes.parquet")
            if (pd.read_parquet(p)["planner"] == PLUGIN).all()}
    assert len(runs) == 2

    text = tiny["planner_py"].read_text()
    old = "scores = one_step_scores(ctx, self.formulation, actions)"
    tiny["planner_py"].write_text(text.replace(old, old[:-1] + ", per_cost=False)"))
    code, _, err = bench(capsys, tiny, f"planner={PLUGIN}")
    assert code == 0, err
    after = {p.parent for p in (tiny["out"] / "results").rglob("episodes.parquet")
             if (pd.read_parquet(p)["planner"] == PLUGIN).all()}
    assert len(after - runs) == 2  # both cells ran again, in new run directories
    second = pd.read_csv(folder / "paired.csv")
    assert (second["n"] == 3).all()  # the new rows only, never both codes pooled
    new = results_rows(tiny["out"])
    new = new[new["config_hash"].isin({d.name.split("-")[-1] for d in after - runs})]
    ref = pd.read_parquet(tiny["ref"] / "tiny" / "episodes.parquet")
    r = second[(second["mission"] == "discrete") & (second["b_label"] == "greedy")].iloc[0]
    theirs = ref[(ref["label"] == "greedy") & (ref["mission"] == "discrete")]
    m = new.merge(theirs, on=["mission", "seed", "mission_index"], suffixes=("_a", "_b"))
    assert len(m) == 3
    assert r["mean"] == pytest.approx(100 * (m["ii_a"] - m["ii_b"]).mean(), abs=1e-9)
    assert r["mean"] != first[(first["mission"] == "discrete")
                              & (first["b_label"] == "greedy")]["mean"].iloc[0]


def test_a_damaged_or_missing_reference_is_refused_in_one_line(tiny, capsys, tmp_path):
    bad = tmp_path / "ref"
    shutil.copytree(tiny["ref"], bad)
    f = bad / "tiny" / "episodes.parquet"
    data = bytearray(f.read_bytes())
    data[len(data) // 2] ^= 0xFF
    f.write_bytes(bytes(data))
    out = tmp_path / "out"
    code, _, err = bench(capsys, tiny, "planner=greedy", "planner.label=x", out=out, ref=bad)
    assert_user_error(code, err, "episodes.parquet' is damaged (SHA-256")
    with pytest.raises(IppbenchError, match="is damaged"):
        reference.load_reference("tiny", bad)
    code, _, err = bench(capsys, tiny, "planner=greedy", "planner.label=x", out=out,
                         ref=tmp_path / "none")
    assert_user_error(code, err, "no reference rows of tiny are shipped")
    assert "--export-reference" in err
    assert not out.exists()


def test_other_missions_are_refused_before_anything_runs(tiny, capsys, tmp_path):
    """A mission override changes the missions' hash: refused, nothing run or written."""
    out = tmp_path / "out"
    code, _, err = bench(capsys, tiny, "planner=greedy", "planner.label=x",
                         "mission.budget_s=29", out=out)
    assert_user_error(code, err, "the reference rows of tiny were made with other missions: "
                                 "continuous/static has mission hash")
    assert not out.exists()


def test_bad_input_is_one_line_and_writes_nothing(tiny, capsys, tmp_path):
    out = tmp_path / "out"
    only_continuous = tmp_path / "cont"
    ref = reference.load_reference("tiny", tiny["ref"])
    eps = ref.episodes[ref.episodes["feature"] == "continuous"]
    reference.write_reference("tiny", eps, ref.steps, ref.manifest["profile"],
                              only_continuous, {})
    for args, message, where in [
        (["planner=gredy"], "unknown planner 'gredy'", None),
        (["planner=greedy"], "label 'greedy' names a reference row of tiny", None),
        (["planner=greedy", "planner.label=x", "seed=7"], "'seed=7' cannot be set", None),
        (["planner=greedy", "planner.label=x"], "is the reference variant greedy (prev) of "
                                                "tiny itself", None),
        (["planner=greedy", "planner.label=x", "planner.params.per_cost=true,false"],
         "is a sweep", None),
        (["planner=greedy", "planner.label=x", "planner.params.nope=1"],
         "planner=greedy cannot run continuous/static", None),
        (["planner=rl_ours", "formulation=prev"],
         "serves formulation ours only, not 'prev'", None),
        (["planner=rl_base_d"], "flies discrete missions only; the cells of tiny are "
                                "continuous/static", only_continuous),
        (["planner=greedy", "planner.label=x", "--export-reference"], "takes no planner=",
         None),
        ([f"planner={LOCAL}"], f"planner {LOCAL!r} is registered in this process only", None),
    ]:
        code, _, err = bench(capsys, tiny, *args, out=out, ref=where)
        assert_user_error(code, err, message)
        assert not out.exists(), args


def test_a_profile_the_rows_do_not_cover_is_refused(tiny):
    ref = reference.load_reference("tiny", tiny["ref"])
    eps, steps = ref.covering([3], 2)
    assert set(eps["mission_index"]) == {0, 1} and set(steps["mission_index"]) == {0, 1}
    with pytest.raises(IppbenchError, match=r"cover root seeds \[3\] x 3 missions per cell, "
                                            r"not seeds \[3, 4, 5\] x 100"):
        ref.covering([3, 4, 5], 100)
    assert np.array_equal(sorted(eps["seed"].unique()), [3])


def test_export_refuses_incomplete_results_and_overrides(tiny, tmp_path):
    with pytest.raises(IppbenchError, match="results are incomplete"):  # the full profile
        rp.reproduce(["tiny", "--out", str(tiny["out"]), "--export-reference",
                      "--reference", str(tmp_path / "ref")])
    with pytest.raises(IppbenchError, match=r"an override .* changes nothing"):
        rp.reproduce(["tiny", "--quick", "--out", str(tiny["out"]), "--export-reference",
                      "mission.budget_s=29"])
    assert not (tmp_path / "ref").exists()


@pytest.mark.parametrize("table", ["table1", "table2", "table3"])
def test_the_shipped_rows_verify_or_the_command_says_how_to_make_them(table, capsys,
                                                                       tmp_path, monkeypatch):
    """Rows shipped in the package pass their SHA-256 check, cover the table's full
    profile and every cell of its jobs; a table without them is refused by the command in
    one line that names the two commands making them, with nothing written."""
    from ippbench.resources import conf_dir

    monkeypatch.setattr(rp, "conf_dir", conf_dir)  # the shipped experiments, not tiny
    exp = rp.load_experiment(table)
    if (reference.default_root() / table / "manifest.json").is_file():
        ref = reference.load_reference(table)
        assert (ref.seeds, ref.n_missions) == (exp.full.seeds, exp.full.n_missions)
        assert {(c["mission"], c["protocol"]) for c in ref.cells()} == \
            {(j["mission"], j["protocol"]) for j in rp.jobs(exp)}
        assert len(ref.episodes) == len(rp.jobs(exp)) * len(ref.seeds) * ref.n_missions
    else:
        out = tmp_path / "out"
        code, _, err = cli(capsys, "reproduce", table, "planner=greedy", "planner.label=x",
                           "--out", str(out))
        assert_user_error(code, err, f"no reference rows of {table} are shipped")
        assert f"ippbench reproduce {table} --out DIR --export-reference" in err
        assert not out.exists()
