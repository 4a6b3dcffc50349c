"""rtmr compare: paired differences over seeds, with Student-t intervals, from evaluation files."""

import json
import math

import numpy as np
import pytest
from scipy import stats

from rtmr.core.validation import ConfigError
from rtmr.eval.compare import compare, pair
from rtmr.eval.runs import RunSpec, evaluation_path


def write_eval(out, method, seed, success, timeout, plans=2.0, episodes=16):
    folder = RunSpec("warehouse", method, seed).folder(out)
    folder.mkdir(parents=True, exist_ok=True)
    summary = {"success_rate": success, "collision_rate": 1 - success - timeout, "timeout_rate": timeout,
               "plans_per_episode": plans}
    evaluation_path(folder, "20", episodes).write_text(json.dumps({"seeds": [{"seed": seed, "summary": summary}]}))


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
    with pytest.raises(ConfigError, match="no warehouse/ runs"):
        compare(str(out), str(tmp_path / "missing"))
    with pytest.raises(ConfigError, match="against='freeze'"):
        compare(str(out), against="freeze", episodes=16)
    with pytest.raises(ConfigError, match="no paired evaluations"):
        compare(str(out), str(out), episodes=2048)
    with pytest.raises(ConfigError, match="one environment"):
        compare(str(out), str(out), env="both")
    assert pair({0: {"m": 1.0}}, {1: {"m": 2.0}}, "m") is None
