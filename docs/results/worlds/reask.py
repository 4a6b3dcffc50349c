"""Would a learned Freeze that asked again pass? (#31; the rule in README.md, "Would a learned
Freeze that asked again pass?", written before this ran.)

    python docs/results/worlds/reask.py RUN [RUN ...] [--episodes 2048] [--out docs/results/worlds/reask.md]

Each RUN is a ``confirm.py`` output folder holding a trained Freeze (``<env>/freeze/seed0``). Its
policy is evaluated by Table 3's protocol (deterministic, δ = 20, the same episodes) as trained
(L) and with the Freeze stand-in's re-ask added (H, ``rtmr.agents.standins.with_reasks``). For
each: success / collisions / time-outs, plans, and the discounted return J = Σ γ^t r_t with the
run's own γ; J(H) − J(L) paired by episode with its 95 % Student-t interval; and parts 1 and 4 of
the training criterion for H (``confirm.parts``). Writes a markdown page and prints it.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def _confirm():
    spec = importlib.util.spec_from_file_location("worlds_confirm", HERE / "confirm.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def seed_folder(run: Path) -> Path:
    """The Freeze seed-0 folder inside a ``confirm.py`` output folder (or the folder itself)."""
    if (run / "config.json").is_file():
        return run
    found = sorted(run.glob("*/freeze/seed0"))
    if not found:
        raise SystemExit(f"{run} holds no trained Freeze (no */freeze/seed0 folder in it)")
    return found[0]


def rates(summary: dict) -> dict[str, float]:
    return {"success": 100 * summary["success_rate"], "collision": 100 * summary["collision_rate"],
            "timeout": 100 * summary["timeout_rate"], "plans": summary["plans_per_episode"],
            "J": summary["mean_discounted_return"]}


def probe(run: Path, episodes: int) -> dict:
    from rtmr.agents.standins import with_reasks
    from rtmr.eval.evaluate import evaluate
    from rtmr.eval.stats import mean_ci
    from rtmr.train.policy import load_config, load_policy, make_act, make_env

    folder = seed_folder(run)
    config = load_config(folder)
    if str(config.method) != "freeze":
        raise SystemExit(f"{folder} trained {config.method}, not Freeze")
    env, params = make_env(config, 20)
    loaded = load_policy(folder)
    learned = make_act(loaded, env)
    gamma = float(config.ppo.discounting)
    out = {"run": str(folder), "options": dict(config.env.options), "gamma": gamma}
    per = {}
    for name, act in (("L", learned), ("H", with_reasks(learned, env))):
        result = evaluate(env, params, act, episodes=episodes, discount=gamma)
        out[name] = rates(result["summary"])
        per[name] = np.asarray(result["episodes"]["discounted_return"])
    saved = folder / f"evaluation_delay20_episodes{episodes}.json"
    if saved.is_file():  # L must be the run's own evaluation, or the probe measures something else
        mine = json.loads(saved.read_text())["mean"]
        for key in ("success_rate", "collision_rate", "timeout_rate", "plans_per_episode"):
            if abs(mine[key] - out["L"][{"success_rate": "success", "collision_rate": "collision",
                                          "timeout_rate": "timeout", "plans_per_episode": "plans"}[key]]
                   / (100 if key != "plans_per_episode" else 1)) > 1e-9:
                raise SystemExit(f"{folder}: L's {key} differs from the run's saved evaluation ({saved.name})")
        out["L_is_the_saved_evaluation"] = True
    diff = mean_ci(per["H"] - per["L"])
    out["J_diff"] = {"mean": diff.mean, "half_width": diff.half_width}
    verdict = _confirm().parts({"freeze": {k: out["H"][k] for k in ("success", "collision", "timeout")}})
    out["H_parts"] = {k: bool(v[0]) for k, v in verdict.items()}
    return out


def page(results: list[dict], episodes: int) -> str:
    from rtmr.provenance import machine, today

    lines = [
        "# Would a learned Freeze that asked again pass?",
        "",
        f"Made by `python docs/results/worlds/reask.py {' '.join(r['source'] for r in results)} --episodes {episodes}`"
        f" ({machine()}, {today()}); the rule that reads it: [README.md](README.md), \"Would a learned Freeze"
        " that asked again pass?\", written before it ran. Each world's paper-scale Freeze, seed 0, Table 3's"
        f" evaluation ({episodes} episodes, deterministic, δ = 20): L as trained, H with the Freeze stand-in's"
        " re-ask added. J: the mean discounted return from the start (the run's γ); ΔJ = J(H) − J(L) paired by"
        " episode, 95 % Student-t interval (episode noise, one training seed).",
        "",
        "| world (`aisle_width=12 robot_routes=floor`) | L: success / collisions / time-outs | L plans | L J |"
        " H: success / collisions / time-outs | H plans | H J | ΔJ | H passes part 1 | H passes part 4 |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---|---|",
    ]
    for r in results:
        options = " ".join(f"{k}={v}" for k, v in sorted(r["options"].items())
                           if k not in ("aisle_width", "robot_routes"))
        cells = [f"`{options}`"]
        for name in ("L", "H"):
            m = r[name]
            cells += [f"{m['success']:.1f} / {m['collision']:.1f} / {m['timeout']:.1f} %", f"{m['plans']:.2f}",
                      f"{m['J']:.3f}"]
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
    ap.add_argument("--out", default=str(HERE / "reask.md"))
    args = ap.parse_args(argv)
    results = []
    for run in args.runs:
        r = probe(Path(run), args.episodes)
        r["source"] = run
        print(json.dumps(r), flush=True)
        results.append(r)
    text = page(results, args.episodes)
    Path(args.out).write_text(text)
    Path(args.out).with_suffix(".json").write_text(json.dumps(results, indent=1) + "\n")
    print(text)


if __name__ == "__main__":
    main()
