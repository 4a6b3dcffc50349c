"""Where results come from and which of them a table or a comparison is over.

A *source* is a results table (``runs.csv``, e.g. ``docs/results/runs.csv``) or a folder holding
trained runs (a run folder of ``rtmr train``, a reproduction folder of ``rtmr reproduce``), whose
rows are read from the runs' own evaluation files (``folder_rows``). A ``Selection`` filters the
rows by configuration; a table or a comparison is over one configuration at a time, so a selection
that leaves several is refused with the list of what it left, each written as the flags that pick it.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rtmr.core.validation import ConfigError
from rtmr.results import table

if TYPE_CHECKING:
    import pandas as pd

#: What one table or comparison is over: every row shares these.
ONE = ("env", "options", "preset", "training", "delay", "episodes", "deterministic")


def _evaluations(run: Path) -> list[tuple[dict, Path]]:
    """The evaluation bodies of one run folder: every ``evaluation_*.json`` of ``rtmr evaluate`` /
    ``rtmr reproduce`` first, then ``final_eval.json`` (its mode, and the other mode it also ran)."""
    out = []
    for path in sorted(run.glob("evaluation_*.json")):
        body = json.loads(path.read_text())
        seeds = [{"seed": s["seed"], **s["summary"]} for s in body["seeds"]]
        out.append(({"delay": str(body["delay"]), "episodes": body["episodes"], "deterministic": body["deterministic"],
                     "machine": body.get("machine"), "date": body.get("date"), "seeds": seeds}, path))
    final = run / "final_eval.json"
    if final.is_file():
        body = json.loads(final.read_text())
        base = {"delay": str(body["delay"]), "episodes": body["episodes_per_seed"], "machine": body.get("machine"),
                "date": body.get("date")}
        out.append(({**base, "deterministic": body["deterministic"], "seeds": body["seeds"]}, final))
        for part in ("sampled", "deterministic"):
            if isinstance(body.get(part), dict):
                out.append(({**base, "deterministic": part == "deterministic", "seeds": body[part]["seeds"]}, final))
    return out


def folder_rows(folder: str | os.PathLike) -> pd.DataFrame:
    """The results rows of every run folder under ``folder`` (``folder`` itself included): one per
    (seed, evaluation). Where ``rtmr evaluate`` re-ran the final evaluation's δ, episodes and mode,
    its file is the one taken. An evaluation written before files recorded their date is dated by
    the file's modification time; one without a machine names ``unknown``."""
    import datetime

    from rtmr.train.policy import load_config

    rows = []
    for config_path in sorted(Path(folder).glob("**/config.json")):
        run = config_path.parent
        evaluations = _evaluations(run)
        if not evaluations:
            continue
        config = load_config(run)
        for body, path in evaluations:
            date = body["date"] or datetime.date.fromtimestamp(path.stat().st_mtime).isoformat()
            rows += table.run_rows(config, body["seeds"], body["delay"], body["episodes"], body["deterministic"],
                                   host=body["machine"] or "unknown", date=date)
    seen, kept = set(), []
    for row in rows:
        key = tuple(row[k] for k in table.KEY)
        if key not in seen:
            seen.add(key)
            kept.append(row)
    return table.frame(kept)


def load(sources: Sequence[str | os.PathLike], flag: str = "sources") -> pd.DataFrame:
    """Every row of ``sources`` (tables or folders) together; a row two of them both hold counts
    once, two that disagree are refused (``table.combine``)."""
    if not sources:
        raise ConfigError(f"{flag}=() is not allowed: name at least one runs.csv or folder of trained runs")
    frames = []
    for source in map(Path, sources):
        if source.is_file():
            frames.append(table.read(source))
        elif source.is_dir():
            rows = folder_rows(source)
            if rows.empty:
                raise ConfigError(f"{flag}={str(source)!r} is not allowed: it is neither a runs.csv nor a folder that "
                                  "holds an evaluated run (a run's config.json with an evaluation file beside it)")
            frames.append(rows)
        else:
            raise ConfigError(f"{flag}={str(source)!r} is not allowed: no such file or folder")
    return table.combine(frames, ", ".join(map(str, sources)))


