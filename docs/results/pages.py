"""Every published table and comparison of docs/results/, as the command that makes it from the
one results table, docs/results/runs.csv.

    python docs/results/pages.py            # writes every page (and its figure) anew
    python docs/results/pages.py --check    # writes them to a temporary folder and fails if any differs

Each entry is a page and the ``rtmr table`` or ``rtmr compare`` command line that writes it,
exactly as anyone can run it from the repository root (``SCRIPTS``: a study's own script, run as
``python SCRIPT docs/results/runs.csv > PAGE``). ``tests/test_docs_pages.py`` runs the check,
so a published page cannot drift from its rows. Pages whose inputs were never published (the
per-episode outcomes behind a ``--by episode`` page, the two line seeds of ``medium/channel_ab.md``)
are listed in ``UNBACKED`` with the reason and left as they were written.
"""

from __future__ import annotations

import contextlib
import io
import shlex
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
RUNS = "docs/results/runs.csv"
V0, V1 = "--env Warehouse-v0 --options '{}'", "--env Warehouse-v1 --options '{}'"
#: v2 pages name the preset's own training: the delays study added v2 runs of another curriculum
V2 = "--env Warehouse-v2 --options '{}' --training '{}'"
E2 = "--env Evade-v2 --options '{}'"
MEDIUM = "--preset medium"
FLOOR = '"robot_routes": "floor"'
WORLDS = {
    "w1": "{" + FLOOR + "}",
    "w2": "{" + FLOOR + ', "view_size": 16}',
    "w3": "{" + FLOOR + ', "start_distance": 96}',
    "w4": '{"obstacle_clearance": 8, ' + FLOOR + "}",
    "w5": '{"obstacle_clearance": 8, ' + FLOOR + ', "view_size": 16}',
    "w6": '{"obstacle_clearance": 8, ' + FLOOR + ', "start_distance": 96}',
    "w7": '{"obstacle_clearance": 8, ' + FLOOR + ', "start_distance": 96, "view_size": 16}',
}
#: The grid's shortlisted Warehouse-v2 worlds (docs/results/worlds/README.md, "The Warehouse grid").
GRID_WORLDS = {
    "g8": '{"obstacle_clearance": 8, ' + FLOOR + ', "view_size": 8}',
    "g8b": '{"obstacle_clearance": 8, ' + FLOOR + ', "start_distance": 96, "view_size": 8}',
}
#: The denser-floor shortlist's worlds trained at the paper preset (README.md, "Denser floors").
AISLE_WORLDS = {
    "a12": '{"aisle_width": 12, "obstacle_clearance": 8, ' + FLOOR + ', "view_size": 4}',
    "a12b": '{"aisle_width": 12, "obstacle_clearance": 8, ' + FLOOR + ', "view_size": 6}',
    "a12c": '{"aisle_width": 12, ' + FLOOR + ', "view_size": 4}',
    "a12d": '{"aisle_width": 12, ' + FLOOR + ', "view_size": 6}',
    "a12e": '{"aisle_width": 12, ' + FLOOR + ', "start_distance": 96, "view_size": 6}',
}
#: The lane screen's shortlist (README.md, "The lane screen"), trained with Warehouse-v1's R_e.
LANE_WORLDS = {
    # robot_routes=lanes, aisle_width=16, obstacle_clearance=16 and start_distance=48 are defaults, so not written
    "l1": '{"start_distance": 96, "view_size": 4}',
    "l2": '{"view_size": 4}',
    "l3": '{"obstacle_clearance": 8, "start_distance": 96, "view_size": 4}',
    "l4": '{"obstacle_clearance": 8, "view_size": 4}',
}
#: The machine label of the rows measured on today's CPU (docs/results/README.md, "Machines").
ZEN5 = "AMD EPYC (family 26 model 2, AVX-512), 2 cores"
#: The evaluation files (per-episode outcomes, with each run's config.json) of L1's `full` and Freeze on the Zen 5.
L1_EPISODES = "docs/results/worlds/l1-full/episodes"


def _l1_pairs() -> list[tuple[str, int]]:
    """(baseline, seed) of every L1 baseline whose evaluation file is kept beside `full`'s of that seed."""
    from rtmr.train.records import seed_folders

    root = ROOT / L1_EPISODES / "warehouse"
    full = {p.name for p in seed_folders(root / "full")}
    return [(m, int(p.name[len("seed"):])) for m in ("freeze", "fixed-clock-20", "avoid")
            for p in seed_folders(root / m) if p.name in full]


#: The Glide comparison's runs: quick's training with Table 3's evaluation (docs/results/glide/README.md).
GLIDE_TRAINING = '{"eval.deterministic": true, "eval.final_episodes": 2048}'
GLIDE = f"--env Glide-v1 --options '{{}}' --preset quick --training '{GLIDE_TRAINING}'"
NOT_80 = "--methods freeze,avoid,fixed-clock-10,fixed-clock-20,fixed-clock-40,full"


