"""A short demo: a scripted agent in the toy maze under the real-time wrapper, printed step by step."""

from __future__ import annotations


def demo(delay: int = 3, plan_cost: float = 0.01, steps: int = 30, seed: int = 0) -> None:
    """Step the toy maze under the real-time wrapper with a plan-following agent and print each step.

    Args:
        delay: planning delay δ in steps.
        plan_cost: r^p charged per request.
        steps: how many steps to run.
        seed: random seed.
    """
    import jax
    import numpy as np

    import rtmr
    from rtmr.core.interface import CONTROL_NAMES, STAY
    from rtmr.agents.control import follow_plan_control

    env, params = rtmr.make("ToyMaze-v0", delay=delay, plan_cost=plan_cost)
    step = jax.jit(env.step)
    key = jax.random.key(seed)
    ts = env.reset(key, params)
    print(f"{env.name}: delay={params.delay.describe()} plan_cost={plan_cost}")
    print(" t  action      w  w/δ   waiting  plan  agent   reward")
    for t in range(steps):
        s = ts.state
        request = bool(s.plan.count == 0 and s.wait == 0)
        control = STAY if s.plan.count == 0 else int(follow_plan_control(s.plan, s.env_state.agent))
        action = control + env.n_control * int(request)
        key, sub = jax.random.split(key)
        ts = step(sub, s, action, params)
        o = ts.observation
        label = CONTROL_NAMES[control] + ("+plan" if request else "")
        print(
            f"{t:2d}  {label:<10}"
            f"{int(ts.state.wait):2d}  {float(o.wait_fraction):.2f}  {str(bool(o.waiting)):<7}"
            f"{int(ts.state.plan.count):4d}  {np.asarray(ts.state.env_state.agent)}  {float(ts.reward):+.2f}"
        )
        if bool(ts.done):
            print("episode finished:", {k: float(v) for k, v in ts.metrics.items()})
            break
