"""rtmr screen: scripted stand-ins measure a world on the protocol's episodes, no training."""

import jax
import jax.numpy as jnp
import pytest

import rtmr
from rtmr.agents import standins
from rtmr.analysis.screen import run_standins, screen
from rtmr.core.interface import DOWN, RIGHT, UP, observation_parts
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
        got = int(standins.dodged(state.replace(env_state=moved), jnp.int32(RIGHT), 5.0, standins.body_for(env), params))
        if want is not None:
            assert got == want
        else:  # right would end 4 units from it: the safe move that strays least, a perpendicular one
            assert got in (UP, DOWN)


def test_a_dodge_that_reads_the_view_turns_only_from_robots_the_image_shows():
    env, params = rtmr.make("Warehouse-v2", delay=20, view_size=4)  # the image spans 4 units each side
    state = env.reset(jax.random.key(0), params).state
    es = state.env_state
    agent = jnp.array([40, 40], jnp.int32)
    dodge = standins.body_for(env).corner_contact + 1.0  # the base rule's, 6.7 units
    assert standins.body_for(env, "view").sight == 6.0  # a robot (half side 2) shows while its centre is within 6
    for x, seen in ((45, True), (47, False)):  # standing still, 5 or 7 units to the right
        obstacles = jnp.full_like(es.obstacles.position, 150).at[0].set(jnp.array([x, 40], jnp.int32))
        moved = es.replace(agent=agent, obstacles=es.obstacles.replace(position=obstacles), previous_obstacles=obstacles)
        at = state.replace(env_state=moved)
        image, _ = observation_parts(env.observe(at, params).base, ())
        assert bool(jnp.any(image[..., 0] > 0)) == seen  # the obstacle channel agrees with the sight
        from_state = int(standins.dodged(at, jnp.int32(RIGHT), dodge, standins.body_for(env), params))
        from_view = int(standins.dodged(at, jnp.int32(RIGHT), dodge, standins.body_for(env, "view"), params))
        assert from_state != RIGHT  # right would end 3 or 5 units from it, within the dodge
        assert (from_view != RIGHT) if seen else from_view == RIGHT
    with pytest.raises(ConfigError, match="sight='far'"):
        standins.body_for(env, "far")
    glide, _ = rtmr.make("Glide-v0", delay=20)
    with pytest.raises(ConfigError, match="sight='view' is not allowed for Glide"):
        standins.body_for(glide, "view")


def test_the_two_dodges_agree_where_the_image_shows_every_robot_in_reach_and_differ_at_a_small_view():
    names = ["freeze", "fixed-clock-20"]
    wide = [run_standins(names, "Warehouse-v2", {"view_size": 8}, 20, 32, sight=s) for s in standins.SIGHTS]
    assert wide[0] == wide[1]
    small = [run_standins(names, "Warehouse-v2", {"view_size": 4}, 20, 32, sight=s) for s in standins.SIGHTS]
    assert small[0] != small[1]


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
    assert printed["sight"] == "state"
    with pytest.raises(ConfigError, match="standins='sometimes'"):
        screen(env="Warehouse-v2", episodes=4, standins="sometimes")
    with pytest.raises(ConfigError, match="ToyMaze has no stand-in"):
        screen(env="ToyMaze-v0", episodes=4)
    with pytest.raises(ConfigError, match="no setting bogus"):
        screen(env="Warehouse-v2", episodes=4, options=("bogus=1",))


def test_worlds_that_differ_in_traced_settings_share_a_compile_and_match_one_at_a_time():
    from rtmr.analysis.screen import run_worlds, static_key

    near, far = {"obstacle_clearance": 4.0}, {"obstacle_clearance": 30.0}
    assert static_key("Warehouse-v2", near) == static_key("Warehouse-v2", far)
    assert static_key("Warehouse-v2", {"view_size": 10}) != static_key("Warehouse-v2", {})
    got = run_worlds([(near, ["freeze"]), (far, ["freeze", "avoid"])], "Warehouse-v2", 20, 8)
    assert set(got[0]) == {"freeze"} and set(got[1]) == {"freeze", "avoid"}
    for options, result in zip((near, far), got):
        assert result["freeze"] == run_standins(["freeze"], "Warehouse-v2", options, 20, 8)["freeze"]


def test_a_grid_is_every_combination_and_refuses_a_setting_given_twice(capsys):
    from rtmr.analysis.screen import parse_grid

    assert parse_grid(["view_size=8,16", "robot_routes=lanes,floor"]) == [
        {"view_size": 8, "robot_routes": "lanes"}, {"view_size": 8, "robot_routes": "floor"},
        {"view_size": 16, "robot_routes": "lanes"}, {"view_size": 16, "robot_routes": "floor"}]
    with pytest.raises(ConfigError, match="NAME=VALUE,VALUE"):
        parse_grid(["view_size"])
    with pytest.raises(ConfigError, match="one axis only"):
        parse_grid(["view_size=8", "view_size=16"])
    with pytest.raises(ConfigError, match="both set obstacle_clearance"):
        screen(env="Warehouse-v2", episodes=4, grid=("obstacle_clearance=4,8",), options=("obstacle_clearance=8",))
    got = screen(env="Warehouse-v2", episodes=4, standins="freeze,no-obstacles", grid=("obstacle_clearance=4.0,30.0",))
    text = capsys.readouterr().out
    assert [w["options"] for w in got] == [{"obstacle_clearance": 4.0}, {"obstacle_clearance": 30.0}]
    assert "| obstacle_clearance=4.0 | Freeze (stand-in) |" in text and "| obstacle_clearance=30.0 | no obstacles |" in text
    assert all(w["standins"]["no-obstacles"]["collision"] == 0.0 for w in got)


