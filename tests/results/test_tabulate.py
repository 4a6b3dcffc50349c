"""rtmr table: one configuration's table from the rows of several sources (folders and results tables)."""

import numpy as np
import pytest

from rtmr.core.validation import ConfigError
from rtmr.results import table as results_table
from rtmr.results.tabulate import table
from rtmr.testing.runs import fake_evaluation as write_eval
from rtmr.testing.runs import results_row, write_results


def published(path, method, successes):
    return write_results(path, [results_row(method, s, v, plans=3.0, preset="smoke") for s, v in successes.items()])


def test_seeds_of_a_published_table_and_a_new_folder_make_one_table(tmp_path, capsys):
    old = published(tmp_path / "runs.csv", "full", {0: 0.90, 1: 0.92, 2: 0.94})
    new = tmp_path / "new"
    for seed in (3, 4):
        write_eval(new, "full", seed, 0.96, 0.0, plans=2.0)
    write_eval(new, "freeze", 3, 0.5, 0.1, plans=1.0)
    write_eval(new, "full", 5, 0.0, 0.0, episodes=32)  # another evaluation: not this table's
    out = tmp_path / "table"
    rows = table((str(old), str(new)), out=str(out), episodes=16, note="Made in a test.")
    assert [(m, s) for m, s in zip(rows["method"], rows["seed"])] == [("freeze", 3)] + [("full", s) for s in range(5)]
    md = (out / "table.md").read_text()
    assert md == capsys.readouterr().out
    mean = np.mean([90, 92, 94, 96, 96])
    assert f"| Full Method | {mean:.2f} ± " in md and "| Freeze While Planning | 50.00% |" in md
    assert "Made in a test. Warehouse-v2, preset `smoke`. Seeds: freeze 3; full 0,1,2,3,4." in md
    assert "deterministic policy" in md and "Machine: Test CPU, 2 cores." in md
    written = results_table.read(out / "runs.csv")
    assert written.equals(results_table.sort(rows))
    assert (out / "metrics.png").stat().st_size > 0
    again = table((str(out / "runs.csv"),), out=str(tmp_path / "again"), episodes=16)
    assert again.equals(written)


def test_filters_pick_one_configuration_and_a_mix_is_refused_with_the_flags_of_each(tmp_path):
    rows = [results_row("full", 0, 0.9), results_row("full", 0, 0.7, options='{"view_size": 16}'),
            results_row("full", 1, 0.8, options='{"view_size": 16}')]
    source = write_results(tmp_path / "runs.csv", rows)
    with pytest.raises(ConfigError, match="(?s)picks 2 configurations.*2 rows: .*--options '{\"view_size\": 16}'.*1 rows: .*--options '{}'"):
        table((str(source),), out=str(tmp_path / "t"))
    picked = table((str(source),), out=str(tmp_path / "t"), options='{"view_size": 16}', figure=False)
    assert list(picked["seed"]) == [0, 1] and not (tmp_path / "t" / "metrics.png").exists()
    assert "Warehouse-v2 with {\"view_size\": 16}" in (tmp_path / "t" / "table.md").read_text()
    one = table((str(source),), out=str(tmp_path / "u"), options='{"view_size": 16}', seeds=("0-1", "full=1"))
    assert list(one["seed"]) == [1]
    with pytest.raises(ConfigError, match="seeds='x' is not allowed"):
        table((str(source),), out=str(tmp_path / "v"), seeds=("x",))


def test_table_refuses_conflicts_missing_sources_and_an_out_that_holds_a_source(tmp_path):
    old = published(tmp_path / "runs.csv", "full", {0: 0.90})
    new = tmp_path / "new"
    write_eval(new, "full", 0, 0.5, 0.0)
    with pytest.raises(ConfigError, match="disagree on success_rate"):
        table((str(old), str(new)), out=str(tmp_path / "t"), episodes=16)
    with pytest.raises(ConfigError, match="no such file or folder"):
        table((str(tmp_path / "missing"),), out=str(tmp_path / "t"), episodes=16)
    with pytest.raises(ConfigError, match="out='.*' is not allowed: it holds the source"):
        table((str(new),), out=str(new), episodes=16)
    with pytest.raises(ConfigError, match="holds the source"):
        table((str(tmp_path / "runs.csv"),), out=str(tmp_path), episodes=16)
    with pytest.raises(ConfigError, match="no results in .* for .*episodes=2048"):
        table((str(new),), out=str(tmp_path / "t"), episodes=2048)
    with pytest.raises(ConfigError, match="unknown environment 'both'"):
        table((str(new),), out=str(tmp_path / "t"), env="both")
    assert not (tmp_path / "t").exists()
