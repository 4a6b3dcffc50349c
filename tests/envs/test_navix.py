"""The Navix adapter: both registered Navix environments keep the contract under the wrapper, plan
around the balls as they stood at request time, report success and collisions from Navix's events,
and train (``rtmr[navix]``; skipped where navix is not installed)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import rtmr
from rtmr.core.validation import ConfigError

navix = pytest.importorskip("navix")

from rtmr.envs.navix import NAVIX_NAMES  # noqa: E402
from rtmr.testing import check_env_contract  # noqa: E402


@pytest.mark.parametrize("name", NAVIX_NAMES)
def test_the_registered_navix_environments_keep_the_contract(name):
    env, params = rtmr.make(name, delay=2, horizon=10)
    assert name in rtmr.names() and env.env.num_actions == 7
    assert env.env.stay_action == 6  # MiniGrid's "done", which leaves the state as it is
    assert env.env.avoid_action is None
    traj = check_env_contract(env, params, num_steps=24)
    assert traj.step.metrics["plans_delivered"].max() > 0


def test_plans_go_round_the_balls_where_they_stood_when_asked():
    env, params = rtmr.make("Navix-Dynamic-Obstacles-6x6-Random-v0", delay=2)
    inner = env.env
    for seed in range(16):
        state = inner.init(jax.random.key(seed), params.env)
        s = state.timestep.state
        plan = inner.plan(state, params.env)
        cells = np.asarray(plan.waypoints[: int(plan.count)]).astype(int)  # (x, y) = (column, row)
        player = np.asarray(s.entities["player"].position[0])[::-1]
        goal = np.asarray(s.entities["goal"].position[0])[::-1]
        balls = {tuple(b[::-1]) for b in np.asarray(s.entities["ball"].position)}
        assert tuple(cells[0]) == tuple(player)
        if not bool(plan.partial):
            assert tuple(cells[-1]) == tuple(goal)
        assert np.all(np.abs(np.diff(cells, axis=0)).sum(axis=1) == 1)  # 4-connected steps
        assert not balls & {tuple(c) for c in cells[1:]}
        grid = np.asarray(s.grid)
        assert all(grid[y, x] != -1 for x, y in cells)
    image = inner.draw(state, plan, params.env)
    assert image.shape == (6, 6, 4) and float(image[..., 3].sum()) == float(plan.count)


def test_success_and_collision_come_from_navix_events():
    env, params = rtmr.make("Navix-Dynamic-Obstacles-6x6-Random-v0", delay=2, horizon=100)
    inner = env.env
    step = jax.jit(lambda k, s, a: inner.transition(k, s, a, params.env))
    ended = {"success": 0, "collision": 0}
    for seed in range(24):
        state = inner.init(jax.random.key(seed), params.env)
        for t, key in enumerate(jax.random.split(jax.random.key(100 + seed), 100)):
            tr = step(key, state, jnp.int32(np.random.default_rng(seed * 1000 + t).integers(0, 3)))
            state = tr.state
            if bool(tr.terminated):
                m = inner.metrics(state)
                assert float(m["success"]) + float(m["collision"]) == 1.0
                ended["success" if float(m["success"]) else "collision"] += 1
                break
            assert not bool(tr.truncated) or int(state.t) == 100
    assert ended["collision"] > 0  # random walks among three balls do get hit


def test_a_step_that_reaches_the_goal_and_is_hit_is_a_collision_only():
    """Among many random episodes some end with both of Navix's events on one step; each such
    episode is a collision, and every episode ends exactly one way."""
    env, params = rtmr.make("Navix-Dynamic-Obstacles-6x6-Random-v0", delay=2, horizon=100)
    inner, p = env.env, params.env

    def episode(key):
        init_key, key = jax.random.split(key)
        state = inner.init(init_key, p)

        def body(carry, key):
            state, ended, out = carry
            act_key, step_key = jax.random.split(key)
            tr = inner.transition(step_key, state, jax.random.randint(act_key, (), 0, 3), p)
            events = tr.state.timestep.state.events
            now = tr.terminated & ~ended
            row = jnp.stack([tr.state.success, tr.state.collision,
                             events.goal_reached.happened & events.ball_hit.happened]).astype(jnp.int32)
            return (tr.state, ended | tr.terminated, jnp.where(now, row, out)), None

        (_, ended, out), _ = jax.lax.scan(body, (state, jnp.zeros((), bool), jnp.zeros(3, jnp.int32)),
                                          jax.random.split(key, 100))
        return ended, out

    ended, out = jax.jit(jax.vmap(episode))(jax.random.split(jax.random.key(0), 2048))
    ended, out = np.asarray(ended), np.asarray(out)
    success, collision, both = out[ended, 0], out[ended, 1], out[ended, 2].astype(bool)
    assert (success + collision == 1).all()
    assert both.any(), "no episode had both events: the case is not exercised"
    assert (collision[both] == 1).all()


def test_an_unknown_navix_name_is_refused():
    from rtmr.envs.navix import NavixEnv

    with pytest.raises(ConfigError, match="Navix has no such environment"):
        NavixEnv("Navix-Nowhere-v0")


@pytest.mark.slow
def test_a_smoke_training_on_navix_with_and_without_the_planner(tmp_path):
    import dataclasses

    from rtmr.train.config import EnvConfig, RunOptions
    from rtmr.train.loop import train_run
    from rtmr.train.presets import preset

    for method in ("full", "never"):
        config = dataclasses.replace(preset("smoke", method=method),
                                     env=EnvConfig(name="Navix-Empty-Random-8x8-v0", options={"horizon": 20}))
        run = RunOptions(out=tmp_path / method, progress=False, tensorboard=False, checkpoint_every_s=0)
        result = train_run(config, run)
        assert 0.0 <= result["mean"]["success_rate"] <= 1.0
        if method == "never":
            assert result["mean"]["plans_per_episode"] == 0.0