def _glide_state(agent, velocity, disk):
    """A Glide-v0 real-time state with the agent at ``agent`` moving at ``velocity`` and one
    standing disk at ``disk``, every other disk far off in a corner."""
    env, params = rtmr.make("Glide-v0", delay=20, num_obstacles=2)
    state = env.reset(jax.random.key(0), params).state
    es = state.env_state
    disks = jnp.array([disk, [150.0, 150.0]], jnp.float32)
    moved = es.replace(agent=jnp.array(agent, jnp.float32), velocity=jnp.array(velocity, jnp.float32),
                       obstacles=es.obstacles.replace(position=disks), previous_obstacles=disks)
    return env, params, state.replace(env_state=moved)


def test_a_point_mass_dodge_looks_ahead_at_its_inertia_and_at_the_walls():
    from rtmr.core.interface import LEFT, STAY

    body_of = standins.body_for
    # moving right at top speed, a disk 30 units ahead: holding Right stays clear
    env, params, state = _glide_state([60.0, 80.0], [2.0, 0.0], [90.0, 80.0])
    body = body_of(env)
    assert body.contact == 8.0 and body.corner_contact == 8.0
    assert int(standins.dodged(state, jnp.int32(RIGHT), 9.0, body, params.env)) == RIGHT
    # 14 units ahead: Right and Up still glide into it within the look-ahead; braking (Stay) stops
    # 3 units on, 11 from the disk, and it agrees with Right more than Left does
    env, params, state = _glide_state([60.0, 80.0], [2.0, 0.0], [74.0, 80.0])
    margins = body.margins(state, params.env, 9.0)
    assert bool(margins[RIGHT] < 0) and bool(margins[UP] < 0) and bool(margins[STAY] >= 0)
    assert int(standins.dodged(state, jnp.int32(RIGHT), 9.0, body, params.env)) == STAY
    # the right wall 6 units away and nothing near: the walls end a Glide episode, so Right is unsafe
    env, params, state = _glide_state([150.0, 80.0], [2.0, 0.0], [20.0, 20.0])
    assert int(standins.dodged(state, jnp.int32(RIGHT), 9.0, body, params.env)) in (STAY, LEFT)


def test_glide_is_screened_and_its_rule_reaches_the_goal_with_no_disks():
    out = run_standins(["freeze", "no-obstacles"], "Glide-v0", {}, 20, 4)
    for r in out.values():
        assert r["success"] + r["collision"] + r["timeout"] == pytest.approx(1.0)
    assert out["no-obstacles"]["success"] == 1.0 and out["no-obstacles"]["plans"] >= 1.0


def test_with_reasks_adds_the_rules_requests_and_keeps_everything_else():
    from rtmr.core.interface import STAY
    from rtmr.eval.evaluate import evaluate

    env, params = rtmr.make("Warehouse-v2", delay=20, view_size=4, horizon=120)  # an 8-unit view: the goal unseen
    n = env.n_control
    stand = lambda keys, states, obs: jnp.full(states.wait.shape, STAY, jnp.int32)  # noqa: E731  never asks
    always = lambda keys, states, obs: jnp.full(states.wait.shape, STAY + n, jnp.int32)  # noqa: E731
    reask = standins.with_reasks(stand, env)
    keys = jax.random.split(jax.random.key(1), 6)
    ts = jax.vmap(env.reset, in_axes=(0, None))(keys, params)
    due = jax.vmap(lambda s, o: standins.reask_due(s, o, standins.body_for(env)))(ts.state, ts.observation)
    assert bool(jnp.all(due))  # no plan yet, nothing in flight, the goal out of view
    assert bool(jnp.all(reask(keys, ts.state, ts.observation) == STAY + n))
    # a request of its own is kept as it is
    assert bool(jnp.all(standins.with_reasks(always, env)(keys, ts.state, ts.observation) == STAY + n))
    # over whole episodes: the standing policy never asks; with the re-asks it asks at the start
    # and, since standing never uses a plan up, never again (nor while one is in flight)
    plain = evaluate(env, params, stand, episodes=16, batch=16)["episodes"]
    added = evaluate(env, params, reask, episodes=16, batch=16)["episodes"]
    assert max(plain["plans_requested"]) == 0
    long_enough = [r for r, n in zip(added["plans_requested"], added["length"]) if n > 20]
    assert long_enough and all(r == 1 for r in long_enough)
    assert max(added["plans_discarded"]) == 0
