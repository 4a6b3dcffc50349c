"""Glide: the contract, the point mass (bounded acceleration, braking Stay, clipped speed), the
ends of an episode (disk, wall, goal, time limit), drifting bursts, the observation, Avoid's
control, the settings' refusals, and a smoke training."""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import rtmr
from rtmr.core.interface import DOWN, LEFT, MOVES, RIGHT, STAY, UP, ImageAndVector
from rtmr.core.validation import ConfigError
from rtmr.envs.glide import Drift, Glide, GlideConfig
from rtmr.envs.glide import dynamics
from rtmr.envs.glide.observation import GOAL, OBSTACLES, PLAN, PREVIOUS_OBSTACLES, WALLS
from rtmr.testing import check_env_contract
from rtmr.testing.glide import QUIET, place, still


@pytest.fixture(scope="module")
def glide():
    env = Glide(num_obstacles=1)
    params = env.default_params(**QUIET)
    start = env.init(jax.random.key(0), params)
    start = place(start, agent=(80.0, 80.0), velocity=(0.0, 0.0), goal=(20.0, 20.0), disks=[(140.0, 140.0)])
    step = jax.jit(env.transition)
    return env, params, start, step


def test_glide_keeps_the_contract_bare_and_under_the_wrapper():
    env, params = rtmr.make("Glide-v0", delay=2, horizon=10)
    assert "Glide-v0" in rtmr.names() and rtmr.registry.canonical("glide") == "Glide-v1"  # the newest
    assert env.planner.name == "mppi"
    v1, v1_params = rtmr.make("Glide-v1", delay=2)  # the screen's world: a 16-px view, 10 disks drawn 8 units away
    assert (v1.env.view_size, v1.env.num_obstacles, float(v1_params.env.obstacle_clearance)) == (16, 10, 8.0)
    assert v1.planner.name == "mppi" and (env.env.view_size, env.env.num_obstacles) == (32, 16)
    inner = env.env
    assert (inner.num_actions, inner.stay_action) == (5, STAY) and inner.avoid_action is not None
    spec = inner.observation_spec()
    assert spec.image == (32, 32, 5) and spec.vector == (2,) and spec.channels[PLAN] == "plan"
    traj = check_env_contract(env, params, num_steps=24)
    assert traj.step.metrics["plans_delivered"].max() > 0
    check_env_contract(inner, params.env, num_steps=12)


