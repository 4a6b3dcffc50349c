import jax
import jax.numpy as jnp
import numpy as np
import pytest

import rtmr
from rtmr.agents.control import follow_plan_control
from rtmr.core.validation import ConfigError
from rtmr.eval.evaluate import EVAL_SEED, evaluate

N = 5
SMALL = ("#####", "#A..#", "#...#", "#..G#", "#####")


def random_policy(keys, states, obs):
    return jax.vmap(lambda k: jax.random.randint(k, (), 0, 2 * N))(keys)


def plan_follower(keys, states, obs):
    control = jax.vmap(lambda p, a: follow_plan_control(p, a))(states.plan, states.env_state.agent)
    request = (states.plan.count == 0) & (states.wait == 0)
    return control + N * request.astype(jnp.int32)


def replay_random(env, params, i, steps):
    """Evaluation episode ``i`` of ``random_policy`` stepped by hand with the protocol's keys:
    (the last time step, the actions taken, the rewards paid), to its end or ``steps`` steps."""
    reset_root, step_root, act_root = jax.random.split(jax.random.key(EVAL_SEED), 3)
    ts = env.reset(jax.random.fold_in(reset_root, i), params)
    actions, rewards = [], []
    for t in range(steps):
        a = int(jax.random.randint(jax.random.fold_in(jax.random.fold_in(act_root, i), t), (), 0, 2 * N))
        ts = env.step(jax.random.fold_in(jax.random.fold_in(step_root, i), t), ts.state, a, params)
        actions.append(a)
        rewards.append(float(ts.reward))
        if bool(ts.done):
            break
    return ts, actions, rewards


def test_rates_add_up_and_plan_counts_match_a_manual_replay():
    env, params = rtmr.make("ToyMaze-v0", layout=SMALL, delay=3, horizon=40)
    result = evaluate(env, params, random_policy, episodes=24, batch=10)
    s, ep = result["summary"], result["episodes"]
    assert s["episodes"] == 24
    assert s["success_rate"] + s["collision_rate"] + s["timeout_rate"] == 1.0
    assert 0 < s["timeout_rate"] < 1
    # replay episode 13 by hand with the same keys
    i = 13
    ts, actions, _ = replay_random(env, params, i, 40)
    assert ep["plans_requested"][i] == sum(a >= N for a in actions)
    assert ep["length"][i] == len(actions)
    assert ep["success"][i] == float(ts.metrics["success"])


def test_the_same_episodes_whatever_the_batching_and_a_planner_beats_random():
    env, params = rtmr.make("ToyMaze-v0", delay=2, horizon=60)
    a = evaluate(env, params, plan_follower, episodes=12, batch=12)
    b = evaluate(env, params, plan_follower, episodes=12, batch=5)
    assert a["episodes"] == b["episodes"]
    assert a["summary"]["success_rate"] == 1.0
    assert a["summary"]["plans_per_episode"] == 1.0
    r = evaluate(env, params, random_policy, episodes=12, batch=12)
    assert r["summary"]["success_rate"] < 0.5


def test_discounted_return_is_the_learners_objective_and_changes_nothing_else():
    env, params = rtmr.make("ToyMaze-v0", layout=SMALL, delay=3, horizon=40)
    plain = evaluate(env, params, random_policy, episodes=24, batch=10)
    undiscounted = evaluate(env, params, random_policy, episodes=24, batch=10, discount=1.0)
    gamma = 0.9
    discounted = evaluate(env, params, random_policy, episodes=24, batch=10, discount=gamma)
    ep = discounted["episodes"]
    # the other per-episode results are those of the plain evaluation
    assert {k: v for k, v in ep.items() if k != "discounted_return"} == plain["episodes"]
    # γ = 1: R_e summed, less r^p per request
    np.testing.assert_allclose(undiscounted["episodes"]["discounted_return"],
                               np.array(ep["return"]) - float(params.plan_cost) * np.array(ep["plans_requested"]),
                               rtol=1e-5, atol=1e-6)
    # γ < 1: episode 13 replayed by hand with the same keys
    _, _, rewards = replay_random(env, params, 13, 40)
    np.testing.assert_allclose(ep["discounted_return"][13], sum(gamma**t * r for t, r in enumerate(rewards)), rtol=1e-5)
    assert discounted["summary"]["mean_discounted_return"] == pytest.approx(np.mean(ep["discounted_return"]))
    assert "mean_discounted_return" not in plain["summary"]


@pytest.mark.parametrize("discount", [0.0, 1.5, -0.1])
def test_discount_out_of_range_is_refused(discount):
    env, params = rtmr.make("ToyMaze-v0", layout=SMALL, delay=3, horizon=40)
    with pytest.raises(ConfigError, match="discount"):
        evaluate(env, params, random_policy, episodes=4, discount=discount)
