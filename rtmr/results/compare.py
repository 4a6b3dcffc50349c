"""Paired comparisons of evaluated runs: ``rtmr compare``.

Two selections of results rows of the same methods and seeds, compared seed by seed (training seed
k against training seed k) on the same evaluation episodes (the protocol draws every run's episodes
from one fixed key, ``rtmr.eval.evaluate.EVAL_SEED``):

* ``--vs FIELD=VALUE``: the rows the filters pick against the same rows with some filters changed
  (``--vs env=Warehouse-v1``, ``--vs options='{"plan_cost": 0.05}'``);
* ``--other SOURCE``: the same selection in other sources (a second reproduction folder);
* ``--against METHOD``: every method against one of them, within the one configuration.

For every metric: both means, the mean of the per-seed differences with its 95 % Student-t
half-width, and whether the interval leaves out 0 (the difference is beyond the noise of those
seeds). A pair whose two rows were measured on different machines is named in its own column: the
machine is then confounded with the change.

With ``by="episode"`` the pairs are (seed, evaluation episode) instead: the per-episode outcomes of
the evaluation files in folder sources, episode i of seed k against episode i of seed k. Its
interval is over episodes, so it says how surely these trained policies differ on the evaluation's
episode distribution, not how surely the methods differ over training seeds; it is the one interval
a single seed per method has (the paper-scale runs).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal

import tyro

from rtmr.core.validation import ConfigError
from rtmr.results.report import COMPARED, Paired, by_seed, comparison, crossed_machines, pair
from rtmr.results.select import ONE, Selection, load, one

if TYPE_CHECKING:
    import pandas as pd

#: The filters ``--vs`` may change.
VS_FIELDS = ("env", "options", "preset", "training", "delay", "episodes", "stochastic", "machine")


def parse_vs(items: tuple[str, ...]) -> dict[str, str]:
    """``("env=Warehouse-v1", ...)`` -> {filter: value}; ConfigError for an unknown filter."""
    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or name.strip() not in VS_FIELDS:
            raise ConfigError(f"vs={item!r} is not allowed: vs takes FIELD=VALUE with FIELD one of {', '.join(VS_FIELDS)}")
        out[name.strip()] = value.strip()
    return out


def _identity_of(path: Path, body: dict) -> dict[str, str]:
    """``rtmr.results.table.identity`` of the run an evaluation file belongs to: from its run's
    ``config.json`` where the folder has one, else from the file itself (a published evaluation
    without its run; one written before files named their options is taken as of its registered
    environment's own settings, ``{}``)."""
    from rtmr.results.table import identity, options_text
    from rtmr.train.policy import load_config

    if (path.parent / "config.json").is_file():
        return identity(load_config(path.parent))
    return {"env": body["env"], "options": options_text(body.get("options", {})), "preset": body.get("preset", ""),
            "training": options_text(body.get("training", {})), "method": body["method"]}


def outcomes_only(path: Path) -> bool:
    """Whether ``path`` is a folder of evaluation files without their runs (no ``config.json``):
    published per-episode outcomes such as ``docs/results/medium/v2/episodes``, whose rows are in a
    results table."""
    return path.is_dir() and not any(path.glob("**/config.json")) and any(path.glob("**/evaluation_*.json"))


def row_sources(paths: list[Path], by: str, flag: str) -> list[Path]:
    """The sources to read results rows from. With ``by="episode"`` a folder of evaluation files
    alone (``outcomes_only``) gives per-episode outcomes, not rows, so it is left out here; the rows
    must come from a table beside it.

    Raises:
        ConfigError: every source is such a folder, or one is given for ``by="seed"``.
    """
    bare = [p for p in paths if outcomes_only(p)]
    if bare and by != "episode":
        raise ConfigError(f"{flag}={str(bare[0])!r} is not allowed with by={by!r}: it holds evaluation files "
                          "without their runs' config.json, which give per-episode outcomes only; use --by episode "
                          "with the runs.csv that holds their rows beside it")
    rest = [p for p in paths if p not in bare]
    if not rest:
        raise ConfigError(f"{flag}={', '.join(map(str, paths))!r} is not allowed: evaluation files without their "
                          "runs' config.json give per-episode outcomes only; name the runs.csv that holds their rows "
                          "beside them")
    return rest


def episode_outcomes(sources: list[Path], rows: pd.DataFrame) -> dict[str, dict[int, dict]]:
    """{method: {seed: {compared metric: [value per evaluation episode]}}} of the runs behind
    ``rows`` (one configuration), read from the evaluation files in the folder sources.

    Raises:
        ConfigError: no source is a folder, or a run's evaluation kept no per-episode outcomes.
    """
    from rtmr.core.delays import canonical as canonical_delay
    from rtmr.core.vector import summary_name

    folders = [s for s in sources if s.is_dir()]
    if not folders:
        raise ConfigError(f"by='episode' is not allowed with {str(sources[0])!r}: a runs.csv holds no per-episode "
                          "outcomes; give the folders of the trained runs (or of their evaluation files)")
    config = rows.iloc[0]
    wanted = {key for key, _, _ in COMPARED}
    # the selection's (method, seed) with its row's machine (one row each: ``select.earliest``); a
    # file of the same seed from another machine is another run
    selected = {(str(m), int(k)): str(h) for m, k, h in zip(rows["method"], rows["seed"], rows["machine"])}
    out: dict[str, dict[int, dict]] = {}
    for source in folders:
        for path in sorted(source.glob("**/evaluation_*.json")):
            body = json.loads(path.read_text())
            run = {**_identity_of(path, body), "delay": canonical_delay(body["delay"]),
                   "episodes": int(body["episodes"]), "deterministic": bool(body["deterministic"])}
            method = run["method"]
            if any(run[k] != config[k] for k in ONE):
                continue
            for entry in body["seeds"]:
                key = (method, int(entry["seed"]))
                # a file that names no machine (written before files did) is taken as its row's
                if key not in selected or (body.get("machine") or selected[key]) != selected[key]:
                    continue
                logs = {summary_name(k): v for k, v in entry.get("episodes", {}).items() if summary_name(k) in wanted}
                if set(logs) != wanted:
                    raise ConfigError(f"by='episode' is not allowed for {path}: it holds no per-episode outcomes "
                                      f"of {sorted(wanted - set(logs))}")
                out.setdefault(method, {})[int(entry["seed"])] = {**logs, "machine": body.get("machine")}
    return out


def compare(
    sources: Annotated[tuple[str, ...], tyro.conf.Positional, tyro.conf.arg(metavar="SOURCE [SOURCE ...]")],
    vs: tuple[str, ...] = (),
    other: tuple[str, ...] = (),
    against: str | None = None,
    env: str | None = None,
    options: str | None = None,
    preset: str | None = None,
    training: str | None = None,
    methods: str = "any",
    seeds: tuple[str, ...] = (),
    delay: str | None = "20",
    episodes: int | None = None,
    stochastic: bool = False,
    machine: str | None = None,
    by: Literal["seed", "episode"] = "seed",
    out: str | None = None,
    echo: bool = True,
) -> list[tuple[str, list[Paired]]]:
    """Compare evaluated runs seed by seed: a selection against the same selection with filters
    changed (--vs), or in other sources (--other), or each method against one of them (--against).

    Args:
        sources: results tables (``docs/results/runs.csv``, a folder's ``runs.csv``) or folders of
            trained runs (``rtmr reproduce --out``, ``rtmr train --out``); their rows together.
        vs: the other side is the base's configuration (its environment, options, preset, training
            and evaluation) with these changed, FIELD=VALUE (env, options, preset, training, delay,
            episodes, stochastic, machine); methods and seeds as the base's filters.
        other: the other side is the same selection in these sources.
        against: each method of the selection against this one; each cell is METHOD → the row's.
        env: a registered environment with its version (Warehouse-v2) or a family (warehouse: the
            newest); default: whichever one the sources hold.
        options: the settings beyond the version, as a JSON object ('{}': none).
        preset: smoke, quick, medium or paper.
        training: the training settings beyond the preset, as a JSON object ('{}': none; a run of
            ``rtmr train --learning-rate 1e-3`` has '{"ppo.learning_rate": 0.001}').
        methods: "any" (every method there), "all" (the paper's seven) or a comma-separated list.
        seeds: every method's seeds (e.g. 0-4 or 0,2; default all), then any method's own as
            METHOD=SEEDS (``--seeds 0-2 freeze=0``).
        delay: the evaluations' δ.
        episodes: the evaluations' episodes per seed.
        stochastic: compare the sampled-policy evaluations instead of the deterministic ones.
        machine: only rows measured on this machine (as the table names it).
        by: "seed" pairs training seeds (the interval is over seeds); "episode" pairs each seed's
            evaluation episodes (over episodes: how surely these trained policies differ, not the
            methods; for one seed per method). "episode" needs folders, not tables.
        out: also write the table (Markdown) here.
        echo: print the table (False: only return the numbers).

    Returns:
        [(method, [Paired per metric])] for the methods that have paired seeds.
    """
    from rtmr.train.methods import method_order, parse_method

    if sum(map(bool, (vs, other, against))) != 1:
        raise ConfigError("vs, other and against are not allowed together or all missing: give exactly one of "
                          "--vs FIELD=VALUE, --other SOURCE or --against METHOD")
    if by not in ("seed", "episode"):
        raise ConfigError(f"by={by!r} is not allowed: it must be 'seed' or 'episode'")
    base_sel = Selection.parse(env, options, preset, methods, seeds, delay, episodes, stochastic, machine, training)
    changes = parse_vs(vs)
    paths = [Path(s) for s in sources]
    other_paths = [Path(s) for s in other] or paths
    df = load(row_sources(paths, by, "sources"))
    other_df = df if not other else load(row_sources(other_paths, by, "other"), "other")
    where = ", ".join(sources)
    base_rows = one(df, base_sel, where)
    other_sel = base_sel
    if changes:  # the base's own configuration, with the changed filters
        c = base_rows.iloc[0]
        args: dict[str, Any] = dict(env=c["env"], options=c["options"], preset=c["preset"],
                                    training=c["training"], methods=methods,
                                    seeds=seeds, delay=c["delay"], episodes=int(c["episodes"]),
                                    stochastic=not c["deterministic"], machine=machine)
        for name, value in changes.items():
            args[name] = ({"true": True, "false": False}.get(value.lower(), value) if name == "stochastic"
                          else int(value) if name == "episodes" else value)
        other_sel = Selection.parse(**args)
    if against is not None:
        against = str(parse_method(against))
        other_rows = base_rows
        if against not in set(base_rows["method"]):
            raise ConfigError(f"against={against!r} is not allowed: {where} hold no {against} rows for "
                              f"{base_sel.describe()}")
    else:
        other_rows = one(other_df, other_sel, ", ".join(other) or where)
    if by == "episode":
        a_side, b_side = episode_outcomes(paths, base_rows), episode_outcomes(other_paths, other_rows)
    else:
        a_side, b_side = by_seed(base_rows), by_seed(other_rows)
    result, table_rows = [], []
    for method in method_order(list(set(a_side) | set(b_side))):
        if against is not None and method == against:
            continue
        a = a_side.get(against if against is not None else method, {})
        b = b_side.get(method, {})
        pairs = [pair(a, b, key, scale) for key, _, scale in COMPARED]
        if pairs[0] is not None:
            result.append((method, pairs))
            table_rows.append((method, pairs, crossed_machines(a, b)))
    if not result:
        raise ConfigError(f"no paired evaluations for {base_sel.describe()} in {where}")
    text = comparison(table_rows, intro(base_rows, other_rows, changes, other, against, by, where))
    if echo:
        print(text, end="")
    if out is not None:
        from rtmr.io import atomic_write

        atomic_write(Path(out), text.encode())
    return result


def describe_config(rows: pd.DataFrame) -> str:
    """One configuration in words: ``Warehouse-v2 {}, preset medium, δ = 20, 2048 episodes per seed,
    deterministic``."""
    c = rows.iloc[0]
    training = "" if c["training"] == "{}" else f" with {c['training']}"
    return (f"{c['env']} {c['options']}, preset {c['preset']}{training}, δ = {c['delay']}, {c['episodes']} episodes per seed, "
            f"{'deterministic' if c['deterministic'] else 'sampled'} policy")


def intro(base: pd.DataFrame, other: pd.DataFrame, changes: dict[str, str], other_sources: tuple[str, ...],
          against: str | None, by: str, where: str) -> str:
    """The sentence above a comparison: what is paired with what, and how to read a cell."""
    from rtmr.train.methods import method_label

    if against is not None:
        what = f"{method_label(against)} → each method, {describe_config(base)}"
    elif changes:
        what = f"{describe_config(base)} → {describe_config(other)}"
    else:
        what = f"{describe_config(base)}: `{where}` → `{', '.join(other_sources)}`"
    if by == "episode":
        how = "Paired by evaluation episode (episode i of seed k against episode i of seed k)"
        reading = ("(the mean per-episode difference ± its 95 % Student-t half-width over the episodes); **bold**: "
                   "the interval leaves out 0, so these trained policies differ beyond the noise of the "
                   "episodes. The interval says nothing of the noise between training seeds.")
    else:
        how = "Paired by seed"
        reading = ("(the mean per-seed difference ± its 95 % Student-t half-width); **bold**: the interval leaves "
                   "out 0, so the difference is beyond the noise of these seeds.")
    return f"{how}: {what}. Rows from `{where}`. Each cell: both means, then {reading}"
