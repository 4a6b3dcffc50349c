"""The baselines' overrides on scripted states, and the fixed-N schedule on real episodes."""

from __future__ import annotations

from types import SimpleNamespace

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import rtmr
from rtmr.core.interface import DOWN, LEFT, RIGHT, STAY, UP
from rtmr.core.validation import ConfigError
from rtmr.core.realtime import RealTimeObservation
from rtmr.envs.gridworld.observation import avoid_control
from rtmr.train.methods import Method, apply_method, learned_components, parse_method


class _State:
    """The RealTimeState fields the methods read, as arrays."""

    def __init__(self, wait=0, t=0, plan_age=0):
        self.wait = jnp.asarray(wait, jnp.int32)
        self.t = jnp.asarray(t, jnp.int32)
        self.plan_age = jnp.asarray(plan_age, jnp.int32)
        self.env_state = None  # the gridworlds' avoid rule reads the image only


#: A real-time environment's declarations as the methods read them: the gridworlds' five controls,
#: Stay, and their avoid rule.
GRID = SimpleNamespace(n_control=5, env=SimpleNamespace(name="Grid", stay_action=STAY,
                                                        avoid_action=lambda state, image: avoid_control(image)))


def _obs(image=None, size=8):
    if image is None:
        image = np.zeros((size, size, 5), np.uint8)
    return RealTimeObservation(base=jnp.asarray(image), wait_fraction=jnp.float32(0), waiting=jnp.bool_(False))


def test_parse_accepts_the_paper_methods_and_names_what_is_allowed():
    assert parse_method("full") == Method("full")
    assert parse_method("fixed-20") == Method("fixed", 20)
    assert parse_method("Fixed-Literal-10") == Method("fixed-literal", 10)
    assert str(parse_method("fixed-literal-10")) == "fixed-literal-10"
    for bad in ("fixed", "fixed-0", "freeze-3", "plan", "fixed-x"):
        with pytest.raises(ConfigError, match="full, freeze, avoid, fixed-N, fixed-literal-N, fixed-clock-N"):
            parse_method(bad)


def test_full_overrides_nothing():
    for a in range(10):
        assert int(apply_method("full", GRID, _State(wait=5), _obs(), a)) == a


