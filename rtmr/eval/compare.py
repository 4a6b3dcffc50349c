"""Paired comparisons of evaluated runs: ``rtmr compare``.

Two reproductions of the same methods and seeds (``rtmr reproduce --out A`` and ``--out B``, e.g.
two values of an environment setting), or the methods of one reproduction against one of them,
compared seed by seed (training seed k against training seed k) on the same evaluation episodes
(the protocol draws every run's episodes from one fixed key, ``rtmr.eval.evaluate.EVAL_SEED``).
For every metric: both means, the mean of the per-seed differences with its 95 % Student-t
half-width, and whether the interval leaves out 0 (the difference is beyond the noise of those
seeds) or not.

With ``by="episode"`` the pairs are (seed, evaluation episode) instead: the per-episode outcomes of
the evaluation files, episode i of seed k against episode i of seed k. Its interval is over
episodes, so it says how surely these trained policies differ on the evaluation's episode
distribution, not how surely the methods differ over training seeds; it is the one interval a
single seed per method has (the paper-scale runs).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Literal

import tyro

from rtmr.core.validation import ConfigError
from rtmr.eval.stats import mean_ci

#: (summary key, column title, scale): what is compared, in the tables' units.
METRICS = (
    ("success_rate", "success %", 100.0),
    ("collision_rate", "collision %", 100.0),
    ("timeout_rate", "time-out %", 100.0),
    ("plans_per_episode", "plans / episode", 1.0),
)


@dataclass(frozen=True)
class Paired:
    """One metric of one pair: ``base`` and ``other`` over the seeds both have, and other − base."""

    metric: str
    seeds: tuple[int, ...]
    base: float
    other: float
    difference: float
    half_width: float  # nan with one seed (by seed)
    pairs: int = 0  # how many values the interval is over: seeds, or (seed, episode) pairs

    @property
    def beyond_noise(self) -> bool | None:
        """Whether the 95 % interval of the difference leaves out 0 (None: one seed, no interval)."""
        if math.isnan(self.half_width):
            return None
        return abs(self.difference) > self.half_width


def per_seed(source: Path, env: str, method: str, delay: str, episodes: int, deterministic: bool) -> dict[int, dict]:
    """{seed: summary} of one source evaluated at (δ, episodes, mode): a reproduction's folder
    (``source/env/method/seed*``) or a per-run table that ``rtmr reproduce`` wrote (``runs.csv``,
    as published under ``docs/results/``)."""
    from rtmr.eval.runs import evaluated_seeds
    from rtmr.eval.tables import read_runs_csv

    if source.is_file():
        return read_runs_csv(source, env, method, delay, episodes, deterministic)
    out = {}
    for run in sorted((source / env / method).glob("seed*")):
        out.update(evaluated_seeds(run, delay, episodes, deterministic))
    return out


def per_episode(source: Path, env: str, method: str, delay: str, episodes: int,
                deterministic: bool) -> dict[int, dict]:
    """{seed: {summary key: [value per evaluation episode]}} of one reproduction's folder at (δ,
    episodes, mode), for the metrics compared (``METRICS``); per-run tables hold no episodes.

    Raises:
        ConfigError: ``source`` is a table, or an evaluation file has no per-episode outcomes.
    """
    from rtmr.core.vector import summary_name
    from rtmr.eval.runs import evaluated_episodes, evaluation_path

    if source.is_file():
        raise ConfigError(f"source={str(source)!r} is not allowed with by='episode': a runs.csv holds no "
                          "per-episode outcomes; give the reproduction's folder")
    wanted = {key for key, _, _ in METRICS}
    out = {}
    for run in sorted((source / env / method).glob("seed*")):
        for seed, per_metric in evaluated_episodes(run, delay, episodes, deterministic).items():
            logs = {summary_name(k): v for k, v in per_metric.items() if summary_name(k) in wanted}
            if set(logs) != wanted:
                raise ConfigError(f"by='episode' is not allowed for {evaluation_path(run, delay, episodes, deterministic)}: "
                                  f"it holds no per-episode outcomes of {sorted(wanted - set(logs))}")
            out[seed] = logs
    return out


def parse_query(env: str, delay: str, methods: str, verb: str) -> tuple[str, list[str]]:
    """The one environment and the methods that a comparison or a table is over, ``delay`` checked.

    Raises:
        ConfigError: more than one environment, an unknown one, a bad δ or an unknown method.
    """
    from rtmr.eval.reproduce import parse_envs, parse_methods
    from rtmr.eval.runs import parse_delay

    env_names = parse_envs(env)
    if len(env_names) != 1:
        raise ConfigError(f"env={env!r} is not allowed: {verb} one environment at a time (warehouse or evade)")
    parse_delay(delay)
    return env_names[0], parse_methods(methods)


def check_sources(sources: list[Path], env: str, flag: str) -> None:
    """Refuse a source that is neither a per-run table nor a folder with ``env``'s runs."""
    for source in sources:
        if not (source.is_file() or (source / env).is_dir()):
            raise ConfigError(f"{flag}={str(source)!r} is not allowed: it is neither a runs.csv nor a folder with "
                              f"{env}/ runs")


