"""``rtmr render``: draw an episode of a policy in a gridworld to a GIF or a PNG."""

from __future__ import annotations

from typing import Any

from rtmr.core.interface import ConfigError

POLICIES = ("random", "heuristic")


def checkpoint_policy(path: str) -> Any:
    """The policy stored at ``path``, as ``(key, state, observation) -> action``.

    HOOK for the trainer: this needs a module ``rtmr.train.checkpoint`` with
    ``load_policy(path)`` returning a function ``(key, observation) -> [] int32 joint action`` of
    one unbatched ``RealTimeObservation``. Until that exists a clear error is raised.
    """
    try:
        from rtmr.train import checkpoint
    except ModuleNotFoundError as err:
        if not (err.name or "").startswith("rtmr"):
            raise
        checkpoint = None
    load = getattr(checkpoint, "load_policy", None)
    if load is None:
        raise ConfigError(
            f"checkpoint={path!r} is not available yet: rendering a trained policy needs "
            "rtmr.train.checkpoint.load_policy(path), which does not exist yet; use --policy random or heuristic"
        )
    act = load(path)
    return lambda key, state, observation: act(key, observation)


def scripted_policy(name: str, env: Any) -> Any:
    """``random`` or ``heuristic`` as ``(key, state, observation) -> action``."""
    from rtmr.agents.scripted import heuristic_policy, random_policy

    if name == "random":
        return lambda key, state, observation: random_policy(key, env.num_actions)
    if name == "heuristic":
        return lambda key, state, observation: heuristic_policy(key, state, env.n_control)
    raise ConfigError(f"policy={name!r} is not allowed: policy must be one of {', '.join(POLICIES)}")


def render(
    env: str = "warehouse",
    policy: str = "heuristic",
    out: str = "episode.gif",
    seed: int = 0,
    delay: int = 2,
    steps: int = 500,
    checkpoint: str | None = None,
) -> None:
    """Render one episode of a policy: a GIF of every step, or with a ``.png`` out its last frame.

    Args:
        env: environment name (warehouse, evade; any registered gridworld).
        policy: random or heuristic (ignored when a checkpoint is given).
        out: output file, ``.gif`` for the episode, ``.png`` for one frame (the last one drawn).
        seed: random seed of the episode.
        delay: planning delay δ in steps.
        steps: most steps to run; the episode may end sooner.
        checkpoint: a trained policy to load instead of a scripted one (not available yet).
    """
    import jax

    import rtmr
    from rtmr.viz import viewer

    if steps < 0:
        raise ConfigError(f"steps={steps!r} is not allowed: steps must be an integer >= 0")
    if not out.lower().endswith((".gif", ".png")):
        raise ConfigError(f"out={out!r} is not allowed: out must end in .gif or .png")
    rt_env, params = rtmr.make(env, delay=delay)
    fn = checkpoint_policy(checkpoint) if checkpoint is not None else scripted_policy(policy, rt_env)
    name = "checkpoint" if checkpoint is not None else policy
    title = f"{rt_env.env.name} / {name}"
    history = viewer.run_episode(rt_env, params, fn, jax.random.key(seed), steps)
    if out.lower().endswith(".png"):
        state, observation = history[-1]
        viewer.save_png(viewer.render_frame(rt_env, state, params, observation, title=title), out)
    else:
        frames = [viewer.render_frame(rt_env, s, params, o, title=title) for s, o in history]
        viewer.save_gif(frames, out)
    metrics = {k: float(v) for k, v in history[-1][0].env_state.__dict__.items() if k in ("success", "collision", "timeout")}
    print(f"wrote {out}: {len(history) - 1} steps, {metrics}")