def test_stay_brakes_to_rest_without_reversing(glide):
    env, params, start, step = glide
    state = place(start, velocity=(1.2, -0.9))  # speed 1.5
    speeds = []
    for t in range(5):
        before = np.asarray(state.velocity)
        state = step(jax.random.key(t), state, jnp.int32(STAY), params).state
        v = np.asarray(state.velocity)
        speeds.append(float(np.linalg.norm(v)))
        assert np.dot(v, before) >= 0.0, "Stay reversed the velocity"
    np.testing.assert_allclose(speeds, [1.0, 0.5, 0.0, 0.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(np.asarray(state.agent), [80.0 + 1.2, 80.0 - 0.9], atol=1e-5)  # 1.0 + 0.5 along v


def test_a_control_changes_the_velocity_by_at_most_the_acceleration_and_speed_is_clipped():
    a, top = 0.5, 2.0
    rng = np.random.default_rng(0)
    angle = rng.uniform(0, 2 * np.pi, 400)
    speed = top * np.sqrt(rng.uniform(0, 1, 400))
    v = np.stack([speed * np.cos(angle), speed * np.sin(angle)], -1).astype(np.float32)

    def one(action, velocity):
        delta = dynamics.control_delta(action, velocity, jnp.float32(a))
        return dynamics.glide(jnp.zeros(2), velocity, delta, jnp.float32(top))

    run = jax.jit(jax.vmap(jax.vmap(one, in_axes=(None, 0)), in_axes=(0, None)))
    position, new = jax.device_get(run(jnp.arange(5, dtype=jnp.int32), jnp.asarray(v)))  # [5, 400, 2]
    change = np.linalg.norm(new - v[None], axis=-1)
    assert change.max() <= a + 1e-5, "a control changed the velocity by more than the acceleration"
    assert np.linalg.norm(new, axis=-1).max() <= top + 1e-5, "speed above max_speed"
    np.testing.assert_allclose(position, new, atol=1e-6)  # the agent moves by its new velocity
    # pushing along a velocity already at top speed leaves it there; from rest each control gives a · its axis
    at_top, _ = jax.device_get(jax.vmap(one, in_axes=(0, None))(jnp.arange(4), jnp.float32([top, 0.0])))
    np.testing.assert_allclose(np.linalg.norm(at_top[RIGHT]), top, atol=1e-6)
    from_rest, _ = jax.device_get(jax.vmap(one, in_axes=(0, None))(jnp.arange(5), jnp.zeros(2)))
    np.testing.assert_allclose(from_rest, a * np.asarray(MOVES, np.float32), atol=1e-7)


def test_touching_a_disk_ends_the_episode_as_a_collision(glide):
    env, params, start, step = glide
    state = place(start, velocity=(2.0, 0.0), disks=[(89.5, 80.0)])  # the agent reaches x = 82: 7.5 < 2 + 6
    tr = step(jax.random.key(0), state, jnp.int32(RIGHT), params)
    m = env.metrics(tr.state)
    assert bool(tr.terminated) and not bool(tr.truncated)
    assert (float(m["collision"]), float(m["success"]), float(m["timeout"])) == (1.0, 0.0, 0.0)
    assert float(tr.reward) == pytest.approx(float(params.collision_reward))
    clear = step(jax.random.key(0), place(state, disks=[(90.5, 80.0)]), jnp.int32(RIGHT), params)  # 8.5 away
    assert not bool(clear.terminated)


def test_a_pass_through_the_edge_of_a_disk_within_one_step_is_a_collision(glide):
    env, params, start, step = glide
    # 8.01 units from the disk before and after the step, 7.95 half-way: only the swept check sees it
    state = place(start, agent=(80.0, 80.0), velocity=(2.0, 0.0), disks=[(81.0, 87.95)])
    tr = step(jax.random.key(0), state, jnp.int32(RIGHT), params)
    assert np.linalg.norm(np.asarray(tr.state.agent) - [81.0, 87.95]) > 8.0
    assert bool(tr.terminated) and bool(tr.state.collision)


def test_a_wall_ends_the_episode_as_a_collision(glide):
    env, params, start, step = glide
    tr = step(jax.random.key(0), place(start, agent=(5.0, 80.0), velocity=(-1.5, 0.0)), jnp.int32(LEFT), params)
    assert bool(tr.terminated) and bool(tr.state.collision) and not bool(tr.state.success)  # x = 3 < 2 + 2
    ok = step(jax.random.key(0), place(start, agent=(5.0, 80.0), velocity=(-0.5, 0.0)), jnp.int32(STAY), params)
    assert not bool(ok.terminated)  # braked to rest at x = 5


def test_reaching_the_goal_is_a_success_unless_a_disk_is_touched_on_the_same_step(glide):
    env, params, start, step = glide
    state = place(start, velocity=(2.0, 0.0), goal=(85.0, 80.0))
    tr = step(jax.random.key(0), state, jnp.int32(RIGHT), params)
    m = env.metrics(tr.state)
    assert bool(tr.terminated) and (float(m["success"]), float(m["collision"])) == (1.0, 0.0)
    assert float(tr.reward) == pytest.approx(float(params.success_reward))
    both = step(jax.random.key(0), place(state, disks=[(82.0, 87.0)]), jnp.int32(RIGHT), params)
    assert bool(both.state.collision) and not bool(both.state.success)


def test_the_time_limit_truncates_as_a_timeout():
    env = Glide(num_obstacles=1)
    params = env.default_params(**QUIET, horizon=3)
    state = place(env.init(jax.random.key(0), params), agent=(80.0, 80.0), velocity=(0.0, 0.0), goal=(20.0, 20.0),
                  disks=[(140.0, 140.0)])
    for t in range(3):
        tr = env.transition(jax.random.key(t), state, jnp.int32(STAY), params)
        state = tr.state
    assert bool(tr.truncated) and not bool(tr.terminated) and float(env.metrics(state)["timeout"]) == 1.0
    assert float(env.metrics(state)["length"]) == 3.0


def test_the_progress_term_pays_the_approach_to_the_goal():
    env = Glide(num_obstacles=1)
    params = env.default_params(goal_move_prob=0.0, obstacle_move_prob=0.0)
    state = place(env.init(jax.random.key(0), params), agent=(80.0, 80.0), velocity=(1.0, 0.0), goal=(120.0, 80.0),
                  disks=[(20.0, 140.0)])
    tr = env.transition(jax.random.key(0), state, jnp.int32(RIGHT), params)
    assert float(tr.reward) == pytest.approx(4.0 * 1.5 / 160.0)  # 1.5 units closer, progress_weight 4


def test_disks_drift_in_bursts_of_5_to_20_steps_and_pause_between_them():
    env = Glide(num_obstacles=12)
    params = env.default_params()
    disks = env.init(jax.random.key(0), params).obstacles
    low, high = env.arena.free_box(env.arena.obstacle_radius)

    def body(movers, key):
        new = dynamics.drift_step(key, movers, low, high, params.obstacle_speed, params.obstacle_move_prob,
                                  params.obstacle_move_min, params.obstacle_move_max)
        return new, new

    _, trace = jax.jit(lambda d: jax.lax.scan(body, d, jax.random.split(jax.random.key(1), 3000)))(disks)
    pos = np.concatenate([np.asarray(disks.position)[None], np.asarray(trace.position)])  # [T + 1, K, 2]
    rem = np.concatenate([np.asarray(disks.remaining)[None], np.asarray(trace.remaining)])
    head = np.concatenate([np.asarray(disks.heading)[None], np.asarray(trace.heading)])
    step = np.linalg.norm(np.diff(pos, axis=0), axis=-1)  # [T, K]
    was_idle = rem[:-1] == 0
    started = was_idle & (rem[1:] > 0)
    moving = ~was_idle | started
    assert (step[~moving] == 0).all(), "an idle disk that starts no burst must not move"
    moved = np.isclose(step, 1.0, atol=1e-5)
    assert (moved | (step == 0))[moving].all(), "a disk in a burst moves 1 unit or is blocked"
    along = np.einsum("tkd,tkd->tk", np.diff(pos, axis=0), np.where(started[..., None], head[1:], head[:-1]))
    assert np.allclose(along[moved], 1.0, atol=1e-5), "a disk moves along its heading"
    durations = rem[1:][started] + 1
    assert durations.min() == 5 and durations.max() == 20 and len(np.unique(durations)) == 16
    assert 0.2 < started.sum() / was_idle.sum() < 0.3  # an idle disk starts with p = 0.25 per step
    assert 0.2 < was_idle.mean() < 0.6, "disks pause between bursts"
    assert ((pos >= low - 1e-5) & (pos <= high + 1e-5)).all(), "a disk entered a wall"
    angles = np.arctan2(head[1:][started][:, 1], head[1:][started][:, 0])
    assert np.histogram(angles, bins=8, range=(-math.pi, math.pi))[0].min() > 0, "headings point every way"


def test_start_states_keep_their_distances():
    env = Glide()
    params = env.default_params()
    states = jax.jit(jax.vmap(env.init, in_axes=(0, None)))(jax.random.split(jax.random.key(0), 512), params)
    a, g, o = (np.asarray(x) for x in (states.agent, states.goal.position, states.obstacles.position))
    low, high = env.arena.free_box(env.arena.obstacle_radius)
    assert ((a >= low) & (a <= high)).all() and ((g >= low) & (g <= high)).all()
    assert (np.linalg.norm(g - a, axis=-1) >= 48.0).all()
    assert (np.linalg.norm(o - a[:, None], axis=-1) >= 16.0).all()
    assert (np.asarray(states.velocity) == 0).all() and len(np.unique(np.asarray(states.seed))) == 512


def test_the_observation_draws_disks_now_and_before_the_goal_walls_plan_and_the_velocity(glide):
    env, params, start, _ = glide
    state = place(start, agent=(12.0, 80.0), velocity=(1.0, -0.5), goal=(22.0, 80.0))
    disks = still([(12.0, 60.0)])
    state = state.replace(obstacles=disks, previous_obstacles=jnp.float32([[12.0, 58.0]]))
    line = jnp.stack([jnp.arange(12.0, 31.0, 2.0), jnp.full((10,), 80.0)], axis=-1)  # 2 units apart, as planned
    plan = env.empty_plan()
    plan = plan.replace(waypoints=plan.waypoints.at[:10].set(line), count=jnp.int32(10))
    obs = env.draw(state, plan, params)
    assert isinstance(obs, ImageAndVector)
    np.testing.assert_allclose(np.asarray(obs.vector), [0.5, -0.25])
    image = np.asarray(obs.image).astype(int)
    # the view's top-left is (-20, 48): pixel [row, col] covers x in [-20 + 2 col, ...), y in [48 + 2 row, ...)
    assert image[6, 16, OBSTACLES] == 255 and image[1, 16, OBSTACLES] == 0  # the disk at y 60
    assert image[2, 16, PREVIOUS_OBSTACLES] > 0 and image[2, 16, OBSTACLES] == 0  # a step before, at y 58
    assert image[16, 21, GOAL] > 0 and image[16, 28, GOAL] == 0
    assert (image[:, :11, WALLS] == 255).all() and (image[:, 11:, WALLS] == 0).all()  # wall and outside: x < 2
    assert image[16, 16:26, PLAN].min() == 255 and image[15, 16:26, PLAN].max() == 0  # the line at y 80, x 12-30
    assert image[..., PLAN].sum() == 10 * 255
    assert env.observe(state, params).image[..., PLAN].max() == 0


def test_avoid_accelerates_away_from_the_nearest_disk_in_view(glide):
    env, params, start, _ = glide
    cases = {((90.0, 80.0), (80.0, 100.0)): LEFT, ((80.0, 70.0), (60.0, 90.0)): DOWN,
             ((74.0, 81.0), (80.0, 60.0)): RIGHT, ((80.0, 95.0), (140.0, 10.0)): UP}
    for (near, far), want in cases.items():
        state = place(start, disks=Drift(position=jnp.float32([far, near]), heading=jnp.float32([[1, 0], [1, 0]]),
                                         remaining=jnp.zeros(2, jnp.int32)))
        assert int(env.avoid_action(state, env.observe(state, params))) == want
    nobody = place(start, disks=[(150.0, 150.0)])  # out of view
    assert int(env.avoid_action(nobody, env.observe(nobody, params))) == STAY


def test_bad_settings_are_refused_with_one_line_naming_the_field():
    for settings, field in (({"max_speed": 0.0}, "max_speed"), ({"acceleration": -1.0}, "acceleration"),
                            ({"goal_move_min": 8, "goal_move_max": 6}, "goal_move_max"),
                            ({"obstacle_move_prob": 1.5}, "obstacle_move_prob"), ({"horizon": 0}, "horizon")):
        with pytest.raises(ConfigError, match=f"^{field}=") as err:
            GlideConfig(**settings)
        assert "\n" not in str(err.value)
    for settings, field in (({"view_size": 5}, "view_size"), ({"num_obstacles": -1}, "num_obstacles"),
                            ({"plan_view": "all"}, "plan_view"), ({"plan_samples": 0}, "plan_samples")):
        with pytest.raises(ConfigError, match=f"^{field}="):
            Glide(**settings)
    with pytest.raises(ConfigError, match="^plan_horizon=30 is not allowed on Glide"):
        Glide(plan_capacity=16, plan_horizon=30)
    with pytest.raises(ConfigError, match="Glide-v0 has no setting speed"):
        rtmr.make("Glide-v0", speed=3.0)


@pytest.mark.slow
def test_a_smoke_training_on_glide_runs_through(tmp_path):
    import dataclasses

    from rtmr.train.config import EnvConfig, RunOptions
    from rtmr.train.loop import train_run
    from rtmr.train.presets import preset

    config = dataclasses.replace(preset("smoke"), env=EnvConfig(name="glide", options={"horizon": 20}))
    result = train_run(config, RunOptions(out=tmp_path / "run", progress=False, tensorboard=False,
                                          checkpoint_every_s=0))
    mean = result["mean"]
    assert 0.0 <= mean["success_rate"] <= 1.0 and np.isfinite(mean["mean_return"])
    assert mean["success_rate"] + mean["collision_rate"] + mean["timeout_rate"] == pytest.approx(1.0)
    assert (tmp_path / "run" / "final_eval.json").exists()
