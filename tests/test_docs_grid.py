"""The reward grid's script (docs/results/rewards/grid.py) pairs cells by seed from the results
table and refuses rows that disagree, so the published grid says what its runs say; the world
screens' pages (docs/results/worlds/grid/) are what their rule makes of their measurements."""

import pathlib

import pytest

from rtmr.core.validation import ConfigError
from rtmr.results.scripts import load_script
from rtmr.testing.runs import results_row, write_results

ROOT = pathlib.Path(__file__).resolve().parents[1]


def grid_module():
    return load_script(ROOT / "docs" / "results" / "rewards" / "grid.py", "grid")


def row(env, options, method, seed, success, plans):
    return results_row(method, seed, success, plans=plans, env=env, options=options, episodes=2048)


def row_of(out: str, rp: str, refund: str, method: str) -> list[str]:
    for line in out.splitlines():
        cells = [c.strip() for c in line.strip("|").split("|")]
        if cells[:3] == [rp, refund, method]:
            return cells
    raise AssertionError(f"no row {rp} {refund} {method} in\n{out}")


def test_paired_difference_and_missing_cell(tmp_path):
    cheap = '{"plan_cost": 0.05}'
    rows = ([row("Warehouse-v1", "{}", "freeze", s, 0.90, 1.0) for s in range(3)]
            + [row("Warehouse-v1", "{}", "full", s, 0.90 + 0.01 * s, 2.0) for s in range(3)]
            + [row("Warehouse-v2", cheap, "freeze", 0, 0.95, 1.0), row("Warehouse-v2", cheap, "freeze", 1, 0.96, 1.1),
               row("Warehouse-v2", cheap, "freeze", 2, 0.94, 0.9), row("Warehouse-v2", cheap, "freeze", 3, 0.0, 0.0)])
    out = grid_module().grid(str(write_results(tmp_path / "runs.csv", rows)))
    freeze = row_of(out, "0.05", "1.0", "freeze")
    assert freeze[3] == "0,1,2"  # the grid's seeds only
    assert freeze[4].startswith("95.0 ± ")
    # success − base per seed: +5, +6, +4 points → +5.0, interval leaves out 0
    assert freeze[8].startswith("**+5.0 ± ")
    # plans − base: 0, +0.1, −0.1 → 0.00, inside the noise (not bold)
    assert freeze[9].startswith("+0.00 ± ") and "**" not in freeze[9]
    assert row_of(out, "0.05", "1.0", "full")[3] == "not run"


def test_conflicting_rows_and_a_missing_table_are_refused(tmp_path):
    a = write_results(tmp_path / "a.csv", [row("Warehouse-v1", "{}", "freeze", 0, 0.95, 1.0)])
    text = a.read_text().splitlines()
    (tmp_path / "b.csv").write_text("\n".join([*text, text[1].replace("0.95,", "0.94,").replace(",0.05", ",0.06")]))
    with pytest.raises(ConfigError, match="disagree on success_rate"):
        grid_module().grid(str(tmp_path / "b.csv"))
    with pytest.raises(ConfigError, match="no such file"):
        grid_module().grid(str(tmp_path / "missing.csv"))


@pytest.mark.parametrize("family", ["warehouse", "evade", "glide", "warehouse-paper", "warehouse-aisles",
                                    "warehouse-lanes"])
def test_a_published_grid_screen_page_is_what_its_rule_makes_of_its_measurements(family):
    import json

    folder = ROOT / "docs" / "results" / "worlds"
    screen = load_script(folder / "grid_screen.py", "grid_screen")
    saved = json.loads((folder / "grid" / f"{family}.json").read_text())
    assert len(saved["worlds"]) == len(screen.cells(family))  # every world of the written grid was screened
    assert (folder / "grid" / f"{family}.md").read_text() == screen.render(family, saved)


def test_glide_v1_is_the_world_the_screen_chose():
    from rtmr.versions import VERSIONS

    compare = load_script(ROOT / "docs" / "results" / "glide" / "compare.py", "glide_compare")
    assert compare.world() == VERSIONS[compare.ENV] == {"view_size": 16, "num_obstacles": 10, "obstacle_clearance": 8.0}


