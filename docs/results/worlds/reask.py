"""Would a learned Freeze that asked again pass? (#31; the rule in README.md, "Would a learned
Freeze that asked again pass?", written before this ran.)

    python docs/results/worlds/reask.py RUN [RUN ...] [--episodes 2048] [--out docs/results/worlds/reask.md]
    python docs/results/worlds/reask.py RUN [RUN ...] --rewards    # writes reask_rewards.md
    ... [--rule "SECTION"]    # the README.md section whose rule reads the page (other worlds' probes)
    ... --refuges             # H re-asks only out of every robot's way (a Warehouse floor's refuges)

Each RUN is a ``confirm.py`` output folder holding a trained Freeze (``<env>/freeze/seed0``). Its
policy is evaluated by Table 3's protocol (deterministic, δ = 20, the same episodes) as trained
(L) and with the Freeze stand-in's re-ask added (H, ``rtmr.agents.standins.with_reasks``). For
each: success / collisions / time-outs, plans, and the discounted return J = Σ γ^t r_t with the
run's own γ; J(H) − J(L) paired by episode with its 95 % Student-t interval; and parts 1 and 4 of
the training criterion for H (``confirm.parts``). Writes a markdown page and prints it.

With ``--rewards`` (the rule "Which R_e would make asking again pay?"): the same L and H episodes,
each step's outcome, progress term and request recorded once, counted under every R_e variant of
``VARIANTS`` by ``rtmr.envs.episode.outcome_reward`` (R_e does not change the dynamics); ΔJ per
variant and world. The trained R_e counted this way must equal the reward the environment paid.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def _confirm():
    from rtmr.results.scripts import load_script

    return load_script(HERE / "confirm.py", "worlds_confirm")


def seed_folder(run: Path) -> Path:
    """The Freeze seed-0 folder inside a ``confirm.py`` output folder (or the folder itself)."""
    if (run / "config.json").is_file():
        return run
    found = sorted(run.glob("*/freeze/seed0"))
    if not found:
        raise SystemExit(f"{run} holds no trained Freeze (no */freeze/seed0 folder in it)")
    return found[0]


def trained_freeze(run: Path):
    """(folder, config, env, params, learned act, γ) of the Freeze seed 0 in ``run``, at δ = 20."""
    from rtmr.train.policy import load_config, load_policy, make_act, make_env

    folder = seed_folder(run)
    config = load_config(folder)
    if str(config.method) != "freeze":
        raise SystemExit(f"{folder} trained {config.method}, not Freeze")
    env, params = make_env(config, 20)
    return folder, config, env, params, make_act(load_policy(folder), env), float(config.ppo.discounting)


def header(title: str, results: list[dict], episodes: int, flags: str, rule: str, text: str) -> list[str]:
    """A page's first lines: its title, the command that made it, the machine and day, its rule."""
    from rtmr.provenance import machine, today

    runs = " ".join(r["source"] for r in results)
    return [f"# {title}", "",
            f"Made by `python docs/results/worlds/reask.py {runs} --episodes {episodes}{flags}` ({machine()}, {today()});"
            f" the rule that reads it: [README.md](README.md), \"{rule}\", written before it ran. {text}", ""]


def world_labels(results: list[dict]) -> tuple[str, list[str]]:
    """The options every probed world shares (``k=v ...``) and, per world, the rest as a markdown
    cell (its label; "the shared ones only" for a world with no other)."""
    def pairs(r):
        return {f"{k}={v}" for k, v in r["options"].items()}

    common = set.intersection(*(pairs(r) for r in results))
    rest = [" ".join(sorted(pairs(r) - common)) for r in results]
    return " ".join(sorted(common)), [f"`{x}`" if x else "the shared ones only" for x in rest]


def trained_r_e(results: list[dict]) -> str:
    """The R_e the probed Freezes were trained with, in ``VARIANTS``' settings."""
    found = {" ".join(f"{k}={v:g}" for k, v in r["r_e"].items()) for r in results}
    if len(found) > 1:
        raise SystemExit(f"the runs were trained with different R_e ({sorted(found)}): probe them separately")
    return found.pop()


def rates(result: dict) -> dict[str, float]:
    """An ``evaluate`` result's rates (%), plans and J, with the collisions while a plan was in
    progress (for Freeze: hit standing still while waiting)."""
    from rtmr.core.vector import plans_in_flight

    summary, episodes = result["summary"], result["episodes"]
    waiting = np.asarray(episodes["collision"], bool) & (plans_in_flight(episodes) > 0)
    return {"success": 100 * summary["success_rate"], "collision": 100 * summary["collision_rate"],
            "collision_waiting": 100 * float(waiting.mean()), "timeout": 100 * summary["timeout_rate"],
            "plans": summary["plans_per_episode"], "J": summary["mean_discounted_return"]}


#: The section of README.md whose rule reads the pages unless ``--rule`` names another.
RULE = "Would a learned Freeze that asked again pass?"
REWARDS_RULE = "Which R_e would make asking again pay?"

#: The R_e variants of the rule, every combination: (collision_refund, success_reward, progress_weight).
VARIANTS = [(c, r, w) for c in (1.0, 0.0) for r in (1.0, 2.0, 4.0) for w in (4.0, 1.0)]


