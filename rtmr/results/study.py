"""The command line every study script under ``docs/results/`` shares: train (resumable) and
render, or ``--render`` only from the results already there."""

from __future__ import annotations

import argparse
from typing import Any


def study_arguments(doc: str | None, argv: list[str] | None = None) -> argparse.Namespace:
    """Parse a study script's arguments: ``--render`` (write the page and figure from the results
    only; nothing is trained) and ``--ray`` (train the runs as Ray tasks on a local cluster, two
    at a time on two cores, through ``rtmr reproduce --ray``)."""
    parser = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--render", action="store_true", help="the page and figure from the results only")
    parser.add_argument("--ray", action="store_true", help="train through rtmr reproduce --ray (local, 1 CPU a run)")
    return parser.parse_args(argv)


def reproduce_flags(args: argparse.Namespace) -> list[str]:
    """The ``rtmr reproduce`` flags ``args`` asks for."""
    return ["--ray", "local", "--cpus-per-run", "1"] if args.ray else []


def run_study(doc: str | None, train: Any, render: Any, argv: list[str] | None = None) -> None:
    """A study script's ``main``: ``train(reproduce_flags)`` unless ``--render``, then ``render()``."""
    args = study_arguments(doc, argv)
    if not args.render:
        train(reproduce_flags(args))
    render()


#: The one results table every published page is made from.
RUNS = "docs/results/runs.csv"


def publish(folders: list[str], runs: str = RUNS) -> int:
    """Add the rows of every evaluated run under each folder (``rtmr reproduce --out``, ``rtmr
    train --out``: their evaluation files, ``rtmr.results.select.folder_rows``) to the results
    table ``runs``; a row already there is kept once, one that disagrees with it is refused before
    anything is written (``rtmr.results.table.append``). Returns the rows added."""
    from pathlib import Path

    from rtmr.results import table
    from rtmr.results.select import folder_rows

    before = len(table.read(runs)) if Path(runs).exists() else 0
    rows = [r for folder in folders for r in folder_rows(folder).to_dict("records")]
    return len(table.append(runs, rows)) - before
