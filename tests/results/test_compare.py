"""rtmr compare: paired differences over seeds, with Student-t intervals, from results rows."""

import math

import numpy as np
import pytest
from scipy import stats

from rtmr.core.validation import ConfigError
from rtmr.results.compare import compare
from rtmr.results.report import pair
from rtmr.testing.runs import fake_evaluation as write_eval
from rtmr.testing.runs import results_row, write_results


def test_two_reproductions_are_compared_seed_by_seed(tmp_path, capsys):
    line, ahead = tmp_path / "line", tmp_path / "ahead"
    timeouts_line, timeouts_ahead = [0.18, 0.15, 0.16], [0.01, 0.00, 0.03]
    for seed in range(3):
        write_eval(line, "full", seed, 0.7, timeouts_line[seed])
        write_eval(ahead, "full", seed, 0.9, timeouts_ahead[seed])
        write_eval(line, "freeze", seed, 0.6 + 0.01 * seed, 0.1)
        write_eval(ahead, "freeze", seed, 0.62 - 0.02 * seed, 0.1)
    write_eval(line, "full", 7, 0.0, 1.0)  # a seed the other has not: left out of the pairing
    rows = dict(compare((str(line),), other=(str(ahead),), methods="full,freeze", episodes=16, out=str(tmp_path / "c.md")))
    success, _, timeout, plans = rows["full"]
    assert timeout.seeds == (0, 1, 2)
    d = np.subtract(timeouts_ahead, timeouts_line) * 100
    assert timeout.difference == pytest.approx(d.mean())
    assert timeout.half_width == pytest.approx(stats.t.ppf(0.975, 2) * d.std(ddof=1) / math.sqrt(3))
    assert timeout.beyond_noise and plans.difference == 0.0 and plans.half_width == 0.0 and not plans.beyond_noise
    assert success.base == pytest.approx(70.0) and success.other == pytest.approx(90.0)
    freeze_success = rows["freeze"][0]
    assert not freeze_success.beyond_noise  # -1 ± 7.5 points: inside the noise
    text = (tmp_path / "c.md").read_text()
    assert text == capsys.readouterr().out.rstrip("\n") + "\n"
    assert "| Full Method | 0,1,2 |" in text and "(**-15.0 ± " in text and "(-1.0 ± " in text


def test_methods_against_one_of_them_and_the_one_seed_case(tmp_path):
    out = tmp_path / "r"
    write_eval(out, "fixed-clock-20", 0, 0.9, 0.0, plans=3.7)
    write_eval(out, "full", 0, 0.75, 0.16, plans=2.2)
    write_eval(out, "full", 1, 0.8, 0.1, plans=2.0)
    rows = dict(compare((str(out),), against="fixed-clock-20", episodes=16))
    assert list(rows) == ["full"]
    success = rows["full"][0]
    assert success.seeds == (0,) and success.difference == pytest.approx(-15.0) and success.beyond_noise is None
    plans = rows["full"][3]
    assert plans.difference == pytest.approx(-1.5)


def test_compare_refuses_what_it_cannot_pair(tmp_path):
    out = tmp_path / "r"
    write_eval(out, "full", 0, 0.8, 0.1)
    with pytest.raises(ConfigError, match="vs, other and against"):
        compare((str(out),))
    with pytest.raises(ConfigError, match="vs, other and against"):
        compare((str(out),), other=(str(out),), against="full")
    with pytest.raises(ConfigError, match="no such file or folder"):
        compare((str(out),), other=(str(tmp_path / "missing"),))
    with pytest.raises(ConfigError, match="against='freeze'"):
        compare((str(out),), against="freeze", episodes=16)
    with pytest.raises(ConfigError, match="no results .* for .*episodes=2048"):
        compare((str(out),), other=(str(out),), episodes=2048)
    with pytest.raises(ConfigError, match="unknown environment 'both'"):
        compare((str(out),), other=(str(out),), env="both")
    with pytest.raises(ConfigError, match="vs='seed=1' is not allowed"):
        compare((str(out),), vs=("seed=1",))
    assert pair({0: {"m": 1.0}}, {1: {"m": 2.0}}, "m") is None


