"""The results table: one row per final evaluation of a trained run, in one schema.

Every published number of ``docs/results/`` is computed from ``docs/results/runs.csv``, a table of
this form, and every run folder and reproduction folder writes one (``runs.csv``), so publishing a
run is a copy of its rows. A row says which configuration it measured (``CONFIG``: the registered
environment with its version, the settings that differ from that version, the preset, the
training settings that differ from it, the method and the seed), how it was evaluated (δ, episodes, deterministic or sampled), what it measured
(``METRICS``, rates as fractions) and where and when (``machine``, ``date``).

``check`` is the schema: it refuses a row with a missing or out-of-range value, and two rows of the
same configuration, seed and evaluation that disagree. Tables are pandas ``DataFrame``s with the
columns of ``COLUMNS``; ``options`` and ``training`` are kept as canonical JSON text (sorted keys),
so that equal settings are equal cells.
"""

from __future__ import annotations

import datetime
import json
import math
import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rtmr.core.delays import canonical as canonical_delay
from rtmr.core.validation import ConfigError

if TYPE_CHECKING:
    import pandas as pd

#: What a row's run was: the registered environment, its settings beyond that version, the
#: preset, the training settings beyond the preset (``training``: PPO, network, curriculum, ...),
#: the method, the training seed.
CONFIG = ("env", "options", "preset", "training", "method", "seed")
#: How it was evaluated.
EVALUATION = ("delay", "episodes", "deterministic")
#: One measurement's configuration: a run and how it was evaluated.
RUN = CONFIG + EVALUATION
#: A row's identity: two rows with the same key must hold the same numbers. The machine is part of
#: it: the same configuration and seed trains to different numbers on two CPUs (measured:
#: docs/results/README.md, "Machines"), so a run repeated elsewhere is a row of its own, and a
#: selection keeps one row per ``RUN`` (``rtmr.results.select.Selection.apply``).
KEY = RUN + ("machine",)
#: What was measured: per-episode means over the evaluation's episodes.
METRICS = ("success_rate", "collision_rate", "timeout_rate", "plans_per_episode", "plans_delivered_per_episode",
           "plans_discarded_per_episode", "mean_length")
#: The rates, fractions in [0, 1].
RATES = ("success_rate", "collision_rate", "timeout_rate")
#: Where and when.
PROVENANCE = ("machine", "date")
COLUMNS = RUN + METRICS + PROVENANCE
#: Two rows of one key agree when every metric is this close (relative), as ``rtmr compare --include``.
AGREE_REL = 1e-5
#: The file name a run folder, a reproduction folder and ``docs/results/`` keep their rows in.
FILE = "runs.csv"


def options_text(options: Mapping[str, Any]) -> str:
    """The canonical JSON of a settings dict: sorted keys, no spaces after separators' commas."""
    return json.dumps(dict(options), sort_keys=True)


def parse_options_text(text: str) -> dict[str, Any]:
    """``options`` cell (or a command line's ``--options-json``) -> dict; ConfigError if not a JSON object."""
    try:
        value = json.loads(text)
    except (TypeError, json.JSONDecodeError):
        value = None
    if not isinstance(value, dict):
        raise ConfigError(f"options={text!r} is not allowed: options must be a JSON object, e.g. {{}} or "
                          '{"plan_cost": 0.05}')
    return value


def identity(config: Any) -> dict[str, str]:
    """What a row says its run was, from the run's ``TrainConfig``: ``env`` (the registered version
    its settings amount to), ``options`` and ``training`` (canonical JSON of what differs from that
    version and from the preset), ``preset`` and ``method``."""
    from rtmr import registry
    from rtmr.train.presets import beyond_preset

    env, options = registry.identity(config.env.name, config.env.plan_cost, config.env.options)
    return {"env": env, "options": options_text(options), "preset": config.preset,
            "training": options_text(beyond_preset(config)), "method": config.method}


def run_rows(config: Any, per_seed: Iterable[Mapping[str, float]], delay: str, episodes: int,
             deterministic: bool, host: str | None = None, date: str | None = None) -> list[dict[str, Any]]:
    """The rows of one evaluation of a trained run: ``config`` is its ``TrainConfig``; ``per_seed``
    each seed's summary with its ``"seed"``."""
    from rtmr.provenance import machine, today

    run = identity(config)
    host = machine() if host is None else host
    date = today() if date is None else date
    rows = []
    for summary in per_seed:
        row = {**run, "seed": int(summary["seed"]), "delay": canonical_delay(delay), "episodes": int(episodes),
               "deterministic": bool(deterministic)}
        # an environment that reports no collisions has none (the schema's check that the rates
        # add up to 1 refuses a row where something else ended episodes)
        row.update({k: float(summary[k] if k in summary or k != "collision_rate" else 0.0) for k in METRICS})
        row.update(machine=host, date=date)
        rows.append(row)
    return rows


