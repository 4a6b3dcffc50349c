"""Training throughput on an accelerator, for planning a reproduction; prints JSON.

Times whole training iterations through the trainer itself (``rtmr.train.loop.Trainer``: rollout
and update, seeds vmapped in one program) at Table 3's hyperparameters for 1, 4 and 16 seeds, with
the untrained policy (many plans) and with one plan per episode (``fixed-literal-100000``, closer
to a trained agent; the method is traced, so both share one compiled program). From the best total
rate it projects the wall time of the paper's 280 runs (2 environments x 7 methods x 20 seeds of
5x10^7 steps) on one such device and on N of them.

On a machine without a GPU (or with ``--tiny``) it runs the same code at a tiny size (the toy maze,
the smoke preset, 1 and 2 seeds) and prints the same keys, so a test covers it; ``--table3`` runs
Table 3 on the CPU (the README's seeds table on this machine). With more than one seed it sets
``rtmr.xla_flags.MULTI_SEED_FLAGS`` before JAX starts, as ``rtmr train`` does (vmapped seeds can
otherwise hang XLA:CPU).

    python bench/gpu.py                   # Warehouse, Table 3, seeds 1 4 16 (a GPU: under 8 minutes)
    python bench/gpu.py --tiny            # seconds, any machine
    python bench/gpu.py --table3 --seeds 1 2 4 --iterations 2   # this CPU at Table 3 (minutes)
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import platform
import sys
import time

PAPER_RUNS = 2 * 7 * 20
PAPER_STEPS = 50_000_000


def measure(env: str, preset_name: str, seeds: list[int], iterations: int) -> dict:
    import jax

    from rtmr.train.environment import resolve_env
    from rtmr.train.loop import Trainer
    from rtmr.train.methods import parse_method
    from rtmr.train.presets import preset

    base = preset(preset_name, env=env)
    base = dataclasses.replace(base, env=resolve_env(base.env))
    rows = []
    for n in seeds:
        trainer = Trainer(dataclasses.replace(base, num_seeds=n))
        delay = base.curriculum.stages[-1].delay
        print(f"{n} seed(s): compiling and running the first iteration", file=sys.stderr, flush=True)
        t0 = time.perf_counter()
        state = trainer.init()
        state, _ = trainer.iteration(state, delay)  # compiles
        jax.block_until_ready(state)
        compile_s = time.perf_counter() - t0
        row = {"seeds": n, "compile_and_first_iteration_s": compile_s}
        for label, method in (("untrained", None), ("one_plan_per_episode", "fixed-literal-100000")):
            if method is not None:
                trainer.method_code = parse_method(method).code()
            t0 = time.perf_counter()
            for _ in range(iterations):
                state, _ = trainer.iteration(state, delay)
            jax.block_until_ready(state)
            seconds = (time.perf_counter() - t0) / iterations
            total = n * base.steps_per_iteration / seconds
            row[f"steps_per_s_{label}"] = total
            row[f"steps_per_s_per_seed_{label}"] = total / n
        rows.append(row)
        # each row on stderr as it is measured (stdout stays one JSON object): a hang is then
        # located at the seed count after the last row printed
        print(json.dumps({k: round(v, 1) if isinstance(v, float) else v for k, v in row.items()}), file=sys.stderr,
              flush=True)
    return {"config": base, "rows": rows}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", default="warehouse")
    parser.add_argument("--seeds", type=int, nargs="+", default=None, help="vmapped seeds per program (1 4 16)")
    parser.add_argument("--iterations", type=int, default=None, help="timed iterations per setting")
    parser.add_argument("--tiny", action="store_true", help="the toy maze at the smoke preset (any machine)")
    parser.add_argument("--table3", action="store_true",
                        help="Table 3 size even without a GPU (this CPU's seeds table: --seeds 1 2 4)")
    parser.add_argument("--devices", type=int, nargs="+", default=[1, 8, 32], help="N for the projection")
    args = parser.parse_args()

    from rtmr.xla_flags import multi_seed_flags

    if max(args.seeds or [1, 2]) > 1:  # before JAX starts (it affects only the CPU backend)
        multi_seed_flags()
    import jax

    gpu = jax.devices()[0].platform == "gpu"
    tiny = args.tiny or not (gpu or args.table3)
    env = "toymaze" if tiny else args.env
    seeds = args.seeds or ([1, 2] if tiny else [1, 4, 16])
    iterations = args.iterations or (2 if tiny else 3)
    out = measure(env, "smoke" if tiny else "paper", seeds, iterations)
    config, rows = out["config"], out["rows"]
    best = max(rows, key=lambda r: r["steps_per_s_one_plan_per_episode"])
    hours = PAPER_RUNS * PAPER_STEPS / best["steps_per_s_one_plan_per_episode"] / 3600
    print(json.dumps({
        "device": jax.devices()[0].device_kind,
        "platform": jax.devices()[0].platform,
        "tiny": tiny,
        "machine": f"{platform.machine()}, {__import__('os').cpu_count()} cores",
        "env": config.env.name,
        "preset": config.preset,
        "steps_per_iteration": config.steps_per_iteration,
        "rows": rows,
        "best_seeds_per_program": best["seeds"],
        "paper_runs": PAPER_RUNS,
        "paper_steps_per_run": PAPER_STEPS,
        "projected_hours_paper_runs": {str(n): hours / n for n in args.devices},
        "note": "projection from the one-plan-per-episode rate of the best seed count; "
                + ("tiny size: not a prediction for the paper preset" if tiny else "Table 3 hyperparameters"),
    }, indent=2))


if __name__ == "__main__":
    main()
