"""Results of one sweep split over machines or directories pool by run identity (config hash
and mission index), never by directory name: a mission found twice counts once if the copies
agree, and is an error naming both places if they do not."""

from __future__ import annotations

import shutil

import numpy as np
import pandas as pd
import pytest

from ippbench.aggregate import aggregate, merge_by_identity
from ippbench.errors import IppbenchError
from ippbench.results import load_episodes

from cli_helpers import SMALL, assert_user_error, cli, run_dirs

pytestmark = [pytest.mark.unit, pytest.mark.usefixtures("isolate_cli")]

WALL_CLOCK = ["replan_time_median_s", "replan_time_mean_s"]


def rows(config_hash: str, indices: list[int], **values) -> pd.DataFrame:
    """Episode rows of one run (the columns the merge looks at, plus a metric)."""
    n = len(indices)
    base = {"label": "greedy", "config_hash": config_hash, "seed": 0,
            "mission_index": indices, "ii": [0.1 * (i + 1) for i in indices],
            "rmse": [np.nan] * n, "replan_time_median_s": [0.01] * n,
            "replan_time_mean_s": [0.01] * n}
    return pd.DataFrame({**base, **values})


# --- the merge itself, on hand-made tables ---------------------------------------------------
def test_a_mission_in_two_places_counts_once_with_the_first_places_timing():
    a = rows("aaaa0000", [0, 1])
    b = rows("aaaa0000", [1, 2], replan_time_median_s=[0.5, 0.5])  # slower machine
    merged = merge_by_identity([("A/episodes.parquet", a), ("B/episodes.parquet", b)])
    # missions 0, 1 from A, mission 2 from B: three missions, mission 1 once
    assert merged["mission_index"].tolist() == [0, 1, 2]
    assert merged["ii"].tolist() == pytest.approx([0.1, 0.2, 0.3])
    assert merged["replan_time_median_s"].tolist() == [0.01, 0.01, 0.5]  # mission 1: A's
    assert list(merged.columns) == list(a.columns)  # no bookkeeping column left


def test_other_runs_with_the_same_mission_index_are_all_kept():
    merged = merge_by_identity([("A", rows("aaaa0000", [0])), ("B", rows("bbbb0000", [0]))])
    assert sorted(merged["config_hash"]) == ["aaaa0000", "bbbb0000"]


def test_copies_that_differ_only_in_the_last_digits_are_one_mission():
    b = rows("aaaa0000", [0], ii=[0.1 * (1 + 1e-12)])  # another summation order
    assert len(merge_by_identity([("A", rows("aaaa0000", [0])), ("B", b)])) == 1


def test_copies_with_different_values_are_an_error_naming_both_places():
    b = rows("aaaa0000", [0, 1], ii=[0.1, 0.25])
    with pytest.raises(IppbenchError) as err:
        merge_by_identity([("A/episodes.parquet", rows("aaaa0000", [0, 1])),
                           ("B/episodes.parquet", b)])
    msg = str(err.value)
    assert "mission 1 of run aaaa0000 (label 'greedy', seed 0)" in msg
    assert "'A/episodes.parquet' and 'B/episodes.parquet'" in msg
    assert "ii: 0.2 vs 0.25" in msg and "leave one place out" in msg


def test_copies_under_two_labels_are_an_error_that_says_how_to_relabel():
    b = rows("aaaa0000", [0], label=["greedy-2"])
    with pytest.raises(IppbenchError, match=r"label: 'greedy' vs 'greedy-2'.*planner\.label"):
        merge_by_identity([("A", rows("aaaa0000", [0])), ("B", b)])


# --- the command line: summarize / tables over several directories ---------------------------
def run(capsys, results, *extra: str) -> None:
    code, _, err = cli(capsys, "run", f"results_dir={results}", *SMALL, *extra)
    assert code == 0, err


def results_of(episodes: pd.DataFrame) -> pd.DataFrame:
    """The table without its wall-clock columns, in identity order."""
    return episodes.drop(columns=WALL_CLOCK).sort_values(
        ["config_hash", "mission_index"], ignore_index=True)


@pytest.fixture
def split(capsys, tmp_path):
    """One sweep (seeds 0 and 1) run in one place, and the same split over two machines:
    A ran seed 0 (2 missions), B ran seed 1 and seed 0 again with 3 missions (so missions
    0 and 1 of seed 0 are in both places)."""
    one, a, b = tmp_path / "one", tmp_path / "A", tmp_path / "B"
    run(capsys, one, "seed=0", "n_missions=3")
    run(capsys, one, "seed=1", "n_missions=2")
    run(capsys, a, "seed=0", "n_missions=2")
    run(capsys, b, "seed=1", "n_missions=2")
    run(capsys, b, "seed=0", "n_missions=3")
    return one, a, b


def test_a_sweep_split_over_two_directories_pools_as_if_run_in_one(capsys, split):
    one, a, b = split
    pooled = load_episodes([a, b])
    assert len(pooled) == 5  # 3 + 2 missions, the two of seed 0 in both places once
    pd.testing.assert_frame_equal(results_of(pooled), results_of(load_episodes([one])))
    # the summary counts every mission once: seed 0 has 3 missions, seed 1 has 2
    agg = aggregate(pooled)
    assert int(agg["n_seeds"].iloc[0]) == 2 and int(agg["n_missions"].iloc[0]) == 2
    per_seed = pooled.groupby("seed")["ii"].mean()
    assert agg["ii_mean"].iloc[0] == pytest.approx(per_seed.mean())
    code, out, err = cli(capsys, "summarize", str(a), str(b))
    assert code == 0, err
    code, out_one, _ = cli(capsys, "summarize", str(one))
    ii_column = out.splitlines()[1].split().index("ii")
    assert out.splitlines()[2].split()[ii_column] == out_one.splitlines()[2].split()[ii_column]


@pytest.fixture
def one_run(capsys, tmp_path):
    """A results folder holding one run (2 missions) and that run's directory."""
    run(capsys, tmp_path / "A", "n_missions=2")
    (run_dir,) = run_dirs(tmp_path / "A")
    return tmp_path / "A", run_dir


def test_directory_names_do_not_matter(one_run, tmp_path):
    """A run copied under another name, and a folder given twice, are the same missions."""
    a, run_dir = one_run
    shutil.copytree(run_dir, tmp_path / "elsewhere" / "renamed-copy")
    pooled = load_episodes([a, tmp_path / "elsewhere", a])
    pd.testing.assert_frame_equal(results_of(pooled), results_of(load_episodes([a])))


def test_a_copy_with_other_values_is_refused_naming_both_files(capsys, one_run, tmp_path):
    a, run_dir = one_run
    copy = tmp_path / "C" / "copy"
    shutil.copytree(run_dir, copy)
    ep = pd.read_parquet(copy / "episodes.parquet")
    ep.loc[ep["mission_index"] == 1, "ii"] += 0.01  # an altered result
    ep.to_parquet(copy / "episodes.parquet", index=False)
    for command in (["summarize"], ["tables", "--out", str(tmp_path / "t")]):
        code, _, err = cli(capsys, *command, str(a), str(tmp_path / "C"))
        assert_user_error(code, err, f"mission 1 of run {ep['config_hash'].iloc[0]}")
        assert f"{str(run_dir / 'episodes.parquet')!r} and " \
               f"{str(copy / 'episodes.parquet')!r}" in err
    assert not (tmp_path / "t").exists()  # nothing written