def test_freeze_stays_while_waiting_and_keeps_the_plan_bit():
    waiting, idle = _State(wait=3), _State(wait=0)
    for a in range(10):
        assert int(apply_method("freeze", GRID, waiting, _obs(), a)) == STAY + 5 * (a // 5)
        assert int(apply_method("freeze", GRID, idle, _obs(), a)) == a
    cl, pl = learned_components("freeze", waiting)
    assert (bool(cl), bool(pl)) == (False, True)
    cl, pl = learned_components("freeze", idle)
    assert (bool(cl), bool(pl)) == (True, True)


@pytest.mark.parametrize(
    "pixel, expected",
    [
        ((4, 6), LEFT),  # (row, col): to the right of the centre -> move left
        ((4, 1), RIGHT),
        ((7, 4), UP),  # below -> up
        ((0, 3), DOWN),
        ((1, 5), DOWN),  # dy = -2.5 vs dx = 1.5: the larger offset is vertical
    ],
)
def test_avoid_moves_away_from_a_planted_obstacle(pixel, expected):
    image = np.zeros((8, 8, 5), np.uint8)  # agent at the centre corner (4, 4) in pixel units
    image[pixel[0], pixel[1], 0] = 255
    assert int(avoid_control(jnp.asarray(image))) == expected
    assert int(apply_method("avoid", GRID, _State(wait=2), _obs(image), UP + 5)) == expected + 5
    assert int(apply_method("avoid", GRID, _State(wait=0), _obs(image), UP + 5)) == UP + 5  # not waiting: the policy's


def test_avoid_picks_the_nearest_obstacle_and_stays_with_none_in_view():
    image = np.zeros((8, 8, 5), np.uint8)
    image[4, 7, 0] = 255  # far right
    image[2, 4, 0] = 255  # nearer, above
    image[4, 4, 3] = 255  # a wall pixel (channel 3) is not an obstacle
    assert int(avoid_control(jnp.asarray(image))) == DOWN
    assert int(avoid_control(jnp.zeros((8, 8, 5), jnp.uint8))) == STAY
    batch = jnp.stack([jnp.asarray(image), jnp.zeros((8, 8, 5), jnp.uint8)])
    np.testing.assert_array_equal(avoid_control(batch), [DOWN, STAY])


def test_fixed_schedule_requests_at_start_and_n_steps_after_each_arrival():
    m = "fixed-10"
    cases = [
        (_State(t=0, wait=0, plan_age=0), True),  # first step of the episode
        (_State(t=5, wait=15, plan_age=5), False),  # waiting for the first plan
        (_State(t=20, wait=0, plan_age=0), False),  # plan just arrived
        (_State(t=29, wait=0, plan_age=9), False),
        (_State(t=30, wait=0, plan_age=10), True),  # N = 10 steps after the arrival
        (_State(t=31, wait=20, plan_age=11), False),
    ]
    for state, request in cases:
        for a in (1, 6):  # the policy's plan bit is ignored, its control kept
            assert int(apply_method(m, GRID, state, _obs(), a)) == 1 + 5 * request
    cl, pl = learned_components(m, _State())
    assert (bool(cl), bool(pl)) == (True, False)


def test_literal_schedule_is_t_mod_n():
    for t in range(25):
        assert int(apply_method("fixed-literal-10", GRID, _State(t=t, wait=7), _obs(), 3)) == 3 + 5 * (t % 10 == 0)


def _episode_counts(method: str, delay: int, steps: int = 100):
    env, params = rtmr.make("ToyMaze-v0", delay=delay, horizon=1000)

    @jax.jit
    def run(key):
        ts = env.reset(key, params)

        def body(ts, k):
            action = apply_method(method, env, ts.state, ts.observation, jnp.int32(STAY))
            nxt = env.step(k, ts.state, action, params)
            return nxt, None

        ts, _ = jax.lax.scan(body, ts, jax.random.split(key, steps))
        return ts.metrics

    return {k: int(v) for k, v in run(jax.random.PRNGKey(0)).items() if k.startswith("plans")}


def test_literal_variant_never_receives_a_plan_when_n_is_below_delta():
    counts = _episode_counts("fixed-literal-10", delay=20)
    assert counts["plans_requested"] == 10 and counts["plans_delivered"] == 0


@pytest.mark.parametrize("n, requests", [(10, [0, 30, 60, 90]), (20, [0, 40, 80]), (40, [0, 40, 80]), (80, [0, 80])])
def test_the_clock_reading_requests_on_multiples_of_n_when_no_plan_is_in_progress(n, requests):
    # At δ = 20 the periods are 30, 40, 40 and 80 steps: Fixed (20) and (40) plan equally often.
    assert parse_method(f"fixed-clock-{n}").label == f"Fixed Frequency ({n})"  # the paper's rows
    counts = _episode_counts(f"fixed-clock-{n}", delay=20, steps=100)
    delivered = sum(1 for t in requests if t + 21 <= 100)
    assert counts == {"plans_requested": len(requests), "plans_delivered": delivered, "plans_discarded": 0}


def test_fixed_variant_receives_one_plan_per_n_plus_delta_steps():
    counts = _episode_counts("fixed-10", delay=20, steps=100)
    # A plan requested at t arrives in the observation of t + δ + 1 (the wrapper's timeline), so
    # requests at t = 0, 31, 62, 93 and deliveries at t = 21, 52, 83.
    assert counts == {"plans_requested": 4, "plans_delivered": 3, "plans_discarded": 0}


def test_every_method_runs_in_one_compiled_program():
    """The method as a traced ``MethodCode`` argument: one trace serves every method, with the same
    actions and learned parts as each method given on its own."""
    traces = []

    @jax.jit
    def traced(code, fields, observation, action):
        traces.append(1)  # once per trace
        state = _State(*fields)
        return apply_method(code, GRID, state, observation, action), learned_components(code, state)

    rng = np.random.default_rng(0)
    n = 64
    fields = (rng.integers(0, 3, n), rng.integers(0, 50, n), rng.integers(0, 30, n))  # wait, t, plan_age
    state = _State(*fields)
    images = np.zeros((n, 8, 8, 5), np.uint8)
    images[np.arange(n), rng.integers(0, 8, n), rng.integers(0, 8, n), 0] = 255
    observation = _obs(images)
    action = jnp.asarray(rng.integers(0, 10, n), jnp.int32)
    methods = ["full", "freeze", "avoid", "fixed-10", "fixed-20", "fixed-literal-7"]
    executed = set()
    for m in methods:
        got, (cl, pl) = traced(parse_method(m).code(), fields, observation, action)
        want = apply_method(m, GRID, state, observation, action)
        want_cl, want_pl = learned_components(m, state)
        np.testing.assert_array_equal(got, want, err_msg=m)
        np.testing.assert_array_equal(cl, want_cl, err_msg=m)
        np.testing.assert_array_equal(pl, want_pl, err_msg=m)
        executed.add(tuple(np.asarray(got).tolist()))
    assert len(traces) == 1
    assert len(executed) == len(methods)  # the methods really differ on these states


@pytest.mark.parametrize("method, short", [("freeze", "Freeze"), ("avoid", "Avoid"), ("full", "Full"),
                                           ("fixed-clock-20", "Fixed (20)"),
                                           ("fixed-literal-10", "Fixed (10, literal)"),
                                           ("fixed-40", "Fixed (40, after arrival)")])
def test_short_labels_name_each_method_and_tell_the_readings_apart(method, short):
    assert parse_method(method).short_label == short