def frame(rows: Iterable[Mapping[str, Any]]) -> pd.DataFrame:
    """Rows (dicts with the keys of ``COLUMNS``) as a checked table."""
    import pandas as pd

    return check(pd.DataFrame(list(rows), columns=list(COLUMNS)))


def read(path: str | os.PathLike) -> pd.DataFrame:
    """A results table file, checked (``check``); ConfigError naming the file if it is not one."""
    import pandas as pd

    path = Path(path)
    try:
        df = pd.read_csv(path, dtype={"options": str, "training": str, "delay": str, "machine": str, "date": str, "env": str,
                                      "preset": str, "method": str}, keep_default_na=False, na_values=[""])
    except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError) as err:
        raise ConfigError(f"{os.fspath(path)!r} is not allowed: it cannot be read as a results table ({err})") from None
    missing = [c for c in COLUMNS if c not in df.columns]
    if missing:
        raise ConfigError(f"{os.fspath(path)!r} is not allowed: it is not a results table (no {', '.join(missing)} "
                          "column); per-run tables written before 2026-12-20 are in docs/results/runs.csv")
    return check(df[list(COLUMNS)], str(path))


def _importable(name: str) -> bool:
    """An outside environment's import string that resolves (``rtmr.registry.import_environment``)."""
    from rtmr import registry

    if ":" not in name:
        return False
    try:
        registry.canonical(name)
    except ConfigError:
        return False
    return True


def _bool(value: Any) -> bool | None:
    if isinstance(value, bool):
        return value
    text = str(value).strip().lower()
    return {"true": True, "false": False, "1": True, "0": False}.get(text)


def check(df: pd.DataFrame, where: str = "the table") -> pd.DataFrame:
    """``df`` with normalised types if every row is complete and in range and no two rows of one
    ``KEY`` disagree; else ConfigError naming the row (its line in the CSV file) and the value."""
    from rtmr import registry
    from rtmr.train.methods import parse_method
    from rtmr.train.presets import PRESETS

    df = df.copy().reset_index(drop=True)

    def refuse(i: int, column: str, value: Any, allowed: str) -> None:
        raise ConfigError(f"{where}, line {i + 2}: {column}={value!r} is not allowed: {column} must be {allowed}")

    known = set(registry.names())
    delay_spelling = {}  # each distinct δ parsed once: text -> its one spelling (None: not a δ)
    for text in {str(v) for v in df["delay"]}:
        try:
            delay_spelling[text] = canonical_delay(text)
        except ConfigError:
            delay_spelling[text] = None
    for i, row in enumerate(df.to_dict("records")):
        for column in COLUMNS:
            value = row[column]
            if value is None or (isinstance(value, float) and math.isnan(value)) or str(value).strip() == "":
                refuse(i, column, value, "given (no cell may be empty)")
        if row["env"] not in known and not _importable(str(row["env"])):
            refuse(i, "env", row["env"], "a registered environment with its version (rtmr.names()) or an "
                   "importable 'package.module:Name'")
        for column in ("options", "training"):
            try:
                parse_options_text(str(row[column]))
            except ConfigError:
                refuse(i, column, row[column], 'a JSON object of settings, e.g. {} or {"plan_cost": 0.05}')
        if row["preset"] not in PRESETS:
            refuse(i, "preset", row["preset"], f"one of {', '.join(PRESETS)}")
        try:
            parse_method(str(row["method"]))
        except ConfigError:
            refuse(i, "method", row["method"], "a method rtmr trains (rtmr train --help)")
        for column, low in (("seed", 0), ("episodes", 1)):
            v = row[column]
            if not (float(v) == int(float(v)) and int(float(v)) >= low):
                refuse(i, column, v, f"an integer >= {low}")
        spelling = delay_spelling.get(str(row["delay"]))
        if spelling is None:
            refuse(i, "delay", row["delay"], "a δ as rtmr evaluate --delay takes it")
        if spelling != str(row["delay"]):
            refuse(i, "delay", row["delay"], f"written as {spelling!r}, its one spelling")
        if _bool(row["deterministic"]) is None:
            refuse(i, "deterministic", row["deterministic"], "true or false")
        for column in METRICS:
            v = float(row[column])
            high = 1.0 if column in RATES else math.inf
            if not (-1e-9 <= v <= high + 1e-9) or math.isnan(v):
                refuse(i, column, row[column], "in [0, 1]" if column in RATES else "a number >= 0")
        total = sum(float(row[c]) for c in RATES)
        if abs(total - 1.0) > 2e-5:
            refuse(i, "success_rate + collision_rate + timeout_rate", round(total, 6), "1 (every episode ends one way)")
        try:
            datetime.date.fromisoformat(str(row["date"]))
        except ValueError:
            refuse(i, "date", row["date"], "an ISO date, YYYY-MM-DD")
    for column in ("options", "training"):
        df[column] = [options_text(parse_options_text(str(v))) for v in df[column]]
    df["seed"] = df["seed"].astype(float).astype(int)
    df["episodes"] = df["episodes"].astype(float).astype(int)
    df["delay"] = df["delay"].astype(str)
    df["deterministic"] = [bool(_bool(v)) for v in df["deterministic"]]
    for column in METRICS:
        df[column] = df[column].astype(float)
    _check_agree(df, where)
    return df