@pytest.mark.parametrize("lever", ["initial-plan", "entropy"])
def test_a_plan_bit_levers_verdict_applies_both_parts_of_its_rule(tmp_path, lever):
    import json

    ab = load_script(ROOT / "docs" / "results" / "glide" / "plan_bit.py", "glide_plan_bit")
    base = {"eval.deterministic": True, "eval.final_episodes": 2048}
    change = ab.LEVERS[lever]
    variant = json.dumps({**base, change.key: change.value}, sort_keys=True)
    other = next(c for name, c in ab.LEVERS.items() if name != lever)  # another lever's rows are not this one's

    def rows(plans, timeouts):
        return [results_row("freeze", s, 0.9 - t, timeout=t, plans=p, env="Glide-v1", preset="quick",
                            episodes=2048, training=variant) for s, (p, t) in enumerate(zip(plans, timeouts))]

    default = [results_row("freeze", s, 0.25, timeout=0.7, plans=0.0, env="Glide-v1", preset="quick",
                           episodes=2048, training=json.dumps(base, sort_keys=True)) for s in range(3)]
    others = [results_row("freeze", s, 0.9, plans=3.0, env="Glide-v1", preset="quick", episodes=2048,
                          training=json.dumps({**base, other.key: other.value}, sort_keys=True)) for s in range(3)]
    held = ab.verdict(str(write_results(tmp_path / "a.csv", default + rows([2.0, 1.5, 1.0], [0.02, 0.04, 0.06]))), lever)
    assert held.splitlines()[1] == "0 | 0.00, 70.0 % | 2.00, 2.0 %" and held.endswith("the variant holds the plan bit")
    one_seed_collapses = ab.verdict(str(write_results(tmp_path / "b.csv", default + rows([2.0, 0.9, 1.2], [0.0] * 3))), lever)
    assert "part 1 (every seed >= 1.0 plans): fails" in one_seed_collapses and one_seed_collapses.endswith("does not hold the plan bit")
    timing_out = ab.verdict(str(write_results(tmp_path / "c.csv", default + rows([2.0] * 3, [0.05, 0.06, 0.07]))), lever)
    assert "part 2 (mean time-outs 6.0 % <= 5 %): fails" in timing_out
    assert ab.verdict(str(write_results(tmp_path / "d.csv", default + others + rows([2.0], [0.0]))), lever).startswith("1 of 3 seeds")


def test_confirm_stops_a_world_at_a_clear_seed_0_failure_and_passes_its_preset_to_every_run(monkeypatch):
    confirm = load_script(ROOT / "docs" / "results" / "worlds" / "confirm.py", "worlds_confirm")
    commands = []
    monkeypatch.setattr(confirm.subprocess, "run", lambda command, check: commands.append(command))
    # A learned Freeze that collides as the paper's but times out in 30 % of episodes: part 4 fails by 25 points.
    monkeypatch.setattr(confirm, "means", lambda out, seeds: {"freeze": {"success": 45.0, "collision": 25.0,
                                                                          "timeout": 30.0, "plans": 1.0}})
    monkeypatch.setattr("sys.argv", ["confirm.py", "Warehouse-v2", "out", "--options", "view_size=8",
                                     "--preset", "paper", "--initial-plan-probability", "0.05"])
    assert confirm.main() == 1
    assert commands == [["rtmr", "reproduce", "--env", "Warehouse-v2", "--preset", "paper", "--methods", "freeze",
                         "--seeds", "1", "--out", "out", "--initial-plan-probability", "0.05",
                         "--options", "view_size=8"]]
    # Another order: Fixed (20) first, failing part 3 by 19 points, ends the world before Freeze runs.
    commands.clear()
    monkeypatch.setattr(confirm, "means", lambda out, seeds: {"fixed-clock-20": {"success": 61.0, "collision": 38.0,
                                                                                  "timeout": 1.0, "plans": 4.3}})
    monkeypatch.setattr("sys.argv", ["confirm.py", "Warehouse-v2", "out", "--order", "fixed-clock-20", "freeze", "avoid"])
    assert confirm.main() == 1
    assert [command[command.index("--methods") + 1] for command in commands] == ["fixed-clock-20"]
    monkeypatch.setattr("sys.argv", ["confirm.py", "Warehouse-v2", "out", "--order", "freeze", "freeze", "avoid"])
    with pytest.raises(SystemExit):
        confirm.main()
    judged = confirm.parts({"freeze": {"success": 70.0, "collision": 30.0, "timeout": 0.0},
                            "avoid": {"success": 75.0, "collision": 24.0, "timeout": 1.0},
                            "fixed-clock-20": {"success": 96.5, "collision": 3.0, "timeout": 0.5}})
    assert [ok for ok, _ in judged.values()] == [True, True, False, True, True, True]
    assert judged["3 Fixed (20) succeeds in 80-95 %"] == (False, 1.5)


