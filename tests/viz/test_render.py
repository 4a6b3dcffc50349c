"""The renderer: frames of the right size, PNG and GIF files, the ``rtmr render`` command."""

from __future__ import annotations

import jax
import numpy as np
import pytest
from PIL import Image

import rtmr
from rtmr.agents.scripted import scripted_policy
from rtmr.core.validation import ConfigError
from rtmr.core.vector import record_episode
from rtmr.viz import commands, viewer


@pytest.fixture(scope="module")
def episode():
    env, params = rtmr.make("Warehouse-v0", delay=2)
    policy = scripted_policy("heuristic", env)
    history = record_episode(env, params, policy, jax.random.key(0), steps=6)
    return env, params, history


def test_frame_shows_world_and_all_channels(episode):
    env, params, history = episode
    state, obs = history[-1]
    frame = viewer.render_frame(env, state, params, obs, scale=3)
    world = viewer.draw_world(env, state, scale=3)
    assert world.size == (480, 480)
    assert frame.width > world.width + 2 * 128 and frame.height >= world.height
    pixels = np.asarray(world)
    agent = np.asarray(state.env_state.agent) * 3
    assert tuple(pixels[agent[1], agent[0]]) == viewer.GREEN  # agent at its centre
    goal = np.asarray(state.env_state.goal.position) * 3
    assert tuple(pixels[goal[1], goal[0]]) == viewer.BLUE
    robot = np.asarray(state.env_state.obstacles.position[0]) * 3
    assert tuple(pixels[robot[1], robot[0]]) in (viewer.RED, viewer.GREEN, viewer.BLUE)
    assert (pixels == np.array(viewer.GRAY)).all(-1).mean() > 0.2  # shelves and boundary
    tiles = viewer.observation_tiles(np.asarray(obs.base))
    assert [name for name, _ in tiles][:5] == ["obstacles", "previous obstacles", "goal", "walls", "plan"]


def test_png_and_gif_files(episode, tmp_path):
    env, params, history = episode
    frames = [viewer.render_frame(env, s, params, o) for s, o in history]
    png, gif = tmp_path / "frame.png", tmp_path / "episode.gif"
    viewer.save_png(frames[-1], str(png))
    viewer.save_gif(frames, str(gif))
    with Image.open(png) as im:
        assert im.size == frames[-1].size
    with Image.open(gif) as im:
        assert im.size == frames[0].size and im.n_frames == len(history) == 7


def test_render_command(tmp_path, capsys):
    out = tmp_path / "evade.gif"
    commands.render(env="evade", policy="random", out=str(out), seed=1, delay=2, steps=3)
    with Image.open(out) as im:
        assert 2 <= im.n_frames <= 4
    png = tmp_path / "evade.png"
    commands.render(env="evade", policy="heuristic", out=str(png), steps=2)
    assert png.exists() and "wrote" in capsys.readouterr().out
    still = tmp_path / "still.gif"  # the stay policy, with an environment setting
    commands.render(env="warehouse", policy="stay", out=str(still), steps=4, options=("num_obstacles=0",))
    with Image.open(still) as im:
        assert im.n_frames == 5
    env, params = rtmr.make("warehouse", delay=2, num_obstacles=0)
    states = [s for s, _ in record_episode(env, params, scripted_policy("stay", env), jax.random.key(0), 4)]
    assert all((s.env_state.agent == states[0].env_state.agent).all() and s.plan.is_empty for s in states)


def test_render_refuses_what_it_cannot_do(tmp_path):
    with pytest.raises(ConfigError, match="policy='greedy'"):
        commands.render(policy="greedy", out=str(tmp_path / "x.gif"), steps=1)
    with pytest.raises(ConfigError, match="out="):
        commands.render(out=str(tmp_path / "x.mp4"), steps=1)
    with pytest.raises(ConfigError, match="no checkpoint found"):
        commands.render(checkpoint=str(tmp_path / "no_run"), out=str(tmp_path / "x.gif"), steps=1)
    with pytest.raises(ConfigError, match="options=.*checkpoint"):
        commands.render(checkpoint=str(tmp_path / "no_run"), out=str(tmp_path / "x.gif"), options=("view_size=16",))
    with pytest.raises(ConfigError, match="no setting bogus"):
        commands.render(out=str(tmp_path / "x.gif"), steps=1, options=("bogus=1",))


def test_a_glide_frame_shows_its_world_and_an_episode_makes_a_gif(tmp_path):
    env, params = rtmr.make("Glide-v0", delay=2)
    history = record_episode(env, params, scripted_policy("random", env), jax.random.key(0), steps=3)
    state, obs = history[-1]
    world = viewer.draw_glide(env, state, scale=3)
    assert world.size == (480, 480)
    pixels = np.asarray(world)
    agent = (np.asarray(state.env_state.agent) * 3).astype(int)
    assert tuple(pixels[agent[1], agent[0]]) == viewer.GREEN
    goal = (np.asarray(state.env_state.goal.position) * 3).astype(int)
    assert tuple(pixels[goal[1], goal[0]]) == viewer.BLUE
    disk = (np.asarray(state.env_state.obstacles.position[0]) * 3).astype(int)
    assert tuple(pixels[disk[1], disk[0]]) in (viewer.RED, viewer.GREEN, viewer.BLUE)
    assert tuple(pixels[1, 1]) == viewer.GRAY  # the wall band
    frame = viewer.render_frame(env, state, params, obs)
    assert frame.width > world.width + 128 and frame.height >= world.height
    out = tmp_path / "glide.gif"
    commands.render(env="glide", policy="random", out=str(out), steps=2)
    with Image.open(out) as im:
        assert im.n_frames == 3 and im.size[0] > 480


def test_the_standin_policy_drives_the_point_mass_to_its_goal(capsys):
    env, params = rtmr.make("Glide-v0", delay=10, num_obstacles=0)
    with pytest.raises(ConfigError, match="policy=standin needs the environment's params"):
        scripted_policy("standin", env)
    history = record_episode(env, params, scripted_policy("standin", env, params), jax.random.key(4), steps=500)
    last = history[-1][0].env_state
    assert float(last.success) == 1.0 and len(history) - 1 < 500  # reached, not timed out
    assert int(history[-1][0].plans_requested) >= 1
