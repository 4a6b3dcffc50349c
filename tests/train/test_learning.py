"""A tiny training run must beat a random policy by a clear margin."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from rtmr.core.vector import run_first_episodes
from rtmr.envs.toy_maze import OPEN_ROOM
from rtmr.train.config import EnvConfig, EvalConfig, NetworkConfig, PPOConfig, TrainConfig
from rtmr.train.curriculum import CurriculumConfig, Stage
from rtmr.train.environment import build_env, with_delay
from rtmr.train.loop import train_run

from .helpers import options

HORIZON = 25


def _random_policy_success(config, episodes=256):
    env, params = build_env(config)
    params = with_delay(params, 2)

    def act(key, state, observation):
        return jax.random.randint(key, state.wait.shape, 0, env.num_actions)

    per = jax.jit(lambda k: run_first_episodes(env, act, k, params, episodes, HORIZON + 1))(jax.random.PRNGKey(7))
    return float(jnp.mean(per["success"])), float(jnp.mean(per["length"]))


@pytest.mark.slow
def test_ppo_beats_a_random_policy_in_an_open_room(tmp_path):
    config = TrainConfig(
        env=EnvConfig(name="ToyMaze-v0", plan_cost=0.01, options={"layout": OPEN_ROOM, "horizon": HORIZON}),
        ppo=PPOConfig(num_envs=32, unroll_length=16, batch_size=16, num_minibatches=4, num_updates_per_batch=4,
                      learning_rate=1e-3, discounting=0.95),
        network=NetworkConfig(conv=((16, 3, 1),), hidden=64),
        curriculum=CurriculumConfig(stages=(Stage(2, 40_960),)),
        eval=EvalConfig(num_evals=2, num_eval_envs=16, final_episodes=64, deterministic=False),
        preset="test",
    )
    random_success, random_length = _random_policy_success(config)
    result = train_run(config, options(tmp_path / "run"))
    learned = result["mean"]
    # Random walking reaches the goal (7 moves away) in a minority of episodes; PPO nearly always,
    # and close to the shortest path.
    assert random_success < 0.5
    assert learned["success_rate"] >= random_success + 0.4, (learned, random_success)
    assert learned["mean_length"] < 0.6 * random_length, (learned, random_length)
    assert np.isfinite(learned["mean_return"])