def parse_seeds(text: str) -> tuple[int, ...]:
    """``"0-4"``, ``"0,2,3"`` or ``"0-2,5"`` -> the seeds."""
    seeds: list[int] = []
    try:
        for part in str(text).split(","):
            low, dash, high = part.strip().partition("-")
            seeds += range(int(low), int(high) + 1) if dash else [int(low)]
    except ValueError:
        raise ConfigError(f"seeds={text!r} is not allowed: seeds must be like 0-4, 0,2,3 or 0-2,5") from None
    return tuple(sorted(set(seeds)))


@dataclass(frozen=True)
class Selection:
    """Which rows a table or comparison is over; None: any. ``env`` is a registered name or a
    family (``warehouse``: its newest version); ``options`` a JSON object, compared as settings."""

    env: str | None = None
    options: str | None = None
    preset: str | None = None
    training: str | None = None
    methods: tuple[str, ...] | None = None
    seeds: tuple[int, ...] | None = None
    #: per-method seeds, over ``seeds``: ((method, seeds), ...)
    method_seeds: tuple[tuple[str, tuple[int, ...]], ...] = ()
    delay: str | None = None
    episodes: int | None = None
    deterministic: bool | None = None
    machine: str | None = None

    @classmethod
    def parse(cls, env: str | None = None, options: str | None = None, preset: str | None = None,
              methods: str = "all", seeds: str | tuple[str, ...] | None = None, delay: str | None = None,
              episodes: int | None = None, stochastic: bool | None = None, machine: str | None = None,
              training: str | None = None) -> Selection:
        """From the command line's filters; each is checked here, so a typo is refused before any reading."""
        from rtmr import registry
        from rtmr.core.delays import canonical as canonical_delay
        from rtmr.train.methods import paper_methods, parse_method
        from rtmr.train.presets import check_preset

        if env is not None:
            env = registry.canonical(env.strip())
        if options is not None:
            options = table.options_text(table.parse_options_text(options))
        if preset is not None:
            check_preset(preset)
        if training is not None:
            training = table.options_text(table.parse_options_text(training))
        if methods == "any":
            names = None
        elif methods == "all":
            names = tuple(paper_methods())
        else:
            names = tuple(str(parse_method(m)) for m in methods.split(","))
        if delay is not None:
            delay = canonical_delay(delay)
        items = (seeds,) if isinstance(seeds, str) else tuple(seeds or ())
        every = [parse_seeds(i) for i in items if "=" not in i]
        if len(every) > 1:
            raise ConfigError(f"seeds={' '.join(items)!r} is not allowed: give the seeds of every method once "
                              "(e.g. 0-4), then any method's own as METHOD=SEEDS (e.g. freeze=0)")
        own = []
        for item in (i for i in items if "=" in i):
            method, _, text = item.partition("=")
            own.append((str(parse_method(method)), parse_seeds(text)))
        return cls(env, options, preset, training, names, every[0] if every else None, tuple(own),
                   delay, episodes,
                   None if stochastic is None else not stochastic, machine)

    def apply(self, df: pd.DataFrame) -> pd.DataFrame:
        mask = df["env"].notna()
        for name in ("env", "options", "preset", "training", "delay", "episodes", "deterministic", "machine"):
            value = getattr(self, name)
            if value is not None:
                mask &= df[name] == value
        if self.methods is not None:
            mask &= df["method"].isin(self.methods)
        if self.seeds is not None:
            mask &= df["seed"].isin(self.seeds)
        for method, seeds in self.method_seeds:
            mask &= (df["method"] != method) | df["seed"].isin(seeds)
        return earliest(df[mask])

    def describe(self) -> str:
        parts = []
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "method_seeds":
                parts += [f"{m} seeds={','.join(map(str, s))}" for m, s in value]
            elif value is not None:
                parts.append(f"{f.name}={value if not isinstance(value, tuple) else ','.join(map(str, value))}")
        return ", ".join(parts) or "no filter"