def test_the_paper_scale_rule_judges_the_freeze_stand_in_with_its_paper_scale_bias_and_only_shows_safe_freeze():
    screen = load_script(ROOT / "docs" / "results" / "worlds" / "grid_screen.py", "grid_screen")
    assert screen.standins("warehouse-paper") == ["freeze", "safe-freeze", "avoid", "fixed-clock-20", "no-obstacles"]
    assert screen.standins("warehouse") == screen.STANDINS

    def world(freeze_collision, safe_collision):
        rates = {"success": 0.0, "collision": 0.0, "collision_waiting": 0.0, "timeout": 0.0, "plans": 2.5}
        return {"freeze": {**rates, "success": 1 - freeze_collision, "collision": freeze_collision},
                "safe-freeze": {**rates, "success": 1 - safe_collision, "collision": safe_collision},
                "avoid": {**rates, "success": 0.85, "collision": freeze_collision - 0.08},
                "fixed-clock-20": {**rates, "success": 0.9, "collision": 0.1}, "no-obstacles": {**rates, "success": 1.0}}

    # A Freeze stand-in hit in 30 % passes S2 at the paper's scale (>= 29.8 %), whatever safe-freeze does;
    # at 28 % it fails there, though it would pass the medium rule (>= 20.4 %).
    assert screen.judge("warehouse-paper", world(0.30, 0.01))["shortlisted"]
    assert not screen.judge("warehouse-paper", world(0.28, 0.40))["parts"]["S2"]
    assert screen.judge("warehouse", world(0.28, 0.40))["parts"]["S2"]


def test_the_sight_page_picks_rows_by_its_rule_and_adopts_the_dodge_nearer_the_learned_runs(tmp_path):
    sight = load_script(ROOT / "docs" / "results" / "worlds" / "sight.py", "worlds_sight")
    aisle = sight.WORLDS[0]
    rows = [results_row("freeze", 0, 0.44, 0.02, env="Warehouse-v1", options=aisle, preset="paper"),
            results_row("fixed-clock-20", 0, 0.61, 0.01, env="Warehouse-v1", options=aisle, preset="paper"),
            results_row("freeze", 1, 0.50, 0.0, env="Warehouse-v1", options=aisle, preset="paper"),  # seed 1
            results_row("freeze", 0, 0.44, 0.02, env="Warehouse-v2", options=aisle, preset="paper"),  # the refund
            results_row("freeze", 0, 0.44, 0.02, env="Warehouse-v1", options='{"view_size": 4}', preset="paper"),
            results_row("freeze", 0, 0.44, 0.02, env="Warehouse-v1", preset="paper",  # world 2: not the rule's
                        options='{"aisle_width": 12, "obstacle_clearance": 8, "robot_routes": "floor", "view_size": 6}'),
            results_row("full", 0, 0.44, 0.02, env="Warehouse-v1", options=aisle, preset="paper")]
    picked = sight.learned_rows(write_results(tmp_path / "runs.csv", rows))
    assert list(picked["method"]) == ["freeze", "fixed-clock-20"]

    def standin(success, collision):
        return {"success": success, "collision": collision, "timeout": 1 - success - collision}

    # The state's dodge 14 and 16 points safer than the learner; the view's 2 points off each way.
    saved = {"episodes": 8, "worlds": {aisle: {
        "state": {"freeze": standin(0.58, 0.40), "fixed-clock-20": standin(0.77, 0.22)},
        "view": {"freeze": standin(0.46, 0.52), "fixed-clock-20": standin(0.59, 0.40)}}}}
    gap = sight.differences(picked, saved)
    assert gap["state"] == pytest.approx(15.0) and gap["view"] == pytest.approx(2.0)
    page = sight.render(picked, saved)
    assert "| Freeze While Planning | 44.0 / 54.0 / 2.0 | 58.0 / 40.0 / 2.0 (+14.0, -14.0) |" in page
    assert page.rstrip().endswith("the view-limited dodge becomes the screen's default.")
    saved["worlds"][aisle]["view"] = saved["worlds"][aisle]["state"] | {"freeze": standin(0.20, 0.78)}
    assert sight.render(picked, saved).rstrip().endswith("keeps the dodge that reads the state.")


