"""rtmr table: one table from the seeds of several sources (folders and published per-run tables)."""

import csv

import numpy as np
import pytest

from rtmr.core.validation import ConfigError
from rtmr.eval.combine import table
from rtmr.eval.tables import runs_csv
from rtmr.testing.runs import fake_evaluation as write_eval

ROW = {"collision_rate": 0.1, "timeout_rate": 0.0, "plans_per_episode": 3.0, "plans_delivered_per_episode": 3.0,
       "plans_discarded_per_episode": 0.0, "mean_length": 100.0, "episodes": 16}


def published(path, method, successes):
    rows = [{**ROW, "seed": s, "success_rate": v} for s, v in successes.items()]
    path.write_text(runs_csv("warehouse", {method: rows}, "20", True))
    return path


def test_seeds_of_a_published_table_and_a_new_folder_make_one_table(tmp_path, capsys):
    old = published(tmp_path / "runs.csv", "full", {0: 0.90, 1: 0.92, 2: 0.94})
    new = tmp_path / "new"
    for seed in (3, 4):
        write_eval(new, "full", seed, 0.96, 0.0, plans=2.0)
    write_eval(new, "freeze", 3, 0.5, 0.1, plans=1.0)
    write_eval(new, "full", 5, 0.0, 0.0, episodes=32)  # another evaluation: not this table's
    out = tmp_path / "table"
    results = table((str(old), str(new)), out=str(out), episodes=16, note="Preset `medium`.")
    assert [s["seed"] for s in results["full"]] == [0, 1, 2, 3, 4] and [s["seed"] for s in results["freeze"]] == [3]
    md = (out / "warehouse" / "table.md").read_text()
    assert md == capsys.readouterr().out
    mean = np.mean([90, 92, 94, 96, 96])
    assert f"| Full Method | {mean:.2f} ± " in md and "| Freeze While Planning | 50.00% |" in md
    assert "Preset `medium`. Seeds: freeze 3; full 0,1,2,3,4." in md and "deterministic policy" in md
    with open(out / "warehouse" / "runs.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [(r["method"], r["seed"]) for r in rows] == [("freeze", "3")] + [("full", str(s)) for s in range(5)]
    assert (out / "warehouse" / "metrics.png").stat().st_size > 0
    again = table((str(out / "warehouse" / "runs.csv"),), out=str(tmp_path / "again"), episodes=16)
    for method, rows in results.items():  # the written per-run table reads back as the same seeds
        assert [s["seed"] for s in again[method]] == [s["seed"] for s in rows]
        for key in ("success_rate", "collision_rate", "plans_per_episode"):
            assert [s[key] for s in again[method]] == pytest.approx([s[key] for s in rows])


def test_table_refuses_conflicts_missing_sources_and_an_out_that_holds_a_source(tmp_path):
    old = published(tmp_path / "runs.csv", "full", {0: 0.90})
    new = tmp_path / "new"
    write_eval(new, "full", 0, 0.5, 0.0)
    with pytest.raises(ConfigError, match="full seed 0 differs"):
        table((str(old), str(new)), out=str(tmp_path / "t"), episodes=16)
    with pytest.raises(ConfigError, match="neither a runs.csv nor a folder"):
        table((str(tmp_path / "missing"),), out=str(tmp_path / "t"), episodes=16)
    with pytest.raises(ConfigError, match="out='.*' is not allowed: it holds the source"):
        table((str(new),), out=str(new), episodes=16)
    with pytest.raises(ConfigError, match="holds the source"):
        table((str(tmp_path / "runs.csv"),), out=str(tmp_path), episodes=16)
    with pytest.raises(ConfigError, match="no evaluations of warehouse"):
        table((str(new),), out=str(tmp_path / "t"), episodes=2048)
    with pytest.raises(ConfigError, match="one environment"):
        table((str(new),), out=str(tmp_path / "t"), env="both")
    assert not (tmp_path / "t").exists()