def earliest(df: pd.DataFrame) -> pd.DataFrame:
    """One row per run and evaluation (``table.RUN``): where a run was repeated on another machine,
    the row published first (the earliest date), so adding a repetition changes no page that does
    not ask for its machine (``--machine``)."""
    kept = df.sort_values("date", kind="stable").drop_duplicates(list(table.RUN), keep="first")
    return df.loc[df.index.isin(kept.index)]


def flags(config: dict[str, Any]) -> str:
    """The command-line filters that pick one configuration (a row's ``ONE`` values)."""
    mode = "" if config["deterministic"] else " --stochastic"
    training = "" if config["training"] == "{}" else f" --training '{config['training']}'"
    return (f"--env {config['env']} --options '{config['options']}' --preset {config['preset']}{training} "
            f"--delay {config['delay']} --episodes {config['episodes']}{mode}")


def one(df: pd.DataFrame, selection: Selection, where: str) -> pd.DataFrame:
    """The rows of ``df`` that ``selection`` picks, if they are of one configuration (``ONE``);
    ConfigError if none, or if several, listing each with the flags that pick it."""
    picked = selection.apply(df)
    if picked.empty:
        raise ConfigError(f"no results in {where} for {selection.describe()}")
    configs = picked[list(ONE)].drop_duplicates()
    if len(configs) > 1:
        counts = picked.groupby(list(ONE), sort=True).size()
        listed = "\n".join(f"  {n} rows: {flags(dict(zip(ONE, key)))}" for key, n in counts.items())
        raise ConfigError(f"{selection.describe()} is not allowed: it picks {len(configs)} configurations in {where}; "
                          f"add filters to pick one:\n{listed}")
    return picked


def machines(df: pd.DataFrame) -> str:
    """The machines of some rows, for a footer: ``AMD EPYC, 2 cores``, or by seed where each seed
    ran on one machine (``A (seeds 0,1,2); B (seeds 3)``), else by method and seed (``A (freeze 0);
    B (avoid 0; fixed-clock-20 0)``); the machine of the lowest seed first, then the one listed first."""
    by = df.groupby("machine", sort=True)["seed"].apply(lambda s: sorted(set(s)))
    if len(by) == 1:
        return str(by.index[0])
    listed = list(dict.fromkeys(df["machine"]))
    order = sorted(by.index, key=lambda m: (by[m][0], listed.index(m)))  # lowest seed, then first listed
    if df.groupby("seed")["machine"].nunique().max() == 1:
        return "; ".join(f"{m} (seeds {','.join(map(str, by[m]))})" for m in order)
    return "; ".join(f"{m} ({seeds_by_method(df[df['machine'] == m])})" for m in order)


def seeds_by_method(df: pd.DataFrame) -> str:
    """The seeds of some rows per method, in the tables' method order: ``freeze 0,1,2; full 0``."""
    from rtmr.train.methods import method_order

    seeds = df.groupby("method")["seed"].apply(lambda s: ",".join(map(str, sorted(set(s)))))
    return "; ".join(f"{m} {seeds[m]}" for m in method_order(list(seeds.index)))


def write_folder(folder: str | os.PathLike) -> pd.DataFrame:
    """``FOLDER/runs.csv`` made anew from the evaluation files of the runs under ``folder``
    (``folder_rows``): what ``rtmr train`` and ``rtmr evaluate`` leave in a
    run folder, so that publishing a run is a copy of its rows."""
    rows = folder_rows(folder)
    table.write(Path(folder) / table.FILE, rows)
    return rows
