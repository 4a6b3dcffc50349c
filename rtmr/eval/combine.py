"""Tables 1 and 2 from seeds gathered out of several places: ``rtmr table``.

Seeds of one study are often trained apart: seeds 0-2 published under ``docs/results/``, seeds 3-4
trained later into another folder, or on another machine. ``rtmr table`` joins them (the sources of
``rtmr compare``: reproduction folders or the per-run tables ``runs.csv`` they wrote) and writes the
table, the per-run table and the bar chart that ``rtmr reproduce`` writes, for all of them together.
A seed that two sources give different numbers for is refused, as in ``rtmr compare``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import tyro

from rtmr.core.validation import ConfigError


def table(
    sources: Annotated[tuple[str, ...], tyro.conf.Positional, tyro.conf.arg(metavar="SOURCE [SOURCE ...]")],
    out: str,
    env: str = "warehouse",
    methods: str = "all",
    delay: str = "20",
    episodes: int = 2048,
    stochastic: bool = False,
    note: str = "",
) -> dict[str, list[dict[str, float]]]:
    """Write one environment's table of every method's seeds found in SOURCEs together.

    Args:
        sources: reproduction folders (``rtmr reproduce --out``) or per-run tables they wrote
            (``OUT/<env>/runs.csv``, as published under ``docs/results/``).
        out: the folder for ``<env>/table.md``, ``table.csv``, ``runs.csv`` and ``metrics.png``; it
            may not be one of the sources, nor hold one of them.
        env: warehouse or evade.
        methods: "all" (the paper's seven) or a comma-separated list; methods without evaluations
            in any source are left out.
        delay: the evaluations' δ (as they were run by ``rtmr reproduce``/``rtmr evaluate``).
        episodes: the evaluations' episodes per seed.
        stochastic: tabulate the sampled-policy evaluations instead of the deterministic ones.
        note: a sentence put first in the table's footer (e.g. the preset and the machine, which a
            per-run table does not record).

    Returns:
        {method: [per-seed summaries, each with its "seed"]}.
    """
    from rtmr.eval.compare import check_sources, merged, parse_query
    from rtmr.eval.reproduce import write_tables
    from rtmr.eval.tables import ENV_TITLES, PAPER_COLUMNS_NOTE

    env_name, names = parse_query(env, delay, methods, "tabulate")
    if not sources:
        raise ConfigError("sources=() is not allowed: name at least one reproduction folder or runs.csv")
    paths = [Path(s) for s in sources]
    check_sources(paths, env_name, "sources")
    target = Path(out).resolve()
    for source in paths:
        held = source.resolve()
        if held == target or target in held.parents:
            raise ConfigError(f"out={out!r} is not allowed: it holds the source {str(source)!r}, which writing the "
                              "table there could overwrite; choose another folder")
    deterministic = not stochastic
    results = {}
    for method in names:
        seeds = merged(paths, env_name, method, delay, episodes, deterministic)
        if seeds:
            results[method] = [{"episodes": episodes, **summary, "seed": seed}
                               for seed, summary in sorted(seeds.items())]
    if not results:
        raise ConfigError(f"no evaluations of {env_name} at δ = {delay} over {episodes} episodes "
                          f"({'sampled' if stochastic else 'deterministic'}) in {', '.join(map(str, paths))}")
    note = note.strip()
    policy = "deterministic" if deterministic else "sampled"
    seeds_text = "; ".join(f"{method} {','.join(str(int(s['seed'])) for s in rows)}"
                           for method, rows in results.items())
    footer = ((f"{note} " if note else "")
              + f"Seeds: {seeds_text}. {episodes} evaluation episodes per seed at δ = {delay}, "
              f"{'deterministic' if deterministic else 'sampled (stochastic)'} policy; mean ± 95% Student-t "
              f"half-width over seeds. Sources: {', '.join(f'`{s}`' for s in sources)}. {PAPER_COLUMNS_NOTE}")
    shown = note.replace("`", "")  # no Markdown in a figure's title
    title = (f"{ENV_TITLES.get(env_name, env_name)}: mean ± 95% CI over seeds\n{episodes} episodes/seed, "
             f"δ = {delay}, {policy} policy" + (f"\n{shown}" if shown else ""))
    md = write_tables(Path(out) / env_name, env_name, results, delay, deterministic, footer, title)
    print(md, end="")
    return results