def test_vs_pairs_two_configurations_of_one_table_and_names_the_pairs_that_cross_machines(tmp_path, capsys):
    rows = []
    for seed, (line, ahead) in enumerate([(0.80, 0.90), (0.82, 0.93), (0.78, 0.91)]):
        rows.append(results_row("full", seed, line, env="Warehouse-v0", machine="Intel, 2 cores"))
        rows.append(results_row("full", seed, ahead, env="Warehouse-v1",
                                machine="Intel, 2 cores" if seed < 2 else "AMD, 2 cores"))
    rows.append(results_row("full", 0, 0.5, env="Warehouse-v1", options='{"plan_cost": 0.05}'))
    table = write_results(tmp_path / "runs.csv", rows)
    got = dict(compare((str(table),), env="Warehouse-v0", episodes=16, vs=("env=Warehouse-v1",)))
    success = got["full"][0]
    assert success.seeds == (0, 1, 2) and success.difference == pytest.approx(100 * np.mean([0.10, 0.11, 0.13]))
    text = capsys.readouterr().out
    assert "Warehouse-v0 {}, preset medium" in text and "→ Warehouse-v1 {}" in text
    assert "| machines differ (seeds) |" in text and text.rstrip().endswith("| 2 |")
    with pytest.raises(ConfigError, match="picks 2 configurations"):
        compare((str(table),), env="Warehouse-v1", episodes=16, against="full")
    cheap = dict(compare((str(table),), env="Warehouse-v1", options="{}", episodes=16, seeds=("0",),
                         vs=('options={"plan_cost": 0.05}',), echo=False))
    assert cheap["full"][0].difference == pytest.approx(-40.0)


def test_a_configuration_spread_over_several_picks_is_refused_with_the_flags_of_each(tmp_path):
    table = write_results(tmp_path / "runs.csv", [results_row(), results_row(preset="quick", deterministic=False),
                                                  results_row(preset="quick"), results_row(method="freeze")])
    with pytest.raises(ConfigError, match=r"(?s)picks 2 configurations.*--preset medium.*--preset quick"):
        compare((str(table),), against="freeze")
    assert dict(compare((str(table),), preset="medium", against="freeze", echo=False))["full"][0].seeds == (0,)
    with pytest.raises(ConfigError, match="hold no freeze rows"):  # the sampled evaluation of quick has none
        compare((str(table),), preset="quick", stochastic=True, against="freeze")


def test_a_published_table_joins_a_new_folders_seeds(tmp_path):
    new = tmp_path / "new"
    for seed in (3, 4):
        write_eval(new, "full", seed, 0.9, 0.0, plans=2.0)
    for seed in range(5):
        write_eval(new, "freeze", seed, 0.8, 0.0, plans=1.0)
    table = write_results(tmp_path / "runs.csv", [results_row("full", s, 0.9 + 0.01 * s, plans=3.0, preset="smoke")
                                                  for s in range(3)])
    rows = dict(compare((str(new), str(table)), against="freeze", methods="full,freeze", episodes=16))
    success, _, _, plans = rows["full"]
    assert success.seeds == (0, 1, 2, 3, 4)
    assert success.other == pytest.approx(np.mean([90, 91, 92, 90, 90]))
    assert plans.difference == pytest.approx(np.mean([2.0, 2.0, 2.0, 1.0, 1.0]))
    again = tmp_path / "again"
    for seed in range(3):
        write_eval(again, "full", seed, 0.95, 0.0)
    alone = dict(compare((str(table),), other=(str(again),), methods="full", episodes=16))
    assert alone["full"][0].seeds == (0, 1, 2) and alone["full"][0].difference == pytest.approx(4.0)


def test_compare_refuses_sources_that_disagree_on_a_seed(tmp_path):
    folder = tmp_path / "r"
    write_eval(folder, "full", 0, 0.9, 0.0)
    write_eval(folder, "freeze", 0, 0.5, 0.0, plans=1.0)
    table = write_results(tmp_path / "runs.csv", [results_row("full", 0, 0.5, preset="smoke")])
    with pytest.raises(ConfigError, match="disagree on success_rate"):
        compare((str(folder), str(table)), against="freeze", episodes=16)
    other = tmp_path / "other.csv"
    other.write_text("a,b\n1,2\n")
    with pytest.raises(ConfigError, match="not a results table"):
        compare((str(other),), other=(str(folder),), methods="full", episodes=16)