#: The A* study's D (docs/results/planners/latency.json).
ASTAR_D = "categorical:6=0.125,10=0.125,12=0.125,15=0.125,18=0.125,24=0.125,36=0.125,125=0.125"


def _table(out: str, filters: str) -> tuple[str, str]:
    return f"{out}/table.md", f"rtmr table {RUNS} --out {out} {filters}"


def _compare(out: str, filters: str, sources: tuple[str, ...] = ()) -> tuple[str, str]:
    """A paired comparison's page; ``sources`` are folders beside the table (kept per-episode outcomes)."""
    return out, f"rtmr compare {' '.join((RUNS, *sources))} --out {out} --no-echo {filters}"


PAGES = [
    _table("docs/results/glide/methods", GLIDE),
    _table("docs/results/glide/paper", "--env Glide-v1 --options '{}' --preset paper"),
    _table("docs/results/quick/warehouse", "--env Warehouse-v0 --options '{}' --preset quick --stochastic --episodes 512"),
    _table("docs/results/quick/evade", "--env Evade-v0 --options '{}' --preset quick --stochastic --episodes 512"),
    _table("docs/results/medium/warehouse", f"{V0} {MEDIUM} --seeds 0 --methods freeze,avoid,fixed-clock-20,full"),
    _table("docs/results/medium/evade", f"--env Evade-v0 --options '{{}}' {MEDIUM}"),
    _table("docs/results/medium/v1", f"{V1} {MEDIUM} --seeds 0-2 freeze=0 --methods freeze,fixed-clock-20,full"),
    _table("docs/results/medium/v1-seeds0-4/warehouse", f"{V1} {MEDIUM} {NOT_80}"),
    _table("docs/results/medium/channel-ab/line/warehouse", f"{V0} {MEDIUM}"),
    _table("docs/results/medium/v2-joined/warehouse", f"{V2} {MEDIUM}"),
    _table("docs/results/medium/v2-joined/evade", f"{E2} {MEDIUM}"),
    _table("docs/results/paper-1seed", f"{V1} --preset paper"),
    _table("docs/results/rewards/rp0.01-refund1.0", f"{V2} {MEDIUM} --methods freeze,fixed-clock-20,full --seeds 0-2 full=0-1"),
    _table("docs/results/rewards/rp0.05-refund1.0", f"--env Warehouse-v2 --options '{{\"plan_cost\": 0.05}}' {MEDIUM}"),
    _table("docs/results/rewards/rp0.1-refund1.0", f"--env Warehouse-v2 --options '{{\"plan_cost\": 0.1}}' {MEDIUM}"),
    _table("docs/results/rewards/rp0.05-refund0.0", f"--env Warehouse-v1 --options '{{\"plan_cost\": 0.05}}' {MEDIUM}"),
    _table("docs/results/rewards/rp0.1-refund0.0", f"--env Warehouse-v1 --options '{{\"plan_cost\": 0.1}}' {MEDIUM}"),
    *(_table(f"docs/results/worlds/{w}", f"--env Warehouse-v1 --options '{o}' {MEDIUM}") for w, o in WORLDS.items()),
    _table("docs/results/worlds/e1/evade", f"--env Evade-v2 --options '{{\"obstacle_clearance\": 12}}' {MEDIUM}"),
    _table("docs/results/worlds/e2/evade",
           f"--env Evade-v2 --options '{{\"obstacle_clearance\": 12, \"view_size\": 16}}' {MEDIUM}"),
    # Paired comparisons.
    _compare("docs/results/quick/warehouse_against_full.md",
             "--env Warehouse-v0 --options '{}' --preset quick --stochastic --episodes 512 --against full"),
    _compare("docs/results/quick/evade_against_full.md",
             "--env Evade-v0 --options '{}' --preset quick --stochastic --episodes 512 --against full"),
    _compare("docs/results/medium/channel-ab/line_to_ahead.md",
             f"{V0} {MEDIUM} --methods freeze,avoid,fixed-clock-10,fixed-clock-20,fixed-clock-40,fixed-clock-80 "
             "--vs env=Warehouse-v1"),
    _compare("docs/results/medium/channel-ab/ahead_against_fixed-clock-80.md",
             f"{V1} {MEDIUM} --methods fixed-clock-10,fixed-clock-20,fixed-clock-40,fixed-clock-80,full "
             "--against fixed-clock-80"),
    *(_compare(f"docs/results/medium/v1-seeds0-4/against_{m}.md", f"{V1} {MEDIUM} {NOT_80} --against {m}")
      for m in ("avoid", "fixed-clock-10", "fixed-clock-20", "fixed-clock-40", "freeze")),
    _compare("docs/results/medium/v1_against_avoid.md",
             f"{V1} {MEDIUM} --seeds 0-2 --methods avoid,freeze,fixed-clock-20,full --against avoid"),
    _compare("docs/results/medium/v1_against_freeze.md",
             f"{V1} {MEDIUM} --seeds 0-2 --methods freeze,fixed-clock-20,full --against freeze"),
    _compare("docs/results/medium/v1_against_fixed20.md",
             f"{V1} {MEDIUM} --seeds 0-2 freeze=0 --methods freeze,fixed-clock-20,full --against fixed-clock-20"),
    _compare("docs/results/medium/v2-joined/against_fixed-clock-10.md", f"{V2} {MEDIUM} --against fixed-clock-10"),
    _compare("docs/results/medium/v2-joined/against_full.md", f"{V2} {MEDIUM} --against full"),
    _compare("docs/results/medium/v2-joined/evade_against_full.md", f"{E2} {MEDIUM} --against full"),
    _compare("docs/results/medium/v2-joined/v1_to_v2.md",
             f"{V1} {MEDIUM} --methods freeze,avoid,fixed-clock-20,full --vs env=Warehouse-v2"),
    _compare("docs/results/rewards/rule1_fixed20_refund.md",
             f"{V1} {MEDIUM} --seeds 0-2 --methods fixed-clock-20 --vs env=Warehouse-v2"),
    _compare("docs/results/rewards/rp0.01_refund_freeze_full.md",
             f"{V1} {MEDIUM} --seeds 0-2 full=0-1 --methods freeze,full --vs env=Warehouse-v2"),
    *(_compare(f"docs/results/rewards/rule2_freeze_by_rp{rp}.md",
               f"{V2} {MEDIUM} --seeds 0-2 --methods freeze --vs 'options={{\"plan_cost\": {rp}}}'")
      for rp in ("0.05", "0.1")),
    *(_compare(f"docs/results/rewards/rp{rp}-refund{refund}/against_fixed-clock-20.md",
               f"--env Warehouse-v{2 if refund == '1.0' else 1} --options '{{\"plan_cost\": {rp}}}' {MEDIUM} "
               "--against fixed-clock-20")
      for rp in ("0.05", "0.1") for refund in ("1.0", "0.0")),
    *(_compare(f"docs/results/rewards/rp{rp}-refund0.0/against_refund1.0.md",
               f"--env Warehouse-v2 --options '{{\"plan_cost\": {rp}}}' {MEDIUM} --vs env=Warehouse-v1")
      for rp in ("0.05", "0.1")),
    _compare("docs/results/worlds/w7/full_against_freeze.md",
             f"--env Warehouse-v1 --options '{WORLDS['w7']}' {MEDIUM} --methods freeze,full --against freeze"),
    *(_compare(f"docs/results/worlds/{world}_medium_to_paper.md",
               f"--env Warehouse-v2 --options '{GRID_WORLDS[world]}' {MEDIUM} --training '{{}}' --methods freeze "
               "--vs preset=paper")
      for world in ("g8", "g8b")),
    *(_table(f"docs/results/worlds/{world}/paper", f"--env Warehouse-v2 --options '{options}' --preset paper")
      for world, options in AISLE_WORLDS.items()),
    # worlds 3, 1, 2, 4 and 5 with Warehouse-v1's R_e (collision_refund=0), the R_e screen's pick (README.md there),
    # then the lane worlds
    *(_table(f"docs/results/worlds/{world}-R/paper", f"--env Warehouse-v1 --options '{options}' --preset paper")
      for world, options in {**AISLE_WORLDS, **LANE_WORLDS}.items()),
    # `full` on L1 beside baselines trained again on the Zen 5 (worlds/README.md, "`full` on L1"): one seed's
    # episodes a page
    *(_compare(f"docs/results/worlds/l1-full/full_against_{m}{f'_seed{seed}' if seed else ''}_by_episode.md",
               f"--env Warehouse-v1 --options '{LANE_WORLDS['l1']}' --preset paper --methods {m},full "
               f"--against {m} --seeds {seed} --by episode --machine '{ZEN5}'", sources=(L1_EPISODES,))
      for m, seed in _l1_pairs()),
    # ... and over its seeds on that machine: the study's table, each baseline against `full` paired by seed
    _table("docs/results/worlds/l1-full", f"--env Warehouse-v1 --options '{LANE_WORLDS['l1']}' --preset paper "
           f"--machine '{ZEN5}'"),
    _compare("docs/results/worlds/l1-full/against_full.md",
             f"--env Warehouse-v1 --options '{LANE_WORLDS['l1']}' --preset paper --machine '{ZEN5}' --against full"),
    # the rule's answer: seeds 0-2 (seeds 3-4, added after it, are reported beside it in table.md and against_full.md)
    _table("docs/results/worlds/l1-full/seeds0-2", f"--env Warehouse-v1 --options '{LANE_WORLDS['l1']}' --preset paper "
           f"--machine '{ZEN5}' --seeds 0-2"),
    _compare("docs/results/worlds/l1-full/against_full_seeds0-2.md",
             f"--env Warehouse-v1 --options '{LANE_WORLDS['l1']}' --preset paper --machine '{ZEN5}' --seeds 0-2 "
             "--against full"),
    _compare("docs/results/glide/methods_against_full.md", f"{GLIDE} --against full"),
    _compare("docs/results/glide/initial-plan_to_default.md",
             f"{GLIDE} --methods freeze --vs 'training={GLIDE_TRAINING[:-1]}, "
             '"network.initial_plan_probability": 0.05}\''),
    _compare("docs/results/glide/entropy_to_default.md",
             f"{GLIDE} --methods freeze --vs 'training={GLIDE_TRAINING[:-1]}, \"ppo.entropy_cost\": 0.01}}'"),
    _compare("docs/results/planners/astar_to_bfs.md",
             f"--env Warehouse-v2 --options '{{\"planner\": \"examples.astar:planner\"}}' --preset quick --stochastic "
             f"--episodes 512 --delay {ASTAR_D} --vs 'options={{\"planner\": \"bfs\"}}'"),
]