def _check_agree(df: pd.DataFrame, where: str) -> None:
    for key, group in df.groupby(list(KEY), sort=False):
        if len(group) < 2:
            continue
        first = group.iloc[0]
        for _, other in group.iloc[1:].iterrows():
            for column in METRICS:
                if not math.isclose(first[column], other[column], rel_tol=AGREE_REL, abs_tol=1e-6):
                    named = ", ".join(f"{k}={v}" for k, v in zip(KEY, key))
                    raise ConfigError(f"{where} is not allowed: two rows of {named} disagree on {column} "
                                      f"({first[column]!r} and {other[column]!r}); which one is meant cannot be told")


def combine(tables: Iterable[pd.DataFrame], where: str = "the sources") -> pd.DataFrame:
    """Tables stacked, rows that two of them both hold kept once (the earliest date), checked."""
    import pandas as pd

    tables = [t for t in tables if len(t)]
    if not tables:
        return frame([])
    df = pd.concat(tables, ignore_index=True)
    _check_agree(df, where)
    df = df.sort_values("date", kind="stable").drop_duplicates(list(KEY), keep="first")
    return sort(df)


def sort(df: pd.DataFrame) -> pd.DataFrame:
    """Rows in a stable, readable order: environment, options, preset, evaluation, method (the
    tables' order), seed."""
    from rtmr.train.methods import method_order

    order = {m: i for i, m in enumerate(method_order(sorted(set(df["method"]))))}
    keyed = df.assign(_m=df["method"].map(order))
    keyed = keyed.sort_values(["env", "options", "preset", "training", "delay", "episodes", "deterministic", "_m",
                               "seed"],
                              kind="stable")
    return keyed.drop(columns="_m").reset_index(drop=True)


def to_csv(df: pd.DataFrame) -> str:
    """The table as CSV text: metrics exactly (the shortest text that reads back as the same float:
    a mean over 2048 episodes of whole counts is k / 2048, a finite decimal), booleans as true/false."""
    out = sort(check(df)).copy()
    out["deterministic"] = ["true" if v else "false" for v in out["deterministic"]]
    for column in METRICS:
        out[column] = [repr(float(v)) for v in out[column]]
    return out.to_csv(index=False, lineterminator="\n")


def exact(value: float, episodes: int) -> float:
    """A per-episode mean of whole counts (every metric of ``METRICS``) written to fewer digits,
    back to the k / episodes it was rounded from, where that k is unambiguous (the written value is
    within a quarter step of it); else the value as written."""
    k = round(value * episodes)
    return k / episodes if abs(value * episodes - k) < 0.25 else value


def write(path: str | os.PathLike, df: pd.DataFrame) -> None:
    """Write ``df`` to ``path`` atomically (a killed write leaves the old file)."""
    from rtmr.io import atomic_write

    atomic_write(Path(path), to_csv(df).encode())


def append(path: str | os.PathLike, rows: Iterable[Mapping[str, Any]]) -> pd.DataFrame:
    """Add ``rows`` to the table at ``path`` (created if absent); a row already there with the same
    numbers is kept once, one that disagrees is refused before anything is written."""
    path = Path(path)
    old = read(path) if path.exists() else frame([])
    new = combine([old, frame(rows)], os.fspath(path))
    write(path, new)
    return new