def _same(a: float | list[float], b: float | list[float]) -> bool:
    a, b = (a, b) if isinstance(a, list) else ([a], [b])
    return len(a) == len(b) and all(math.isclose(x, y, rel_tol=1e-5, abs_tol=1e-6) for x, y in zip(a, b))


def merged(sources: list[Path], env: str, method: str, delay: str, episodes: int, deterministic: bool,
           by: str = "seed") -> dict[int, dict]:
    """The seeds of several sources together (their summaries, or with ``by="episode"`` their
    per-episode outcomes); a seed that two sources give different numbers for is refused (which of
    them is meant cannot be told)."""
    read = per_episode if by == "episode" else per_seed
    out: dict[int, dict] = {}
    origin: dict[int, Path] = {}
    for source in sources:
        for seed, summary in read(source, env, method, delay, episodes, deterministic).items():
            if seed in out and any(not _same(out[seed][k], summary[k])
                                   for k, _, _ in METRICS if k in summary and k in out[seed]):
                raise ConfigError(f"include={str(source)!r} is not allowed: its {env} {method} seed {seed} differs "
                                  f"from the one in {origin[seed]}")
            out.setdefault(seed, summary)
            origin.setdefault(seed, source)
    return out


def pair(base: dict[int, dict], other: dict[int, dict], metric: str, scale: float = 1.0) -> Paired | None:
    """``metric`` of the seeds in both ``base`` and ``other`` (None if they share none). Values
    that are lists (per-episode outcomes) are paired element by element within each seed."""
    seeds = sorted(set(base) & set(other))
    if not seeds:
        return None
    a, b = [], []
    for s in seeds:
        x, y = base[s][metric], other[s][metric]
        if isinstance(x, list):
            if len(x) != len(y):
                raise ConfigError(f"seed {s} is not allowed: its evaluations hold {len(x)} and {len(y)} episodes")
            a += x
            b += y
        else:
            a.append(x)
            b.append(y)
    a = [v * scale for v in a]
    b = [v * scale for v in b]
    diff = mean_ci([y - x for x, y in zip(a, b)])
    return Paired(metric, tuple(seeds), sum(a) / len(a), sum(b) / len(b), diff.mean, diff.half_width, len(a))


def decimals(scale: float) -> int:
    """Decimals a compared value is written with: one for rates in points (scale 100), else two."""
    return 1 if scale == 100.0 else 2


def _cell(p: Paired, scale: float) -> str:
    digits = decimals(scale)
    change = f"{round(p.difference, digits) + 0.0:+.{digits}f}"  # + 0.0: no "-0.0"
    if p.beyond_noise is None:
        return f"{p.base:.{digits}f} → {p.other:.{digits}f} ({change}, one seed; --by episode gives an interval)"
    mark = "**" if p.beyond_noise else ""
    return f"{p.base:.{digits}f} → {p.other:.{digits}f} ({mark}{change} ± {p.half_width:.{digits}f}{mark})"