def recorded_returns(env, params, act, episodes: int, gamma: float, batch: int = 512) -> dict[tuple, np.ndarray]:
    """Per variant of ``VARIANTS``: each episode's discounted return [episodes] under that R_e,
    from one rollout of ``act`` on the evaluation episodes that records each step's outcome,
    progress term and request; raises if the environment's own reward differs from the trained
    R_e counted the same way."""
    import jax
    import jax.numpy as jnp

    from rtmr.core.vector import in_chunks
    from rtmr.envs.episode import outcome_reward
    from rtmr.eval.evaluate import discounted_returns, horizon, make_rollout

    n_control = env.n_control
    trained = params.env

    def trace(keys, states, observations, actions, tr):
        before, after = states.env_state, tr.state.env_state
        return {"t": states.t, "request": actions >= n_control, "success": after.success,
                "collision": after.collision, "progress": after.episode_progress - before.episode_progress,
                "progress_before": before.episode_progress, "reward": tr.reward}

    rollout = make_rollout(env, act, horizon(params), trace)

    def count(steps, refund, success_reward, weight):
        """[T, E] the real-time reward under the variant: ``trained`` with those settings."""
        variant = trained.replace(collision_refund=jnp.float32(refund), success_reward=jnp.float32(success_reward))
        scale = weight / float(trained.progress_weight)  # the progress term is linear in its weight
        reward, _ = outcome_reward(jnp.asarray(steps["success"]), jnp.asarray(steps["collision"]),
                                   jnp.asarray(steps["progress"]) * scale, jnp.asarray(steps["progress_before"]) * scale,
                                   variant)
        return np.asarray(reward, np.float64) - float(params.plan_cost) * steps["request"]

    def chunk(start: int, keep: int) -> dict[str, np.ndarray]:
        steps = jax.device_get(rollout(params, jnp.arange(start, start + batch, dtype=jnp.int32)))["steps"]
        steps = {k: np.asarray(v)[:, :keep] for k, v in steps.items()}  # [T, keep]
        today = count(steps, float(trained.collision_refund), float(trained.success_reward),
                      float(trained.progress_weight))
        if not np.allclose(np.where(steps["active"], today, 0.0), np.where(steps["active"], steps["reward"], 0.0),
                           atol=1e-5):
            raise SystemExit("the trained R_e counted from the records differs from the reward the environment paid")
        return {str(v): discounted_returns(steps, count(steps, *v), gamma) for v in VARIANTS}

    joined = in_chunks(episodes, min(batch, episodes), chunk)
    return {v: joined[str(v)] for v in VARIANTS}


def reasking(learned, env, refuges: bool):
    """H: ``learned`` with the Freeze stand-in's re-ask added, anywhere or (``refuges``) only out of
    every robot's way (``rtmr.envs.warehouse.layout.out_of_the_way``, a Warehouse world's)."""
    from rtmr.agents.standins import with_reasks
    from rtmr.results.scripts import load_script

    if not refuges:
        return with_reasks(learned, env)
    return with_reasks(learned, env, only_at=load_script(HERE / "refuges.py", "worlds_refuges").refuges_of(env))


def probe_rewards(run: Path, episodes: int, refuges: bool = False) -> dict:
    """ΔJ = J(H) − J(L) under every variant of ``VARIANTS``, paired by episode."""
    from rtmr.eval.stats import mean_ci

    folder, config, env, params, learned, gamma = trained_freeze(run)
    per = {name: recorded_returns(env, params, act, episodes, gamma)
           for name, act in (("L", learned), ("H", reasking(learned, env, refuges)))}
    out = {"run": str(folder), "options": dict(config.env.options), "variants": [],
           "r_e": {k: float(getattr(params.env, k)) for k in ("collision_refund", "success_reward", "progress_weight")}}
    for v in VARIANTS:
        d = mean_ci(per["H"][v] - per["L"][v])
        out["variants"].append({"collision_refund": v[0], "success_reward": v[1], "progress_weight": v[2],
                                "J_L": float(per["L"][v].mean()), "J_H": float(per["H"][v].mean()),
                                "mean": d.mean, "half_width": d.half_width})
    return out


