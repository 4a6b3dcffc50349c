"""Tables 1 and 2 from results rows: ``rtmr table``.

The rows come from results tables (``docs/results/runs.csv``) and folders of trained runs
together, e.g. seeds 0-2 published under ``docs/results/`` and seeds 3-4 trained later into another
folder; the filters pick one configuration. It writes the table (``table.md``, ``table.csv``), the
rows it is over (``runs.csv``, a results table) and the bar chart (``metrics.png``), as
``rtmr reproduce`` does for each environment.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import tyro

from rtmr.core.validation import ConfigError

if TYPE_CHECKING:
    import pandas as pd


def footer(rows: pd.DataFrame, note: str = "", sources: tuple[str, ...] = ()) -> str:
    """What a table is over, in one paragraph: the configuration, the seeds, the evaluation, the
    machines and the sources."""
    from rtmr.results.report import PAPER_COLUMNS_NOTE
    from rtmr.results.select import machines, seeds_by_method

    c = rows.iloc[0]
    seeds = seeds_by_method(rows)
    options = "" if c["options"] == "{}" else f" with {c['options']}"
    training = "" if c["training"] == "{}" else f" with {c['training']}"
    text = (f"{note} " if note else "") + (
        f"{c['env']}{options}, preset `{c['preset']}`{training}. Seeds: {seeds}. {c['episodes']} evaluation episodes per seed "
        f"at δ = {c['delay']}, {'deterministic' if c['deterministic'] else 'sampled (stochastic)'} policy; "
        f"mean ± 95% Student-t half-width over seeds. Machine: {machines(rows)}.")
    if sources:
        text += f" Sources: {', '.join(f'`{s}`' for s in sources)}."
    return f"{text} {PAPER_COLUMNS_NOTE}"


def write_table(folder: Path, rows: pd.DataFrame, text_footer: str, figure_title: str | None) -> str:
    """One configuration's table (``table.md``, ``table.csv``), its rows (``runs.csv``) and, with a
    ``figure_title``, its bar chart (``metrics.png``) in ``folder``. Returns the Markdown table."""
    from rtmr.io import atomic_write
    from rtmr.results import report, table
    from rtmr.viz.plots import plot_metrics

    md = report.paper_layout(rows, text_footer)
    folder.mkdir(parents=True, exist_ok=True)
    atomic_write(folder / "table.md", md.encode())
    atomic_write(folder / "table.csv", report.paper_layout_csv(rows).encode())
    table.write(folder / table.FILE, rows)
    if figure_title is not None:
        plot_metrics(*report.metric_panels(rows), str(folder / "metrics.png"), figure_title)
    return md


def figure_title(rows: pd.DataFrame, note: str = "") -> str:
    from rtmr.results.report import family_title

    c = rows.iloc[0]
    options = "" if c["options"] == "{}" else f" {c['options']}"
    shown = note.replace("`", "")  # no Markdown in a figure's title
    return (f"{family_title(c['env'])}: mean ± 95% CI over seeds\n{c['env']}{options}, preset {c['preset']}, "
            f"{c['episodes']} episodes/seed, δ = {c['delay']}, {'deterministic' if c['deterministic'] else 'sampled'} "
            "policy" + (f"\n{shown}" if shown else ""))


def table(
    sources: Annotated[tuple[str, ...], tyro.conf.Positional, tyro.conf.arg(metavar="SOURCE [SOURCE ...]")],
    out: str,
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
    note: str = "",
    figure: bool = True,
) -> object:
    """Write one configuration's table of every method's seeds found in SOURCEs together.

    Args:
        sources: results tables (``docs/results/runs.csv``, a folder's ``runs.csv``) or folders of
            trained runs (``rtmr reproduce --out``, ``rtmr train --out``).
        out: the folder for ``table.md``, ``table.csv``, ``runs.csv`` and ``metrics.png``; it may
            not be one of the sources, nor hold one of them.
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
        stochastic: tabulate the sampled-policy evaluations instead of the deterministic ones.
        machine: only rows measured on this machine (as the table names it).
        note: a sentence put first in the table's footer.
        figure: also draw ``metrics.png``.

    Returns:
        The rows tabulated (a ``pandas.DataFrame``).
    """
    from rtmr.results.select import Selection, load, one

    selection = Selection.parse(env, options, preset, methods, seeds, delay, episodes, stochastic, machine, training)
    paths = [Path(s) for s in sources]
    target = Path(out).resolve()
    for source in paths:
        held = source.resolve()
        if held == target or target in held.parents:
            raise ConfigError(f"out={out!r} is not allowed: it holds the source {str(source)!r}, which writing the "
                              "table there could overwrite; choose another folder")
    rows = one(load(paths), selection, ", ".join(sources))
    note = note.strip()
    md = write_table(Path(out), rows, footer(rows, note, sources), figure_title(rows, note) if figure else None)
    print(md, end="")
    return rows