def test_the_published_sight_page_is_what_its_rule_makes_of_runs_csv_and_its_stand_ins():
    import json

    folder = ROOT / "docs" / "results" / "worlds"
    sight = load_script(folder / "sight.py", "worlds_sight")
    saved = json.loads((folder / "sight.json").read_text())
    rows = sight.learned_rows()
    assert (folder / "sight.md").read_text() == sight.render(rows, saved)
    # The dodge that reads the state is the grid screen's: the same numbers on the same episodes.
    grid = json.loads((folder / "grid" / "warehouse-aisles.json").read_text())
    world = {"aisle_width": 12, "obstacle_clearance": 16.0, "robot_routes": "floor", "start_distance": 48.0, "view_size": 4}
    state = saved["worlds"]['{"aisle_width": 12, "robot_routes": "floor", "view_size": 4}']["state"]
    for method in ("freeze", "avoid", "fixed-clock-20"):
        assert state[method]["success"] == grid["worlds"][json.dumps(world, sort_keys=True)][method]["success"]


def test_the_shortlist_page_judges_each_paper_scale_world_by_the_criterion_and_draws_it(tmp_path):
    shortlist = load_script(ROOT / "docs" / "results" / "worlds" / "shortlist.py", "worlds_shortlist")
    world3 = '{"aisle_width": 12, "robot_routes": "floor", "view_size": 4}'
    assert shortlist.worlds()[world3] == "3"

    def run(method, success, timeout, **columns):
        return results_row(method, success=success, timeout=timeout,
                           **({"env": "Warehouse-v1", "options": world3, "preset": "paper", "episodes": 2048} | columns))

    rows = [run("freeze", 0.44, 0.02), run("avoid", 0.55, 0.01), run("fixed-clock-20", 0.61, 0.01),
            run("freeze", 0.60, 0.14, env="Warehouse-v2"),  # the refund: another row of the table
            run("freeze", 0.10, 0.0, seed=1), run("freeze", 0.10, 0.0, preset="medium"),  # not seed 0 / paper
            run("full", 0.10, 0.0), run("freeze", 0.10, 0.0, options='{"view_size": 5}'),  # not a shortlisted world
            run("freeze", 0.10, 0.0, env="Warehouse-v0"), run("freeze", 0.10, 0.0, episodes=16)]
    path = write_results(tmp_path / "runs.csv", rows)
    judged = shortlist.judged(path)
    assert [(w["env"], w["name"], sorted(w["rates"])) for w in judged] == [
        ("Warehouse-v2", "3", ["freeze"]), ("Warehouse-v1", "3", ["avoid", "fixed-clock-20", "freeze"])]
    refund, plain = judged
    assert refund["rates"]["freeze"]["timeout"] == pytest.approx(14.0)
    assert not refund["parts"]["4 freeze times out <= 5 %"][0]  # 9 points over
    assert plain["parts"]["3 Fixed (20) succeeds in 80-95 %"] == (False, pytest.approx(19.0))
    assert all(ok for name, (ok, _) in plain["parts"].items() if not name.startswith("3"))
    page = shortlist.table(path)
    assert "| 3 | `aisle_width=12` `robot_routes=floor` `view_size=4` | with the collision refund" in page
    assert page.count("not trained") == 2 and "| 4 (Freeze) by 9.0 |" in page and "| 3 by 19.0 |" in page
    shortlist.figure(path, tmp_path / "shortlist.png")
    assert (tmp_path / "shortlist.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_lane_rule_moves_each_threshold_by_its_methods_published_4_pixel_bias():
    import json

    screen = load_script(ROOT / "docs" / "results" / "worlds" / "grid_screen.py", "grid_screen")
    shortlist = load_script(ROOT / "docs" / "results" / "worlds" / "shortlist.py", "worlds_shortlist")
    grid = json.loads((ROOT / "docs" / "results" / "worlds" / "grid" / "warehouse-aisles.json").read_text())["worlds"]
    bias: dict[str, list[dict]] = {}  # method -> learned − stand-in, points, per run
    for w in shortlist.judged(ROOT / "docs" / "results" / "runs.csv"):
        options = json.loads(w["options"])
        if w["env"] != "Warehouse-v1" or options.get("view_size") != 4 or options.get("aisle_width") != 12:
            continue  # the rule's biases: the 12-unit aisle worlds at 4 pixels (worlds 3 and 1), not the lane worlds
        cell = {"obstacle_clearance": 16.0, "start_distance": 48.0} | {k: float(v) if k == "obstacle_clearance" else v
                                                                        for k, v in options.items()}
        standin = grid[screen.key(cell)]
        for m, r in w["rates"].items():
            bias.setdefault(m, []).append({k: r[k] - 100 * standin[m][k] for k in ("success", "collision", "timeout")})
    assert {m: len(b) for m, b in bias.items()} == {"freeze": 1, "avoid": 1, "fixed-clock-20": 2}  # worlds 3 and 1

    def mean(m, k):
        return sum(b[k] for b in bias[m]) / len(bias[m])

    rule = screen.RULES["warehouse-lanes"]
    assert rule["freeze_collision"] == pytest.approx(20 - mean("freeze", "collision"), abs=0.05)
    assert rule["freeze_success"] == pytest.approx(80 - mean("freeze", "success"), abs=0.05)
    assert rule["avoid_minus_freeze"] == pytest.approx(mean("freeze", "collision") - mean("avoid", "collision"), abs=0.05)
    assert rule["fixed_success"] == pytest.approx((80 - mean("fixed-clock-20", "success"),
                                                   95 - mean("fixed-clock-20", "success")), abs=0.05)
    assert rule["timeout"] == pytest.approx({m: 5 - mean(m, "timeout") for m in bias}, abs=0.05)
    assert rule["anchor"]["freeze_collision"][0] == pytest.approx(-mean("freeze", "collision"), abs=0.05)
    assert rule["anchor"]["fixed_success"][0] == pytest.approx(-mean("fixed-clock-20", "success"), abs=0.05)

    # Time-outs are judged per method: Avoid may time out in 10 %, Fixed (20) not in 7 %.
    rates = {"collision_waiting": 0.0, "plans": 2.5}
    world = {"freeze": {**rates, "success": 0.6, "collision": 0.35, "timeout": 0.05},
             "avoid": {**rates, "success": 0.6, "collision": 0.30, "timeout": 0.10},
             "fixed-clock-20": {**rates, "success": 0.97, "collision": 0.02, "timeout": 0.01},
             "no-obstacles": {**rates, "success": 1.0, "collision": 0.0, "timeout": 0.0}}
    assert screen.judge("warehouse-lanes", world)["shortlisted"]
    world["fixed-clock-20"] |= {"success": 0.90, "timeout": 0.07}
    assert screen.judge("warehouse-lanes", world)["parts"] == {"S1": True, "S2": True, "S3": True, "S4": False, "S5": False}
