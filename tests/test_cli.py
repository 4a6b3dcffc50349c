import subprocess
import sys


def run(*args):
    return subprocess.run([sys.executable, "-m", "rtmr.cli", *args], capture_output=True, text=True, timeout=300)


def test_help_lists_every_subcommand():
    out = run("--help")
    assert out.returncode == 0
    for name in ("demo", "render", "curves", "train", "evaluate", "reproduce", "compare", "table", "analyze", "screen"):
        assert name in out.stdout
    # What a user reads: each subcommand's summary, not notes on how rtmr.cli wires it.
    assert "rtmr.cli" not in out.stdout and "hands" not in out.stdout


def test_demo_shows_request_wait_and_delivery():
    out = run("demo", "--delay", "2", "--steps", "4")
    assert out.returncode == 0, out.stderr
    rows = [line.split() for line in out.stdout.splitlines() if line[:2].strip().isdigit()]
    assert rows[0][1] == "Stay+plan" and rows[0][2] == "2"  # w = δ after the request
    assert rows[1][2] == "1" and rows[2][2] == "0"  # counts down, then the plan arrives
    assert int(rows[1][5]) == 0 and int(rows[2][5]) > 0  # plan waypoints: none, then the plan


def test_a_bad_flag_is_named():
    out = run("train", "--preset", "enormous")
    assert out.returncode != 0 and "enormous" in out.stderr


import pytest


@pytest.mark.parametrize(
    "args, named",
    [
        (("evaluate", "/no/such/dir"), "run_dir"),
        (("evaluate", "RUN", "--delay", "-3"), "delay='-3'"),
        (("render", "--env", "nope"), "nope"),
        (("reproduce", "--methods", "bogus", "--out", "OUT"), "bogus"),
        (("train", "--env", "warehouse", "--num-envs", "0", "--out", "OUT"), "num_envs=0"),
        (("compare", "RUN", "--against", "full", "--out", "OUT"), "nor a folder that holds an evaluated run"),
        (("table", "RUN", "--out", "OUT"), "nor a folder that holds an evaluated run"),
        (("compare", "RUN", "--vs", "seed=1", "--out", "OUT"), "vs='seed=1' is not allowed"),
        (("reproduce", "--seed", "3", "--out", "OUT"), "--seed is not allowed in a sweep"),
        (("screen", "nope"), "unknown environment 'nope'"),
        (("screen", "warehouse", "--standins", "sometimes"), "standins='sometimes'"),
        (("render", "--options", "bogus=1", "--out", "OUT.gif"), "bogus"),
        (("curves", "RUN", "--out", "OUT.png"), "hold no in-training evaluation of 'success_rate'"),
        (("curves", "NOPE", "--out", "OUT.png"), "no such run folder"),
        (("curves", "RUN", "RUN", "--labels", "a", "--out", "OUT.png"), "one label per run"),
        (("curves", "RUN", "--collapse", "-0.5", "--out", "OUT.png"), "collapse=-0.5 is not allowed"),
    ],
)
def test_every_subcommand_reports_a_bad_value_by_name_with_exit_2_and_writes_nothing(tmp_path, args, named):
    (tmp_path / "RUN").mkdir()
    out = subprocess.run([sys.executable, "-m", "rtmr.cli", *args], capture_output=True, text=True, timeout=300,
                         cwd=tmp_path)
    assert out.returncode == 2, out.stderr
    assert out.stderr.startswith(f"rtmr {args[0]}: error: ") and named in out.stderr, out.stderr
    assert "Traceback" not in out.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["RUN"] and not any((tmp_path / "RUN").iterdir())