def compare(
    base: Annotated[str, tyro.conf.Positional, tyro.conf.arg(metavar="BASE")],
    other: Annotated[str | None, tyro.conf.Positional, tyro.conf.arg(metavar="[OTHER]")] = None,
    against: str | None = None,
    env: str = "warehouse",
    methods: str = "all",
    delay: str = "20",
    episodes: int = 2048,
    stochastic: bool = False,
    include: tuple[str, ...] = (),
    by: Literal["seed", "episode"] = "seed",
    out: str | None = None,
    echo: bool = True,
) -> list[tuple[str, list[Paired]]]:
    """Compare evaluated runs seed by seed: two reproductions (BASE OTHER), or each method of one
    reproduction against one of its methods (BASE --against METHOD).

    Args:
        base: a reproduction's output folder (``rtmr reproduce --out``), or the per-run table it
            wrote (``OUT/<env>/runs.csv``, as published under ``docs/results/``).
        other: a second reproduction (folder or table) of the same methods and seeds; each cell is
            BASE → OTHER.
        against: instead of OTHER, a method of BASE; each cell is METHOD → the row's method.
        env: warehouse or evade.
        methods: "all" (the paper's seven) or a comma-separated list; methods without paired
            evaluations are left out.
        delay: the evaluations' δ (as they were run by ``rtmr reproduce``/``rtmr evaluate``).
        episodes: the evaluations' episodes per seed.
        stochastic: compare the sampled-policy evaluations instead of the deterministic ones.
        include: further folders or tables whose seeds join BASE's (e.g. the published seeds 0-2
            of a method beside a new folder's seeds 3-4); a seed given different numbers by two
            of them is refused.
        by: "seed" pairs training seeds (the interval is over seeds); "episode" pairs each seed's
            evaluation episodes (the interval is over episodes: how surely these trained policies
            differ, not the methods; for one seed per method). "episode" needs folders, not tables.
        out: also write the table (Markdown) here.
        echo: print the table (False: only return the numbers).

    Returns:
        [(method, [Paired per metric])] for the methods that have paired seeds.
    """
    from rtmr.eval.reproduce import parse_methods

    if (other is None) == (against is None):
        raise ConfigError("other and against are not allowed together or both missing: give a second "
                          "reproduction (BASE OTHER) or a method to compare against (BASE --against METHOD)")
    env_name, names = parse_query(env, delay, methods, "compare")
    root = Path(base)
    second = Path(other) if other is not None else root
    firsts = [root, *map(Path, include)]
    seconds = [second] if other is not None else firsts
    check_sources([*firsts, second], env_name, "base/other/include")
    if by not in ("seed", "episode"):
        raise ConfigError(f"by={by!r} is not allowed: it must be 'seed' or 'episode'")
    if against is not None:
        parse_methods(against)
        reference = merged(firsts, env_name, against, delay, episodes, not stochastic, by)
        if not reference:
            raise ConfigError(f"against={against!r} is not allowed: {', '.join(map(str, firsts))} hold no {against} "
                              f"evaluation at δ = {delay} over {episodes} episodes")
    rows = []
    for method in names:
        if against is not None and method == against:
            continue
        a = reference if against is not None else merged(firsts, env_name, method, delay, episodes, not stochastic, by)
        b = merged(seconds, env_name, method, delay, episodes, not stochastic, by)
        pairs = [pair(a, b, key, scale) for key, _, scale in METRICS]
        if pairs[0] is not None:
            rows.append((method, pairs))
    if not rows:
        raise ConfigError(f"no paired evaluations at δ = {delay} over {episodes} episodes "
                          f"({'sampled' if stochastic else 'deterministic'}) under {root} and {second}")
    text = markdown(rows, " + ".join(map(str, firsts)), other, against, env, delay, episodes, stochastic, by)
    if echo:
        print(text, end="")
    if out is not None:
        from rtmr.io import atomic_write

        atomic_write(Path(out), text.encode())
    return rows




def markdown(rows: list[tuple[str, list[Paired]]], base: str, other: str | None, against: str | None, env: str,
             delay: str, episodes: int, stochastic: bool, by: str = "seed") -> str:
    """The comparison as a Markdown table with a line saying how to read it."""
    from rtmr.train.methods import method_label

    what = f"`{base}` → `{other}`" if other is not None else f"{method_label(against)} → each method, in `{base}`"
    if by == "episode":
        how = ("Paired by evaluation episode (episode i of seed k against episode i of seed k), "
               f"{env}, δ = {delay}, {episodes} episodes per seed")
        reading = ("(the mean per-episode difference ± its 95 % Student-t half-width over the episodes); **bold**: "
                   "the interval leaves out 0, so these trained policies differ beyond the noise of the "
                   "episodes. The interval says nothing of the noise between training seeds.")
    else:
        how = f"Paired by seed, {env}, δ = {delay}, {episodes} episodes per seed"
        reading = ("(the mean per-seed difference ± its 95 % Student-t half-width); **bold**: the interval leaves "
                   "out 0, so the difference is beyond the noise of these seeds.")
    head = (f"{how}, {'sampled' if stochastic else 'deterministic'} policy: {what}. Each cell: both means, then "
            f"{reading}\n\n")
    lines = ["| method | seeds | " + " | ".join(title for _, title, _ in METRICS) + " |",
             "|---|---|" + "---|" * len(METRICS)]
    for method, pairs in rows:
        seeds = ",".join(str(s) for s in pairs[0].seeds)
        cells = [_cell(p, scale) for p, (_, _, scale) in zip(pairs, METRICS)]
        lines.append(f"| {method_label(method)} | {seeds} | " + " | ".join(cells) + " |")
    return head + "\n".join(lines) + "\n"
