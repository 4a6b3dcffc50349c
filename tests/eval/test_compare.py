"""rtmr compare: paired differences over seeds, with Student-t intervals, from evaluation files."""

import math

import numpy as np
import pytest
from scipy import stats

from rtmr.core.validation import ConfigError
from rtmr.eval.compare import compare, pair
from rtmr.testing.runs import fake_evaluation as write_eval


def test_two_reproductions_are_compared_seed_by_seed(tmp_path, capsys):
    line, ahead = tmp_path / "line", tmp_path / "ahead"
    timeouts_line, timeouts_ahead = [0.18, 0.15, 0.16], [0.01, 0.00, 0.03]
    for seed in range(3):
        write_eval(line, "full", seed, 0.7, timeouts_line[seed])
        write_eval(ahead, "full", seed, 0.9, timeouts_ahead[seed])
        write_eval(line, "freeze", seed, 0.6 + 0.01 * seed, 0.1)
        write_eval(ahead, "freeze", seed, 0.62 - 0.02 * seed, 0.1)
    write_eval(line, "full", 7, 0.0, 1.0)  # a seed the other has not: left out of the pairing
    rows = dict(compare(str(line), str(ahead), methods="full,freeze", episodes=16, out=str(tmp_path / "c.md")))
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
    rows = dict(compare(str(out), against="fixed-clock-20", episodes=16))
    assert list(rows) == ["full"]
    success = rows["full"][0]
    assert success.seeds == (0,) and success.difference == pytest.approx(-15.0) and success.beyond_noise is None
    plans = rows["full"][3]
    assert plans.difference == pytest.approx(-1.5)


def test_compare_refuses_what_it_cannot_pair(tmp_path):
    out = tmp_path / "r"
    write_eval(out, "full", 0, 0.8, 0.1)
    with pytest.raises(ConfigError, match="other and against"):
        compare(str(out))
    with pytest.raises(ConfigError, match="other and against"):
        compare(str(out), str(out), against="full")
    with pytest.raises(ConfigError, match="neither a runs.csv nor a folder with warehouse/ runs"):
        compare(str(out), str(tmp_path / "missing"))
    with pytest.raises(ConfigError, match="against='freeze'"):
        compare(str(out), against="freeze", episodes=16)
    with pytest.raises(ConfigError, match="no paired evaluations"):
        compare(str(out), str(out), episodes=2048)
    with pytest.raises(ConfigError, match="one environment"):
        compare(str(out), str(out), env="both")
    assert pair({0: {"m": 1.0}}, {1: {"m": 2.0}}, "m") is None


def test_a_published_per_run_table_is_read_like_a_folder_and_joins_a_new_folders_seeds(tmp_path):
    from rtmr.eval.tables import runs_csv

    new = tmp_path / "new"
    for seed in (3, 4):
        write_eval(new, "full", seed, 0.9, 0.0, plans=2.0)
    for seed in range(5):
        write_eval(new, "freeze", seed, 0.8, 0.0, plans=1.0)
    published = {"full": [{"seed": s, "success_rate": 0.9 + 0.01 * s, "collision_rate": 0.1 - 0.01 * s,
                           "timeout_rate": 0.0, "plans_per_episode": 3.0, "plans_delivered_per_episode": 3.0,
                           "plans_discarded_per_episode": 0.0, "mean_length": 100.0, "episodes": 16}
                          for s in range(3)]}
    table = tmp_path / "runs.csv"
    text = runs_csv("warehouse", published, "20", True)
    assert text.splitlines()[0].endswith(",delay,deterministic") and text.splitlines()[1].endswith(",20,true")
    table.write_text(text)
    rows = dict(compare(str(new), against="freeze", methods="full", include=(str(table),), episodes=16))
    success, _, _, plans = rows["full"]
    assert success.seeds == (0, 1, 2, 3, 4)
    assert success.other == pytest.approx(np.mean([90, 91, 92, 90, 90]))
    assert plans.difference == pytest.approx(np.mean([2.0, 2.0, 2.0, 1.0, 1.0]))
    # the table alone as BASE, a folder as OTHER: the seeds both have
    again = tmp_path / "again"
    for seed in range(3):
        write_eval(again, "full", seed, 0.95, 0.0)
    alone = dict(compare(str(table), str(again), methods="full", episodes=16))
    assert alone["full"][0].seeds == (0, 1, 2) and alone["full"][0].difference == pytest.approx(4.0)


