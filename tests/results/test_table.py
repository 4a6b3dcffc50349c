"""The results table's schema: complete, in-range rows, one set of numbers per configuration and seed."""

import json

import pytest

from rtmr.core.validation import ConfigError
from rtmr.results import table
from rtmr.testing.runs import results_row, write_results


def test_rows_read_back_exactly_and_in_a_stable_order(tmp_path):
    rows = [results_row("full", 1, 939 / 2048), results_row("freeze", 0, 0.5, plans=1.0),
            results_row("full", 0, 1923 / 2048, timeout=3 / 2048)]
    path = write_results(tmp_path / "runs.csv", rows)
    df = table.read(path)
    assert list(df.columns) == list(table.COLUMNS)
    assert [(m, s) for m, s in zip(df["method"], df["seed"])] == [("freeze", 0), ("full", 0), ("full", 1)]
    assert df["success_rate"].iloc[1] == 1923 / 2048 and df["timeout_rate"].iloc[1] == 3 / 2048  # exact, not rounded
    assert df["deterministic"].tolist() == [True] * 3 and "true" in path.read_text()


@pytest.mark.parametrize("column, value, message", [
    ("success_rate", 1.2, "success_rate=1.2 is not allowed"),
    ("plans_per_episode", -1.0, "plans_per_episode=-1.0 is not allowed"),
    ("env", "warehouse", "registered environment with its version"),
    ("options", "plan_cost=0.05", "a JSON object of settings"),
    ("preset", "huge", "one of smoke"),
    ("method", "fixed-0", "a method rtmr trains"),
    ("seed", -1, "seed=-1 is not allowed"),
    ("episodes", 0, "episodes=0 is not allowed"),
    ("delay", "soon", "a δ as rtmr evaluate"),
    ("deterministic", "maybe", "true or false"),
    ("date", "yesterday", "an ISO date"),
    ("machine", "", "no cell may be empty"),
])
def test_a_row_with_a_missing_or_out_of_range_value_is_refused_naming_it(column, value, message):
    bad = {**results_row(seed=1), column: value}
    with pytest.raises(ConfigError, match=message):
        table.frame([results_row(), bad])
    with pytest.raises(ConfigError, match="line 3"):  # the line of the file it is on
        table.frame([results_row(), bad])


def test_rates_must_account_for_every_episode():
    with pytest.raises(ConfigError, match="every episode ends one way"):
        table.frame([results_row(success=0.5, collision_rate=0.1)])


def test_two_rows_of_one_configuration_and_seed_that_disagree_are_refused_equal_ones_kept_once(tmp_path):
    with pytest.raises(ConfigError, match="disagree on success_rate"):
        table.frame([results_row(success=0.9), results_row(success=0.8)])
    same = table.combine([table.frame([results_row(date="2026-12-19")]), table.frame([results_row(date="2026-12-14")])])
    assert len(same) == 1 and same["date"].iloc[0] == "2026-12-14"  # the first publication
    other_config = table.frame([results_row(success=0.9), results_row(success=0.8, options='{"plan_cost": 0.05}'),
                                results_row(success=0.8, deterministic=False)])
    assert len(other_config) == 3
    path = write_results(tmp_path / "runs.csv", [results_row(success=0.9)])
    with pytest.raises(ConfigError, match="disagree"):
        table.append(path, [results_row(success=0.7)])
    assert table.read(path)["success_rate"].tolist() == [0.9]  # refused before anything was written
    assert len(table.append(path, [results_row(seed=1)])) == 2


def test_a_run_repeated_on_another_machine_is_its_own_row_and_a_selection_keeps_the_first_unless_asked():
    from rtmr.results.select import Selection

    first = results_row(success=0.9, date="2026-12-15", machine="Intel (Sapphire Rapids class), 2 cores")
    again = results_row(success=0.8, date="2026-12-21", machine="AMD EPYC, 2 cores")
    df = table.combine([table.frame([again]), table.frame([first])])
    assert len(df) == 2  # two machines' numbers for one configuration and seed, both kept
    assert Selection.parse().apply(df)["success_rate"].tolist() == [0.9]  # the row published first
    assert Selection.parse(machine="AMD EPYC, 2 cores").apply(df)["success_rate"].tolist() == [0.8]
    with pytest.raises(ConfigError, match="disagree on success_rate"):  # one machine, two numbers: refused
        table.frame([again, {**again, "success_rate": 0.7, "collision_rate": 0.3}])


def test_options_are_canonical_json_and_a_file_of_another_form_is_refused(tmp_path):
    df = table.frame([results_row(options='{"view_size": 16, "robot_routes": "floor"}')])
    assert df["options"].iloc[0] == json.dumps({"robot_routes": "floor", "view_size": 16})
    old = tmp_path / "old.csv"
    old.write_text("env,method,seed,success_rate\nwarehouse,full,0,0.9\n")
    with pytest.raises(ConfigError, match="not a results table .no options"):
        table.read(old)
    with pytest.raises(ConfigError, match="cannot be read"):
        table.read(tmp_path / "missing.csv")


def test_a_configuration_is_recorded_under_the_registered_version_it_equals():
    from rtmr import registry

    assert registry.identity("Warehouse-v1", 0.01, {"collision_refund": 1.0}) == ("Warehouse-v2", {})
    assert registry.identity("Warehouse-v2", 0.05, {"collision_refund": 0.0}) == ("Warehouse-v1", {"plan_cost": 0.05})
    assert registry.identity("Warehouse-v0", 0.01, {"plan_view": "ahead", "view_size": 10}) == \
        ("Warehouse-v1", {"view_size": 10})
    assert registry.identity("evade", 0.01, {}) == ("Evade-v2", {})


def test_exact_gives_back_the_count_a_rounded_mean_came_from():
    assert table.exact(0.932617, 2048) == 1910 / 2048
    assert table.exact(308.428, 2048) == 308.428  # ambiguous at this precision: kept as written


def test_the_published_table_passes_the_schema_and_is_what_the_migration_writes(tmp_path):
    import pathlib

    root = pathlib.Path(__file__).resolve().parents[2]
    published = table.read(root / "docs" / "results" / "runs.csv")
    assert len(published) > 200 and set(published["machine"]) == {
        "Intel (Sapphire Rapids class), 2 cores", "AMD EPYC, 2 cores", "AMD EPYC (family 26 model 2, AVX-512), 2 cores"}
    assert table.to_csv(published) == (root / "docs" / "results" / "runs.csv").read_text()
