"""rtmr screen: scripted stand-ins measure a world on the protocol's episodes, no training."""

import jax
import jax.numpy as jnp
import pytest

import rtmr
from rtmr.agents import standins
from rtmr.analysis.screen import run_standins, screen
from rtmr.core.interface import DOWN, RIGHT, UP
from rtmr.core.validation import ConfigError


def test_the_dodge_keeps_a_move_that_is_safe_and_leaves_one_that_is_not():
    env, params = rtmr.make("Warehouse-v2", delay=20)
    state = env.reset(jax.random.key(0), params).state
    es = state.env_state
    agent = jnp.array([40, 40], jnp.int32)
    far = jnp.full_like(es.obstacles.position, 150)
    near = far.at[0].set(jnp.array([46, 40], jnp.int32))  # 6 units to the right, standing still
    for obstacles, want in ((far, RIGHT), (near, None)):
        moved = es.replace(agent=agent, obstacles=es.obstacles.replace(position=obstacles), previous_obstacles=obstacles)
        got = int(standins.dodged(state.replace(env_state=moved), jnp.int32(RIGHT), dodge=5.0))
        if want is not None:
            assert got == want
        else:  # right would end 4 units from it: the safe move that strays least, a perpendicular one
            assert got in (UP, DOWN)


def test_stand_ins_share_the_protocols_episodes_and_the_methods_fixed_parts():
    out = run_standins(["freeze", "timing", "one-plan", "fixed-clock-20"], "Warehouse-v2", {}, 20, 8)
    for r in out.values():
        assert r["success"] + r["collision"] + r["timeout"] == pytest.approx(1.0)
        assert r["collision"] == pytest.approx(r["collision_waiting"] + r["collision_moving"])
        assert 0.0 <= r["goal_in_view"] <= 1.0
    assert out["one-plan"]["plans"] == pytest.approx(1.0)  # exactly one plan an episode
    assert out["fixed-clock-20"]["plans"] > out["timing"]["plans"]  # the clock asks more often here


def test_the_command_prints_a_table_and_refuses_what_it_cannot_screen(capsys):
    got = screen(env="Warehouse-v2", episodes=4, standins="freeze,no-obstacles")
    text = capsys.readouterr().out
    assert "| Freeze (stand-in) |" in text and "| no obstacles |" in text and "no training" in text
    assert got["no-obstacles"]["collision"] == 0.0
    import json

    as_json = screen(env="Warehouse-v2", episodes=4, standins="no-obstacles", json=True)
    printed = json.loads(capsys.readouterr().out)
    assert printed["standins"] == as_json and printed["env"] == "Warehouse-v2" and printed["delay"] == 20
    with pytest.raises(ConfigError, match="standins='sometimes'"):
        screen(env="Warehouse-v2", episodes=4, standins="sometimes")
    with pytest.raises(ConfigError, match="gridworld"):
        screen(env="ToyMaze-v0", episodes=4)
    with pytest.raises(ConfigError, match="no setting bogus"):
        screen(env="Warehouse-v2", episodes=4, options=("bogus=1",))