#: Pages printed by a study's own script from the same table: page -> (script, its function).
SCRIPTS = {
    "docs/results/rewards/grid.md": ("docs/results/rewards/grid.py", "grid"),
    "docs/results/rewards/rule2.md": ("docs/results/rewards/rule2.py", "rule2"),
    "docs/results/status.md": ("docs/results/status.py", "status"),
    "docs/results/navix/table.md": ("docs/results/navix/run.py", "table"),
    "docs/results/delays/table.md": ("docs/results/delays/robustness.py", "table"),
    "docs/results/glide/planner_to_default.md": ("docs/results/glide/compare.py", "table"),
    "docs/results/worlds/shortlist.md": ("docs/results/worlds/shortlist.py", "table"),
}
#: Figures drawn by a study's own script from the same table: figure -> (script, its function(RUNS, path)).
SCRIPT_FIGURES = {
    "docs/results/worlds/shortlist.png": ("docs/results/worlds/shortlist.py", "figure"),
}

#: Pages that cannot be made from docs/results/runs.csv, and why.
UNBACKED = {
    "docs/results/medium/channel_ab.md": "`full` seeds 1-2 of the whole-line side were never published as rows",
    "docs/results/paper-1seed/full_against_fixed-clock-20_by_episode.md": "per-episode outcomes not published",
    "docs/results/worlds/w7/seed0_against_avoid_by_episode.md": "per-episode outcomes not published",
    "docs/results/worlds/w7/seed0_against_fixed-clock-20_by_episode.md": "per-episode outcomes not published",
}


