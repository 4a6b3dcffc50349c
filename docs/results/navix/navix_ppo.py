"""Navix's own PPO on the same two tasks (the fallback README.md's rule names when rtmr's `never`
fails it): ``navix.agents.PPO`` at its defaults (1 M frames, 16 environments × 128 steps, one
epoch of 8 minibatches, lr 2.5e-4 annealed, entropy 0.01), its ActorCritic with MLP encoders over
the flattened symbolic observation, seeds 0-4. Each trained policy is then evaluated like rtmr's
runs: 2048 episodes, each to its first end (Navix's own ``max_steps`` = 100), once with the most
likely action (deterministic, Table 3's protocol) and once sampled.

    python docs/results/navix/navix_ppo.py      # writes results/navix/navix_ppo.json

Needs ``pip install -e ".[navix]"`` (navix brings distrax and rlax).
"""

from __future__ import annotations

import json
import pathlib
import time

OUT = pathlib.Path("results/navix/navix_ppo.json")
ENVS = ("Navix-Empty-Random-8x8-v0", "Navix-Dynamic-Obstacles-6x6-Random-v0")
SEEDS = range(5)
EPISODES = 2048


def run(name: str, seed: int) -> dict:
    import flax.linen as nn
    import jax
    import jax.numpy as jnp
    import navix as nx
    from navix.agents import PPO, PPOHparams
    from navix.agents.models import ActorCritic, MLPEncoder

    env = nx.make(name)
    flat = lambda: nn.Sequential([lambda x: jnp.ravel(x).astype(jnp.float32), MLPEncoder()])  # noqa: E731
    network = ActorCritic(action_dim=len(env.action_set), actor_encoder=flat(), critic_encoder=flat())
    agent = PPO(hparams=PPOHparams(budget=1_000_000), network=network, env=env)
    t0 = time.time()
    state, logs = jax.jit(agent.train)(jax.random.PRNGKey(seed))
    jax.block_until_ready(state.params)
    seconds = time.time() - t0
    # The training's own success, as Navix logs it: episodes ending with return 1, last 10 % of updates.
    mask, returns = logs["done_mask"], logs["returns"]
    tail = slice(int(0.9 * mask.shape[0]), None)
    train_success = float(jnp.sum((returns[tail] == 1.0) & mask[tail]) / jnp.maximum(jnp.sum(mask[tail]), 1))

    def episodes(key, sample: bool):
        def one(key):
            reset_key, key = jax.random.split(key)
            ts = env.reset(reset_key)

            def body(carry, key):
                ts, ended, out = carry
                logits = network.apply(state.params, ts.observation, method="policy").logits
                action = jax.random.categorical(key, logits) if sample else jnp.argmax(logits)
                nxt = env.step(ts, action)
                now = nxt.is_done() & ~ended
                # rtmr's adapter's rule: a ball hit is a collision even on the goal; else the goal is a success
                end, events = nxt.is_termination(), nxt.state.events
                hit = end & events.ball_hit.happened
                row = jnp.stack([end & events.goal_reached.happened & ~hit, hit, nxt.is_truncation() & ~end])
                return (nxt, ended | nxt.is_done(), jnp.where(now, row, out)), None

            (_, _, out), _ = jax.lax.scan(body, (ts, jnp.zeros((), bool), jnp.zeros(3, bool)),
                                          jax.random.split(key, env.max_steps))
            return out

        out = jax.jit(jax.vmap(one))(jax.random.split(key, EPISODES))
        success, collision, timeout = (float(v) for v in out.mean(axis=0))
        return {"success_rate": success, "collision_rate": collision, "timeout_rate": timeout}

    from rtmr.provenance import machine

    key = jax.random.PRNGKey(1000 + seed)
    return {"env": name, "seed": seed, "machine": machine(), "train_seconds": round(seconds, 1), "train_success_last10pct": train_success,
            "deterministic": episodes(key, False), "sampled": episodes(key, True)}


def main() -> None:
    done = json.loads(OUT.read_text()) if OUT.exists() else []
    have = {(r["env"], r["seed"]) for r in done}
    for name in ENVS:
        for seed in SEEDS:
            if (name, seed) in have:
                continue
            done.append(run(name, seed))
            OUT.parent.mkdir(parents=True, exist_ok=True)
            OUT.write_text(json.dumps(done, indent=1) + "\n")
            print(json.dumps(done[-1]), flush=True)


if __name__ == "__main__":
    main()