def rewards_page(results: list[dict], episodes: int, flags: str, rule: str, probe_page: str) -> str:
    common, labels = world_labels(results)
    lines = header(
        "Which R_e would make asking again pay?", results, episodes, flags, rule,
        f"ΔJ = J(H) − J(L) paired by episode over the same {episodes} evaluation episodes as"
        f" [{probe_page}]({probe_page}),"
        " each counted under the variant's R_e (γ = 0.99), 95 % Student-t interval. The trained R_e is"
        f" `{trained_r_e(results)}`; every world has `{common}`.")
    lines += [
        "| collision_refund | success_reward | progress_weight | " + " | ".join(labels) + " |",
        "|---:|---:|---:|" + "---:|" * len(results),
    ]
    for i, v in enumerate(VARIANTS):
        cells = [f"{v[0]:g}", f"{v[1]:g}", f"{v[2]:g}"]
        for r in results:
            x = r["variants"][i]
            cells.append(f"{x['mean']:+.3f} ± {x['half_width']:.3f}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def probe(run: Path, episodes: int, refuges: bool = False) -> dict:
    from rtmr.eval.evaluate import evaluate
    from rtmr.eval.stats import mean_ci

    folder, config, env, params, learned, gamma = trained_freeze(run)
    out = {"run": str(folder), "options": dict(config.env.options), "gamma": gamma}
    per, summaries = {}, {}
    for name, act in (("L", learned), ("H", reasking(learned, env, refuges))):
        result = evaluate(env, params, act, episodes=episodes, discount=gamma)
        summaries[name], out[name] = result["summary"], rates(result)
        per[name] = np.asarray(result["episodes"]["discounted_return"])
    saved = folder / f"evaluation_delay20_episodes{episodes}.json"
    if saved.is_file():  # L must be the run's own evaluation, or the probe measures something else
        mine = json.loads(saved.read_text())["mean"]
        for key in ("success_rate", "collision_rate", "timeout_rate", "plans_per_episode"):
            if abs(mine[key] - summaries["L"][key]) > 1e-9:
                raise SystemExit(f"{folder}: L's {key} differs from the run's saved evaluation ({saved.name})")
        out["L_is_the_saved_evaluation"] = True
    diff = mean_ci(per["H"] - per["L"])
    out["J_diff"] = {"mean": diff.mean, "half_width": diff.half_width}
    verdict = _confirm().parts({"freeze": {k: out["H"][k] for k in ("success", "collision", "timeout")}})
    out["H_parts"] = {k: bool(v[0]) for k, v in verdict.items()}
    return out


def page(results: list[dict], episodes: int, flags: str, rule: str, refuges: bool = False) -> str:
    common, labels = world_labels(results)
    lines = header(
        "Would a learned Freeze that asked again pass?", results, episodes, flags, rule,
        f"Each world's paper-scale Freeze, seed 0, Table 3's evaluation ({episodes} episodes, deterministic, δ = 20):"
        " L as trained, H with the Freeze stand-in's re-ask added"
        + (" only where the agent is out of every robot's way (`layout.out_of_the_way`)" if refuges else "")
        + ". J: the mean discounted return from the start (the run's γ); ΔJ = J(H) − J(L) paired by episode,"
        " 95 % Student-t interval (episode noise, one training seed).")
    lines += [
        f"| world (`{common}`) | L: success / collisions (while waiting) / time-outs | L plans | L J |"
        " H: success / collisions (while waiting) / time-outs | H plans | H J | ΔJ | H passes part 1 |"
        " H passes part 4 |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---|---|",
    ]
    for r, label in zip(results, labels):
        cells = [label]
        for name in ("L", "H"):
            m = r[name]
            outcomes = (f"{m['success']:.1f} / {m['collision']:.1f} ({m['collision_waiting']:.1f}) /"
                        f" {m['timeout']:.1f} %")
            cells += [outcomes, f"{m['plans']:.2f}", f"{m['J']:.3f}"]
        d = r["J_diff"]
        cells.append(f"{d['mean']:+.3f} ± {d['half_width']:.3f}")
        part1 = next(v for k, v in r["H_parts"].items() if k.startswith("1"))
        part4 = next(v for k, v in r["H_parts"].items() if k.startswith("4"))
        cells += ["yes" if part1 else "no", "yes" if part4 else "no"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", nargs="+", help="confirm.py output folders (each with <env>/freeze/seed0)")
    ap.add_argument("--episodes", type=int, default=2048)
    ap.add_argument("--out", default=None, help="the page (default: reask.md, or reask_rewards.md with --rewards)")
    ap.add_argument("--rewards", action="store_true", help="count the episodes under every R_e variant instead")
    ap.add_argument("--refuges", action="store_true", help="add the re-ask only out of every robot's way")
    ap.add_argument("--rule", default=None, help="the README.md section whose rule reads the page (default: the"
                    " section of the aisle worlds' probe, or of their R_e screen with --rewards)")
    args = ap.parse_args(argv)
    out = Path(args.out or HERE / ("reask_rewards.md" if args.rewards else "reask.md"))
    rule = args.rule or (REWARDS_RULE if args.rewards else RULE)
    flags = (" --rewards" if args.rewards else "") + (" --refuges" if args.refuges else "")
    flags += f" --out {args.out}" if args.out else ""
    flags += f' --rule "{args.rule}"' if args.rule else ""
    results = []
    for run in args.runs:
        r = (probe_rewards if args.rewards else probe)(Path(run), args.episodes, args.refuges)
        r["source"] = run
        print(json.dumps(r), flush=True)
        results.append(r)
    if args.rewards:  # the L/H page of the same runs: the rewards page's name less "_rewards"
        text = rewards_page(results, args.episodes, flags, rule, out.name.replace("_rewards", ""))
    else:
        text = page(results, args.episodes, flags, rule, args.refuges)
    out.write_text(text)
    out.with_suffix(".json").write_text(json.dumps(results, indent=1) + "\n")
    print(out.read_text())


if __name__ == "__main__":
    main()