def run(command: str, root: Path) -> None:
    """Run one page's command with its ``--out`` under ``root`` instead of the repository."""
    from rtmr.cli import main

    args = shlex.split(command)[1:]
    i = args.index("--out")
    args[i + 1] = str(root / args[i + 1])
    with contextlib.redirect_stdout(io.StringIO()):
        main(args)


def script_text(script: str, function: str) -> str:
    """What ``python SCRIPT docs/results/runs.csv`` prints."""
    from rtmr.results.scripts import load_script

    return getattr(load_script(ROOT / script), function)(RUNS)


def write_all(root: Path, figures: bool = True) -> None:
    for _, command in PAGES:
        run(command if figures or " table " not in f" {command} " else command + " --no-figure", root)
    for page, (script, function) in SCRIPTS.items():
        (root / page).parent.mkdir(parents=True, exist_ok=True)
        (root / page).write_text(script_text(script, function))
    if figures:
        from rtmr.results.scripts import load_script

        for figure, (script, function) in SCRIPT_FIGURES.items():
            getattr(load_script(ROOT / script), function)(RUNS, root / figure)


def check() -> list[str]:
    """The pages whose regenerated text differs from the published one."""
    with tempfile.TemporaryDirectory() as tmp:
        write_all(Path(tmp), figures=False)
        return [page for page in [*(p for p, _ in PAGES), *SCRIPTS]
                if (Path(tmp) / page).read_text() != (ROOT / page).read_text()]


if __name__ == "__main__":
    import os

    os.chdir(ROOT)
    if sys.argv[1:] == ["--check"]:
        differ = check()
        print("\n".join(f"differs: {p}" for p in differ) or f"all {len(PAGES)} pages are what their commands write")
        sys.exit(1 if differ else 0)
    write_all(ROOT)
    print(f"wrote {len(PAGES) + len(SCRIPTS)} pages under docs/results/")
