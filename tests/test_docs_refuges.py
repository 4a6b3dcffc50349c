"""Where trained Freezes wait (docs/results/worlds/refuges.py) reads positions against the refuge map."""

import pathlib

import numpy as np

from rtmr.analysis.records import Behaviour
from rtmr.results.scripts import load_script

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_shares_count_each_kind_of_step_at_a_refuge():
    refuges = load_script(ROOT / "docs" / "results" / "worlds" / "refuges.py", "refuges")
    refuge = np.zeros((10, 10), bool)
    refuge[5, 5] = True  # one safe agent centre, at x = 5, y = 5
    # two episodes of 3 steps: the first requests at the refuge and waits there, then times out
    # off it; the second requests and waits off it, and succeeds
    steps = {"episode": np.repeat([0, 1], 3), "t": np.tile(np.arange(3), 2),
             "agent_x": np.array([5, 5, 1, 2, 2, 2]), "agent_y": np.array([5, 5, 1, 2, 2, 2]),
             "request": np.array([1, 0, 0, 1, 0, 0]), "wait": np.array([0, 3, 0, 0, 3, 0]),
             "outcome": np.array(["timeout"] * 3 + ["success"] * 3)}
    episodes = {"episode": np.arange(2), "length": np.array([3, 3]), "outcome": np.array(["timeout", "success"])}
    got = refuges.shares(Behaviour({}, steps, episodes), refuge)
    assert got == {"requests": 0.5, "waiting": 0.5, "all": 2 / 6, "timeout_last_50": 2 / 3}