def test_one_seed_each_is_compared_episode_by_episode_on_the_same_episodes(tmp_path, capsys):
    out = tmp_path / "r"
    write_eval(out, "fixed-clock-20", 0, 12 / 16, 0.0, plans=3.0)  # episodes 0-11 succeed, 12-15 collide
    write_eval(out, "full", 0, 8 / 16, 2 / 16, plans=2.0)  # 0-7 succeed, 8-13 collide, 14-15 time out
    rows = dict(compare((str(out),), against="fixed-clock-20", episodes=16, by="episode", out=str(tmp_path / "e.md")))
    success, collision, timeout, plans = rows["full"]
    d = np.array([0.0] * 8 + [-100.0] * 4 + [0.0] * 4)  # episode by episode, full − Fixed (20)
    assert success.pairs == 16 and success.seeds == (0,)
    assert success.difference == pytest.approx(d.mean()) == pytest.approx(-25.0)
    assert success.half_width == pytest.approx(stats.t.ppf(0.975, 15) * d.std(ddof=1) / 4)
    assert success.beyond_noise  # -25 ± 24.0: four episodes lost of sixteen
    t = np.array([0.0] * 14 + [100.0] * 2)
    assert timeout.difference == pytest.approx(12.5) and not timeout.beyond_noise
    assert timeout.half_width == pytest.approx(stats.t.ppf(0.975, 15) * t.std(ddof=1) / 4)
    assert collision.difference == pytest.approx(12.5)
    assert plans.difference == pytest.approx(-1.0) and plans.half_width == 0.0
    by_seed = dict(compare((str(out),), against="fixed-clock-20", episodes=16, echo=False))["full"][0]
    assert by_seed.difference == pytest.approx(-25.0) and by_seed.beyond_noise is None  # one seed: no interval
    text = (tmp_path / "e.md").read_text()
    assert text == capsys.readouterr().out.rstrip("\n") + "\n"
    assert "Paired by evaluation episode" in text and "nothing of the noise between training seeds" in text


def test_episode_pairing_needs_per_episode_outcomes_from_folders(tmp_path):
    import json

    from rtmr.eval.runs import evaluation_path

    out = tmp_path / "r"
    write_eval(out, "full", 0, 0.5, 0.0)
    run = write_eval(out, "freeze", 0, 0.5, 0.0)
    table = write_results(tmp_path / "runs.csv", [results_row("full", 0, 0.5, preset="smoke")])
    assert dict(compare((str(table),), other=(str(out),), episodes=16, methods="full", echo=False))  # by seed
    with pytest.raises(ConfigError, match="a runs.csv holds no per-episode outcomes"):
        compare((str(table),), against="full", episodes=16, by="episode")
    with pytest.raises(ConfigError, match="by='seeds' is not allowed"):
        compare((str(out),), against="full", episodes=16, by="seeds")
    path = evaluation_path(run, "20", 16)
    body = json.loads(path.read_text())
    del body["seeds"][0]["episodes"]
    path.write_text(json.dumps(body))
    with pytest.raises(ConfigError, match="holds no per-episode outcomes"):
        compare((str(out),), against="full", episodes=16, by="episode")
    # a published evaluation without its run folder's config is read by its own fields, the rows
    # coming from a results table beside it
    body["seeds"][0]["episodes"] = {"success": [True] * 8 + [False] * 8, "collision": [False] * 8 + [True] * 8,
                                    "timeout": [False] * 16, "plans_requested": [2.0] * 16}
    path.write_text(json.dumps(body))
    (run / "config.json").unlink()
    rows = write_results(tmp_path / "both.csv", [results_row("full", 0, 0.5, preset="smoke"),
                                                 results_row("freeze", 0, 0.5, preset="smoke")])
    got = dict(compare((str(rows), str(out)), against="full", episodes=16, by="episode", echo=False))
    assert got["freeze"][0].pairs == 16 and got["freeze"][0].difference == 0.0