def test_compare_refuses_conflicting_seeds_and_tables_it_cannot_read_and_skips_other_evaluations(tmp_path):
    from rtmr.eval.tables import runs_csv

    row = {"success_rate": 0.5, "collision_rate": 0.5, "timeout_rate": 0.0, "plans_per_episode": 1.0,
           "plans_delivered_per_episode": 1.0, "plans_discarded_per_episode": 0.0, "mean_length": 9.0, "episodes": 16}
    folder = tmp_path / "r"
    write_eval(folder, "full", 0, 0.9, 0.0)
    write_eval(folder, "freeze", 0, 0.5, 0.0, plans=1.0)
    table = tmp_path / "runs.csv"
    table.write_text(runs_csv("warehouse", {"full": [{"seed": 0, **row}]}, "20", True))
    with pytest.raises(ConfigError, match="full seed 0 differs"):
        compare(str(folder), against="freeze", include=(str(table),), episodes=16)
    sampled = tmp_path / "sampled.csv"  # another evaluation (sampled; and δ = 10) is not this one
    sampled.write_text(runs_csv("warehouse", {"full": [{"seed": 1, **row}]}, "20", False)
                       + runs_csv("warehouse", {"full": [{"seed": 2, **row}]}, "10", True).split("\n", 1)[1])
    rows = dict(compare(str(folder), against="freeze", include=(str(sampled),), episodes=16))
    assert rows["full"][0].seeds == (0,)
    old = tmp_path / "old.csv"  # written before the delay and mode columns: taken as the final evaluation
    old.write_text("\n".join(",".join(line.split(",")[:-2]) for line in table.read_text().splitlines()) + "\n")
    assert dict(compare(str(old), str(folder), methods="full", episodes=16))["full"][0].base == pytest.approx(50.0)
    twice = tmp_path / "twice.csv"
    twice.write_text(table.read_text() + table.read_text().split("\n", 1)[1])
    with pytest.raises(ConfigError, match="seed 0 twice"):
        compare(str(twice), str(folder), methods="full", episodes=16)
    other = tmp_path / "other.csv"
    other.write_text("a,b\n1,2\n")
    with pytest.raises(ConfigError, match="not a per-run table"):
        compare(str(other), str(folder), methods="full", episodes=16)


def test_one_seed_each_is_compared_episode_by_episode_on_the_same_episodes(tmp_path, capsys):
    out = tmp_path / "r"
    write_eval(out, "fixed-clock-20", 0, 12 / 16, 0.0, plans=3.0)  # episodes 0-11 succeed, 12-15 collide
    write_eval(out, "full", 0, 8 / 16, 2 / 16, plans=2.0)  # 0-7 succeed, 8-13 collide, 14-15 time out
    rows = dict(compare(str(out), against="fixed-clock-20", episodes=16, by="episode", out=str(tmp_path / "e.md")))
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
    by_seed = dict(compare(str(out), against="fixed-clock-20", episodes=16, echo=False))["full"][0]
    assert by_seed.difference == pytest.approx(-25.0) and by_seed.beyond_noise is None  # one seed: no interval
    text = (tmp_path / "e.md").read_text()
    assert text == capsys.readouterr().out.rstrip("\n") + "\n"
    assert "Paired by evaluation episode" in text and "nothing of the noise between training seeds" in text


def test_episode_pairing_needs_per_episode_outcomes_from_folders(tmp_path):
    import json

    from rtmr.eval.runs import evaluation_path
    from rtmr.eval.tables import runs_csv

    out = tmp_path / "r"
    write_eval(out, "full", 0, 0.5, 0.0)
    run = write_eval(out, "freeze", 0, 0.5, 0.0)
    table = tmp_path / "runs.csv"
    summary = {"seed": 0, "episodes": 16, "success_rate": 0.5, "collision_rate": 0.5, "timeout_rate": 0.0,
               "plans_per_episode": 2.0}
    table.write_text(runs_csv("warehouse", {"full": [summary]}, "20", True))
    assert dict(compare(str(table), str(out), episodes=16, methods="full", echo=False))  # by seed: read
    with pytest.raises(ConfigError, match="a runs.csv holds no per-episode outcomes"):
        compare(str(table), against="full", episodes=16, by="episode")
    with pytest.raises(ConfigError, match="by='seeds' is not allowed"):
        compare(str(out), against="full", episodes=16, by="seeds")
    path = evaluation_path(run, "20", 16)
    body = json.loads(path.read_text())
    del body["seeds"][0]["episodes"]
    path.write_text(json.dumps(body))
    with pytest.raises(ConfigError, match="holds no per-episode outcomes"):
        compare(str(out), against="full", episodes=16, by="episode")
