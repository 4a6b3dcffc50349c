"""The reproduction pipeline end to end at the smoke preset, and the evaluate command."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from rtmr.sweep.specs import RunSpec, parse_envs, parse_methods
from rtmr.eval.runs import evaluation_path, parse_delay
from rtmr.core.validation import ConfigError

ALL = ["freeze", "avoid", "fixed-clock-10", "fixed-clock-20", "fixed-clock-40", "fixed-clock-80", "full"]


def rtmr_cli(*args, timeout=1500):
    return subprocess.run([sys.executable, "-m", "rtmr.cli", *args], capture_output=True, text=True, timeout=timeout)


@pytest.mark.slow
def test_smoke_reproduction_of_both_environments_all_methods_two_seeds_and_its_resumption(tmp_path):
    out = tmp_path / "repro"
    # First pass: stop after part of the work, as an interruption would (one env, some methods).
    first = rtmr_cli("reproduce", "--env", "warehouse", "--preset", "smoke", "--seeds", "2", "--methods",
                     "full,freeze", "--out", str(out), "--no-progress")
    assert first.returncode == 0, first.stderr[-3000:]
    done_before = {p: p.stat().st_mtime_ns for p in out.glob("*/*/seed*/checkpoints/*.msgpack")}
    assert len({p.parent.parent for p in done_before}) == 4

    full = rtmr_cli("reproduce", "--env", "both", "--preset", "smoke", "--seeds", "2", "--methods", "all",
                    "--out", str(out), "--no-progress")
    assert full.returncode == 0, full.stderr[-3000:]
    assert "4 already evaluated" in full.stdout and "24 to train" in full.stdout
    # nothing that was done is trained again
    for path, mtime in done_before.items():
        assert path.stat().st_mtime_ns == mtime
    for env in ("warehouse", "evade"):
        table = (out / env / "table.md").read_text()
        for label in ("Freeze While Planning", "Avoid Obstacles While Waiting", "Fixed Frequency (10)",
                      "Fixed Frequency (80)", "Full Method"):
            assert label in table
        assert "preset `smoke`" in table and "Seeds: freeze 0,1; avoid 0,1;" in table
        rows = (out / env / "table.csv").read_text().splitlines()
        assert len(rows) == 1 + len(ALL)
        assert all(r.split(",")[2] == "2" for r in rows[1:])
        runs = (out / env / "runs.csv").read_text().splitlines()
        assert len(runs) == 1 + 2 * len(ALL) and {r.split(",")[5] for r in runs[1:]} == {"0", "1"}
        for figure in ("metrics.png", "learning_curves.png"):
            assert (out / env / figure).stat().st_size > 10_000
    assert "### Warehouse" in (out / "tables.md").read_text() and "### Evade" in (out / "tables.md").read_text()

    again = rtmr_cli("reproduce", "--env", "both", "--preset", "smoke", "--seeds", "2", "--methods", "all",
                     "--out", str(out), "--no-progress")
    assert again.returncode == 0 and "28 already evaluated, 0 to train" in again.stdout


@pytest.mark.slow
def test_evaluate_a_smoke_checkpoint_rates_add_up_and_plans_match_the_episode_logs(tmp_path):
    run = tmp_path / "run"
    trained = rtmr_cli("train", "--env", "warehouse", "--method", "fixed-10", "--preset", "smoke", "--out", str(run),
                       "--no-progress")
    assert trained.returncode == 0, trained.stderr[-3000:]
    result = rtmr_cli("evaluate", str(run), "--episodes", "24", "--delay", "20", "--batch", "16")
    assert result.returncode == 0, result.stderr[-3000:]
    body = json.loads(evaluation_path(run, "20", 24).read_text())
    assert body["method"] == "fixed-10" and body["delay"] == "20" and body["env"] == "Warehouse-v2"
    (seed,) = body["seeds"]
    s, ep = seed["summary"], seed["episodes"]
    assert s["success_rate"] + s["collision_rate"] + s["timeout_rate"] == pytest.approx(1.0)
    assert len(ep["plans_requested"]) == 24
    assert s["plans_per_episode"] == pytest.approx(sum(ep["plans_requested"]) / 24)
    for i in range(24):
        outcomes = ep["success"][i] + ep["collision"][i] + ep["timeout"][i]
        assert outcomes == 1.0
        # fixed-10 at δ = 20: a request on step 0, then 10 steps after each arrival: every 31 steps
        assert ep["plans_requested"][i] == 1 + (ep["length"][i] - 1) // 31
        assert ep["plans_discarded"][i] == 0
    frame = tmp_path / "trained.png"
    rendered = rtmr_cli("render", "--checkpoint", str(run), "--out", str(frame), "--steps", "5", "--delay", "20")
    assert rendered.returncode == 0, rendered.stderr[-3000:]
    assert frame.stat().st_size > 5_000
    stochastic = rtmr_cli("evaluate", str(run), "--episodes", "8", "--delay", "uniform:10:30", "--batch", "8",
                          "--stochastic")
    assert stochastic.returncode == 0, stochastic.stderr[-3000:]
    sampled = json.loads(evaluation_path(run, "uniform:10:30", 8, deterministic=False).read_text())
    assert sampled["delay"] == "uniform:10:30" and sampled["deterministic"] is False
    assert not evaluation_path(run, "uniform:10:30", 8).exists()  # a sampled evaluation has its own file
    # every evaluation of the run is a row of its results table: the final one (both modes), then these two
    from rtmr.results import table

    rows = table.read(run / "runs.csv")
    assert sorted(zip(rows["delay"], rows["episodes"], rows["deterministic"])) == [
        ("20", 8, False), ("20", 8, True), ("20", 24, True), ("uniform:10:30", 8, False)]
    row = rows[(rows["episodes"] == 24)].iloc[0]
    assert (row["env"], row["method"], row["preset"], row["success_rate"]) == (
        "Warehouse-v2", "fixed-10", "smoke", s["success_rate"])


def test_bad_arguments_are_refused_with_their_names(tmp_path):
    with pytest.raises(ConfigError, match="unknown environment 'nope'"):
        parse_envs("nope")
    with pytest.raises(ConfigError, match="method"):
        parse_methods("full,sometimes")
    with pytest.raises(ConfigError, match="delay"):
        parse_delay("soon")
    with pytest.raises(ConfigError, match="delay"):
        parse_delay("0")
    assert parse_methods("all") == ALL
    assert RunSpec("evade", "full", 3).folder(Path("x")) == Path("x/evade/full/seed3")
    missing = rtmr_cli("evaluate", str(tmp_path / "no_such_run"), timeout=120)
    assert missing.returncode != 0 and "no such folder" in missing.stderr


def test_tables_only_tabulates_what_is_evaluated_and_trains_nothing(tmp_path):
    from rtmr.sweep.reproduce import reproduce

    from rtmr.testing.runs import fake_evaluation

    out = tmp_path / "partial"
    rates = {("full", 0): 0.5, ("full", 1): 0.7, ("freeze", 0): 0.25}
    for (method, seed), success in rates.items():
        fake_evaluation(out, method, seed, success, 0.0)
    reproduce(env="warehouse", preset="smoke", seeds=2, methods="full,freeze", out=str(out), tables_only=True)
    assert not list(out.glob("*/*/seed*/checkpoints"))  # nothing was trained
    runs = (out / "warehouse" / "runs.csv").read_text().splitlines()
    assert len(runs) == 1 + 3 and (out / "runs.csv").read_text() == (out / "warehouse" / "runs.csv").read_text()
    table = (out / "warehouse" / "table.md").read_text()
    assert "| Full Method | 60.00 ± " in table and "| Freeze While Planning | 25.00% |" in table
    assert "Seeds: freeze 0; full 0,1." in table
    assert "Variant" not in table and runs[1].startswith("Warehouse-v2,{},smoke,{},freeze,0,20,16,true,")
    # a folder of another configuration is refused before anything is written
    import dataclasses

    from rtmr.train.config import EnvConfig
    from rtmr.train.presets import preset

    cheap = dataclasses.replace(preset("smoke"), env=EnvConfig(plan_cost=0.05, options={"view_size": 16}))
    with pytest.raises(ConfigError, match="another configuration"):
        reproduce(env="warehouse", preset="smoke", seeds=2, methods="full,freeze", out=str(out), tables_only=True,
                  config=cheap)


def test_the_number_of_seeds_defaults_to_the_presets(tmp_path, capsys):
    from rtmr.sweep.reproduce import reproduce

    for preset, seeds in (("paper", 20), ("medium", 5), ("quick", 3)):
        reproduce(env="warehouse", preset=preset, methods="full", out=str(tmp_path / preset), tables_only=True)
        assert f"tables only: {seeds} of {seeds} runs" in capsys.readouterr().out
    reproduce(env="warehouse", preset="paper", seeds=2, methods="full", out=str(tmp_path / "two"), tables_only=True)
    assert "tables only: 2 of 2 runs" in capsys.readouterr().out


def test_a_sweep_is_its_base_config_over_the_axes_checked_before_anything_runs(tmp_path):
    import dataclasses

    from rtmr.sweep.commands import parse
    from rtmr.sweep.reproduce import reproduce
    from rtmr.sweep.specs import BOTH, Sweep
    from rtmr.train.config import EnvConfig, config_hash, to_json
    from rtmr.train.presets import preset

    command, base = parse(["--preset", "smoke", "--env", "Warehouse-v0,evade", "--plan-cost", "0.05",
                           "--options", "plan_view=ahead", "--learning-rate", "0.001", "--total-steps", "1536"])
    assert command.env == "Warehouse-v0,evade" and base.preset == "smoke"
    sweep = Sweep(base, tuple(parse_envs(command.env)))
    assert sweep.envs == ("Warehouse-v0", "Evade-v2")
    config = sweep.config(RunSpec("warehouse", "freeze", 3))
    assert (config.env.name, config.method, config.seed) == ("Warehouse-v0", "freeze", 3)
    assert config.env.plan_cost == 0.05 and config.env.options == {"plan_view": "ahead"}
    assert config.ppo.learning_rate == 0.001 and sum(s.steps for s in config.curriculum.stages) == 1536
    assert sweep.config(RunSpec("evade", "full", 0)).env.name == "Evade-v2"
    assert "ppo.learning_rate: 0.0003 -> 0.001" in sweep.settings() and Sweep(preset("smoke"), BOTH).settings() == ""
    for flag in ("--seed", "--method", "--num-seeds"):
        with pytest.raises(ConfigError, match=f"{flag} is not allowed in a sweep"):
            parse(["--preset", "smoke", flag, "1"])
    # any registered environment; two versions of one family would share its folders
    assert parse_envs("ToyMaze-v0") == ["ToyMaze-v0"] and parse_envs("both") == list(BOTH)
    with pytest.raises(ConfigError, match="unknown environment 'warehouse-v9'"):
        parse_envs("warehouse-v9")
    with pytest.raises(ConfigError, match="twice"):
        parse_envs("warehouse,Warehouse-v0")
    with pytest.raises(ConfigError, match="no setting bogus"):
        reproduce(env="warehouse", preset="smoke", methods="freeze", out=str(tmp_path / "x"),
                  config=dataclasses.replace(preset("smoke"), env=EnvConfig(options={"bogus": 1})))
    with pytest.raises(ConfigError, match="plan_view"):
        reproduce(env="warehouse", preset="smoke", methods="freeze", out=str(tmp_path / "x"),
                  config=dataclasses.replace(preset("smoke"), env=EnvConfig(options={"plan_view": "sideways"})))
    assert not (tmp_path / "x").exists()

    # A folder that holds the preset's run refuses another configuration (and the other way round).
    out = tmp_path / "repro"
    folder = RunSpec("warehouse", "freeze", 0).folder(out)
    folder.mkdir(parents=True)
    plain = Sweep(preset("smoke"), BOTH).config(RunSpec("warehouse", "freeze", 0))
    (folder / "config.json").write_text(json.dumps({"config_hash": config_hash(plain), "config": to_json(plain)}))
    ahead = dataclasses.replace(preset("smoke"), env=EnvConfig(options={"plan_view": "ahead"}))
    with pytest.raises(ConfigError, match=r"plan_view: None -> 'ahead'.*another --out"):
        reproduce(env="warehouse", preset="smoke", seeds=1, methods="freeze", out=str(out), config=ahead,
                  tables_only=True)
    with pytest.raises(ConfigError, match="Warehouse-v2' -> 'Warehouse-v0'.*another --out"):
        reproduce(env="Warehouse-v0", preset="smoke", seeds=1, methods="freeze", out=str(out), tables_only=True)
    reproduce(env="warehouse", preset="smoke", seeds=1, methods="freeze", out=str(out), tables_only=True)


@pytest.mark.slow
def test_a_variant_reproduction_trains_and_evaluates_with_its_settings(tmp_path):
    out = tmp_path / "ahead"
    args = ["reproduce", "--env", "warehouse", "--preset", "smoke", "--seeds", "1", "--methods", "freeze",
            "--out", str(out), "--no-progress"]
    result = rtmr_cli(*args, "--plan-cost", "0.05", "--options", "plan_view=ahead")
    assert result.returncode == 0, result.stderr[-3000:]
    assert "settings beyond the preset in every run: env.options.plan_view: None -> 'ahead'; env.plan_cost: 0.01 " \
           "-> 0.05" in result.stdout
    env = json.loads((out / "warehouse" / "freeze" / "seed0" / "config.json").read_text())["config"]["env"]
    assert env["plan_cost"] == 0.05 and env["options"] == {"plan_view": "ahead"}
    assert evaluation_path(out / "warehouse" / "freeze" / "seed0", "20", 16).exists()
    refused = rtmr_cli(*args)
    assert refused.returncode == 2 and "another --out" in refused.stderr
    again = rtmr_cli(*args, "--plan-cost", "0.05", "--options", "plan_view=ahead")
    assert again.returncode == 0 and "1 already evaluated, 0 to train" in again.stdout