def test_a_folder_of_evaluation_files_alone_pairs_episodes_with_the_rows_of_a_table_beside_it(tmp_path):
    """Published per-episode outcomes without their runs (docs/results/medium/v2/episodes): the
    rows come from the table, the outcomes from the folder."""
    import shutil

    out = tmp_path / "r"
    write_eval(out, "fixed-clock-20", 0, 12 / 16, 0.0, plans=3.0)
    write_eval(out, "full", 0, 8 / 16, 2 / 16, plans=2.0)
    table = tmp_path / "runs.csv"
    from rtmr.results.study import publish

    assert publish([str(out)], runs=str(table)) == 2
    episodes = tmp_path / "episodes"
    shutil.copytree(out, episodes)
    for config in episodes.glob("**/config.json"):
        config.unlink()
    got = dict(compare((str(table), str(episodes)), against="fixed-clock-20", episodes=16, by="episode", echo=False))
    want = dict(compare((str(out),), against="fixed-clock-20", episodes=16, by="episode", echo=False))
    assert got["full"][0].difference == want["full"][0].difference == pytest.approx(-25.0)
    assert got["full"][0].pairs == 16
    with pytest.raises(ConfigError, match="per-episode outcomes only; use --by episode"):
        compare((str(table), str(episodes)), against="fixed-clock-20", episodes=16)
    with pytest.raises(ConfigError, match="name the runs.csv that holds their rows"):
        compare((str(episodes),), against="fixed-clock-20", episodes=16, by="episode")


def test_episode_pairing_keeps_to_the_selected_seeds(tmp_path):
    out = tmp_path / "r"
    for seed, (a, b) in enumerate(((12 / 16, 8 / 16), (8 / 16, 8 / 16))):
        write_eval(out, "fixed-clock-20", seed, a, 0.0)
        write_eval(out, "full", seed, b, 0.0)
    both = dict(compare((str(out),), against="fixed-clock-20", episodes=16, by="episode", echo=False))["full"][0]
    assert both.seeds == (0, 1) and both.pairs == 32 and both.difference == pytest.approx(-12.5)
    for seed, want in ((0, -25.0), (1, 0.0)):
        one = dict(compare((str(out),), against="fixed-clock-20", episodes=16, by="episode", seeds=(str(seed),),
                           echo=False))["full"][0]
        assert one.seeds == (seed,) and one.pairs == 16 and one.difference == pytest.approx(want)


def test_episode_pairing_takes_the_same_machine_as_the_rows(tmp_path):
    """The same run trained again on another machine is another row for its (method, seed); the
    selection keeps one (the earliest published, or the one --machine names), and pairing by
    episode reads that machine's evaluation file, not whichever file came last."""
    old, new = tmp_path / "old", tmp_path / "new"
    write_eval(old, "freeze", 0, 4 / 16, 0.0, machine="Old CPU, 2 cores")  # 4 of 16 succeed there
    write_eval(old, "full", 0, 12 / 16, 0.0, machine="Old CPU, 2 cores")
    write_eval(new, "freeze", 0, 12 / 16, 0.0, machine="New CPU, 2 cores")
    write_eval(new, "full", 0, 12 / 16, 0.0, machine="New CPU, 2 cores")
    sources = (str(old), str(new))
    for machine, want in ((None, 50.0), ("Old CPU, 2 cores", 50.0), ("New CPU, 2 cores", 0.0)):
        for by in ("seed", "episode"):
            got = dict(compare(sources, against="full", episodes=16, by=by, machine=machine,
                               echo=False))["freeze"][0]
            assert got.difference == pytest.approx(-want), (machine, by)


def test_episode_pairing_reads_files_that_name_no_machine(tmp_path):
    out = tmp_path / "r"
    write_eval(out, "freeze", 0, 4 / 16, 0.0, machine=None)  # its row's machine is "unknown"
    write_eval(out, "full", 0, 12 / 16, 0.0, machine=None)
    got = dict(compare((str(out),), against="full", episodes=16, by="episode", echo=False))["freeze"][0]
    assert got.pairs == 16 and got.difference == pytest.approx(-50.0)
