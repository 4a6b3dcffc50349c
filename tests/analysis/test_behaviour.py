"""``rtmr analyze`` on a smoke run: the records come from the evaluation path, add up to the
wrapper's counters, carry the policy's own request probability, and the figures are written."""

import json
import subprocess
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from PIL import Image

import rtmr
from rtmr.analysis import records as behaviour
from rtmr.eval.evaluate import EVAL_SEED, evaluate
from rtmr.train import policy as policy_lib
from rtmr.train import distribution
from rtmr.train.methods import parse_method

EPISODES = 12


def rtmr_cli(*args, timeout=1500):
    return subprocess.run([sys.executable, "-m", "rtmr.cli", *args], capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("analysis") / "smoke-full"
    trained = rtmr_cli("train", "--env", "warehouse", "--preset", "smoke", "--out", str(out), "--no-progress",
                       "--no-tensorboard")
    assert trained.returncode == 0, trained.stderr[-3000:]
    return out


@pytest.fixture(scope="module")
def loaded(run):
    loaded = policy_lib.load_policy(run)
    env, params = policy_lib.make_env(loaded.config)
    return loaded, env, params


def first_observations(env, params, n):
    """The evaluation's start states and observations of episodes 0 .. n-1."""
    reset_root = jax.random.split(jax.random.key(EVAL_SEED), 3)[0]
    keys = jax.vmap(lambda i: jax.random.fold_in(reset_root, i))(jnp.arange(n))
    states = jax.vmap(env.init, in_axes=(0, None))(keys, params)
    return states, jax.vmap(env.observe, in_axes=(0, None))(states, params)


# --- pure helpers ---------------------------------------------------------------------------


def test_plan_sources_follow_the_latest_request_before_each_delivery():
    #              t: 0  1  2  3  4  5  6  7  8
    request = np.array([1, 0, 1, 0, 0, 0, 1, 0, 0], bool)
    deliver = np.array([0, 0, 0, 0, 1, 0, 0, 0, 1], bool)
    # the plan delivered on step 4 was requested on step 2 (step 0's was discarded) and is p_5..p_8
    assert behaviour.plan_sources(request, deliver).tolist() == [-1, -1, -1, -1, -1, 2, 2, 2, 2]


def test_collisions_while_a_plan_is_in_progress_are_told_apart_by_the_last_steps_wait():
    # three episodes: a collision while waiting (w = 7 on its last step), a collision after the
    # plan arrived (w = 0), a success while waiting; summarise reads only each episode's last step.
    # Episode 0 first requests at t = 2, episode 1 at t = 0, episode 2 never.
    episode = np.array([0, 0, 0, 1, 1, 2, 2])
    wait = np.array([0, 8, 7, 3, 0, 2, 1])
    zeros = np.zeros(len(episode), np.int64)
    request = np.array([0, 0, 1, 1, 0, 0, 0])
    steps = {"episode": episode, "t": np.array([0, 1, 2, 0, 1, 0, 1]), "wait": wait, "request": request,
             "has_plan": zeros, "plan_age": zeros, "goal_moved": np.full(len(episode), np.nan),
             "plan_blocked": np.full(len(episode), np.nan), "p_request": np.zeros(len(episode)),
             "policy_request": zeros, "control": zeros, "agent_x": zeros, "agent_y": zeros, "deliver": zeros,
             "discard": zeros, "goal_in_view": zeros,
             "outcome": np.array(["collision"] * 3 + ["collision"] * 2 + ["success"] * 2)}
    episodes = {"episode": np.arange(3), "outcome": np.array(["collision", "collision", "success"]),
                "length": np.array([3, 2, 2]), **{k: np.zeros(3) for k in (
                    "plans_requested", "plans_delivered", "plans_discarded", "plans_in_flight")}}
    summary = behaviour.summarise_behaviour(behaviour.Behaviour({}, steps, episodes))
    assert summary["collision_rate"] == pytest.approx(2 / 3)
    assert summary["collision_while_waiting_rate"] == pytest.approx(1 / 3)
    assert summary["no_request_share"] == pytest.approx(1 / 3)
    assert summary["first_request_t"] == pytest.approx(1.0)  # the median of t = 2 and t = 0


def test_timeouts_tell_lost_from_stuck_by_the_goal_seen_and_the_last_request():
    # four episodes: a time-out that saw its goal and last asked at t = 3; a time-out that never saw
    # it and last asked at t = 0; a time-out that never asked; a success that saw its goal (not counted)
    episode = np.repeat(np.arange(4), 4)
    t = np.tile(np.arange(4), 4)
    request = np.array([1, 0, 0, 1,  1, 0, 0, 0,  0, 0, 0, 0,  1, 0, 0, 0])
    goal_in_view = np.array([0, 1, 0, 0,  0, 0, 0, 0,  0, 0, 0, 0,  0, 0, 1, 1])
    zeros = np.zeros(len(episode), np.int64)
    outcome = np.array(["timeout"] * 3 + ["success"])
    steps = {"episode": episode, "t": t, "wait": zeros, "request": request, "has_plan": zeros,
             "plan_age": zeros, "goal_moved": np.full(len(episode), np.nan),
             "plan_blocked": np.full(len(episode), np.nan), "p_request": np.zeros(len(episode)),
             "policy_request": zeros, "control": zeros, "agent_x": t, "agent_y": zeros, "deliver": zeros,
             "discard": zeros, "goal_in_view": goal_in_view, "outcome": outcome[episode]}
    episodes = {"episode": np.arange(4), "outcome": outcome, "length": np.full(4, 4), **{k: np.zeros(4) for k in (
        "plans_requested", "plans_delivered", "plans_discarded", "plans_in_flight")}}
    summary = behaviour.summarise_behaviour(behaviour.Behaviour({}, steps, episodes))
    assert summary["timeout_goal_seen_share"] == pytest.approx(1 / 3)
    assert summary["timeout_last_request_t"] == pytest.approx(1.5)  # the median of t = 3 and t = 0
    assert summary["timeout_no_request_share"] == pytest.approx(1 / 3)  # the third never asked
    assert "| 33% | 2 | 33% |" in behaviour.markdown_table([{**summary, "method": "freeze", "deterministic": True,
                                                         "run": "r"}])
    no_timeouts = {**episodes, "outcome": np.array(["success"] * 4)}
    summary = behaviour.summarise_behaviour(behaviour.Behaviour({}, steps, no_timeouts))
    assert np.isnan(summary["timeout_goal_seen_share"]) and np.isnan(summary["timeout_last_request_t"])


def test_a_timeout_that_paces_at_an_old_plans_end_shows_a_small_span_an_old_plan_and_its_p_request():
    # three episodes of 6 steps: a time-out pacing between x = 10 and 12 under a plan 40 steps old;
    # a time-out walking from x = 0 to 10 (span 10) under a plan 2 steps old; a success far away
    # (not counted). Spans, ages and P(request) are read over the time-outs' last 50 steps
    episode = np.repeat(np.arange(3), 6)
    t = np.tile(np.arange(6), 3)
    x = np.r_[[10, 12, 10, 12, 10, 12], [0, 2, 4, 6, 8, 10], [0, 50, 100, 0, 50, 100]]
    plan_age = np.r_[np.arange(35, 41), [0, 0, 0, 0, 1, 2], np.zeros(6)]
    p_request = np.r_[np.full(6, 0.02), np.full(6, 0.04), np.ones(6)]
    zeros = np.zeros(len(episode), np.int64)
    outcome = np.array(["timeout", "timeout", "success"])
    steps = {"episode": episode, "t": t, "wait": zeros, "request": zeros, "has_plan": zeros + 1,
             "plan_age": plan_age, "goal_moved": np.r_[np.full(6, 30.0), np.full(6, 4.0), np.zeros(6)],
             "plan_blocked": np.zeros(len(episode)),
             "p_request": p_request, "policy_request": zeros, "control": zeros, "agent_x": x, "agent_y": zeros,
             "deliver": zeros, "discard": zeros, "goal_in_view": zeros, "outcome": outcome[episode]}
    episodes = {"episode": np.arange(3), "outcome": outcome, "length": np.full(3, 6), **{k: np.zeros(3) for k in (
        "plans_requested", "plans_delivered", "plans_discarded", "plans_in_flight")}}
    summary = behaviour.summarise_behaviour(behaviour.Behaviour({}, steps, episodes))
    assert summary["timeout_span"] == pytest.approx(6.0)  # the median of 2 and 10
    assert summary["timeout_plan_age"] == pytest.approx(21.0)  # the median of 40 and 2
    assert summary["timeout_goal_moved"] == pytest.approx(17.0)  # the median of 30 and 4
    assert summary["timeout_p_request"] == pytest.approx(0.03)
    assert summary["timeout_still_share"] == 0.0  # pacing is not standing still
    no_timeouts = {**episodes, "outcome": np.array(["success"] * 3)}
    summary = behaviour.summarise_behaviour(behaviour.Behaviour({}, {**steps, "outcome": np.full(18, "success")},
                                                                no_timeouts))
    assert np.isnan(summary["timeout_span"]) and np.isnan(summary["timeout_plan_age"])
    assert np.isnan(summary["timeout_goal_moved"])


def test_distance_to_a_plan_is_to_its_polyline_and_nan_without_one():
    waypoints = jnp.array([[0, 0], [10, 0], [10, 10], [99, 99]], jnp.float32)
    d = behaviour.point_polyline_distance(jnp.array([5, 3]), waypoints, jnp.int32(3))
    assert float(d) == pytest.approx(3.0)
    d = behaviour.point_polyline_distance(jnp.array([13, 10]), waypoints, jnp.int32(3))
    assert float(d) == pytest.approx(3.0)  # beyond the end: to the last valid waypoint, not to (99, 99)
    assert float(behaviour.point_polyline_distance(jnp.array([3, 4]), waypoints, jnp.int32(1))) == pytest.approx(5.0)
    assert np.isnan(float(behaviour.point_polyline_distance(jnp.array([3, 4]), waypoints, jnp.int32(0))))


def test_blocked_fraction_counts_only_the_remaining_waypoints():
    env, _ = rtmr.make("Warehouse-v0", delay=2)
    world = env.env
    waypoints = jnp.array([[10, 10], [12, 10], [14, 10], [16, 10], [0, 0]], jnp.float32)
    assert world.obstacle_size == 2  # a 4 x 4 robot: the agent's square overlaps it within 4 units
    obstacle = jnp.array([[16, 10]], jnp.int32)  # blocks waypoints 2 (2 units off) and 3 (on it)
    # the agent is nearest waypoint 1: the remaining path is waypoints 1, 2, 3 (the 5th is padding)
    f = behaviour.plan_blocked_fraction(world, jnp.array([12, 11]), waypoints, jnp.int32(4), obstacle)
    assert float(f) == pytest.approx(2 / 3)
    f = behaviour.plan_blocked_fraction(world, jnp.array([17, 10]), waypoints, jnp.int32(4), obstacle)
    assert float(f) == pytest.approx(1.0)  # only waypoint 3 remains
    empty = behaviour.plan_blocked_fraction(world, jnp.array([12, 11]), waypoints, jnp.int32(0), obstacle)
    assert np.isnan(float(empty))


def test_glide_counts_a_waypoint_blocked_within_disk_contact_and_draws_its_border_as_walls():
    env, _ = rtmr.make("Glide-v0", delay=2)
    world = env.env
    points = jnp.array([[50.0, 50.0], [57.9, 50.0], [58.1, 50.0], [50.0, 42.5]], jnp.float32)
    disk = jnp.array([[50.0, 50.0]], jnp.float32)
    # contact is agent_radius 2 + obstacle_radius 6 = 8 units, whatever the bearing
    assert behaviour.waypoints_blocked(world, points, disk).tolist() == [True, True, False, True]
    walls = behaviour.wall_grid(world)
    assert walls.shape == (80, 80) and walls[0].all() and walls[:, -1].all() and not walls[1:-1, 1:-1].any()
    from rtmr.core.validation import ConfigError

    with pytest.raises(ConfigError, match="analysis needs a gridworld .* or Glide"):
        behaviour.analysable(rtmr.make("ToyMaze-v0", delay=2)[0].env)


@pytest.mark.slow
def test_a_glide_run_is_analysed_with_float_positions(tmp_path):
    run = tmp_path / "glide"
    trained = rtmr_cli("train", "--env", "glide", "--preset", "smoke", "--out", str(run), "--no-progress",
                       "--no-tensorboard")
    assert trained.returncode == 0, trained.stderr[-3000:]
    out = tmp_path / "out"
    result = rtmr_cli("analyze", str(run), "--episodes", "4", "--batch", "4", "--out", str(out), "--timelines", "1")
    assert result.returncode == 0, result.stderr[-3000:]
    summary = json.loads((out / "summary.json").read_text())[0]
    assert all(summary["counters_agree"].values()) and summary["env"] == "Glide-v1"
    steps = behaviour.read_table(next(out.glob("steps-*.csv.gz")))
    assert not np.allclose(steps["agent_x"], np.round(steps["agent_x"]))  # a point mass: not on a lattice
    assert (out / "timeouts.png").exists()


# --- on the smoke run -----------------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("deterministic", [False, True])
def test_records_add_up_to_the_wrapper_counters_and_to_the_evaluator(loaded, deterministic):
    policy, env, params = loaded
    records = behaviour.collect(env, params, policy, EPISODES, deterministic, batch=8)
    assert all(behaviour.check_counters(records).values()), behaviour.check_counters(records)
    s, ep = records.steps, records.episodes
    n = np.bincount(s["episode"], minlength=EPISODES)
    assert n.tolist() == ep["length"].tolist()
    assert (s["t"] == np.concatenate([np.arange(k) for k in n])).all()  # every step of every episode, in order
    # the same episodes as rtmr evaluate: the records come from its rollout, not a copy of it
    evaluated = evaluate(env, params, policy_lib.make_act(policy, env, deterministic), episodes=EPISODES, batch=8)["episodes"]
    for key in ("plans_requested", "plans_delivered", "plans_discarded", "length"):
        assert ep[key].tolist() == [int(v) for v in evaluated[key]], key
    outcome = np.where(np.asarray(evaluated["collision"]) > 0, "collision",
                       np.where(np.asarray(evaluated["success"]) > 0, "success", "timeout"))
    assert ep["outcome"].tolist() == outcome.tolist()
    # the request bit, the discard flag and w agree with each other step by step
    assert ((s["discard"] == 1) == ((s["request"] == 1) & (s["wait"] > 0))).all()
    waiting_next = np.r_[s["wait"][1:], 0]
    same = np.r_[s["episode"][1:] == s["episode"][:-1], False]
    assert (waiting_next[same & s["request"].astype(bool)] == 20).all()  # δ = 20 after every request
    # a plan exists exactly from the step after a delivery; its distance and staleness are defined then
    assert (np.isnan(s["plan_distance"]) == ~s["has_plan"].astype(bool)).all()
    assert (np.isnan(s["goal_moved"]) == ~s["has_plan"].astype(bool)).all()
    assert ((s["obstacle_distance"] >= 0) & np.isfinite(s["obstacle_distance"])).all()


@pytest.mark.slow
@pytest.mark.parametrize("deterministic", [False, True])
def test_request_probability_is_the_policy_marginal(loaded, deterministic):
    policy, env, params = loaded
    records = behaviour.collect(env, params, policy, EPISODES, deterministic, batch=8)
    s = records.steps
    p = s["p_request"]
    assert ((p >= 0) & (p <= 1)).all()
    # on the first step, recompute from the policy's logits at the evaluation's start observations
    _, obs = first_observations(env, params, EPISODES)
    logits = policy.policy_apply.logits(policy.policy_apply.params, obs)
    marginal = np.asarray(jax.nn.softmax(logits, -1)[:, 5:].sum(-1))
    first = s["t"] == 0
    np.testing.assert_allclose(p[first], marginal, rtol=1e-5, atol=1e-6)
    if deterministic:
        # full executes the joint mode; its plan bit is the request (not P > 1/2 of the marginal)
        assert (s["request"][first] == (np.asarray(distribution.mode(logits)) >= 5)).all()
    else:
        # sampled: the executed requests are draws from p (a 4-sigma binomial check over all steps)
        sigma = np.sqrt(np.sum(p * (1 - p))) / len(p)
        assert abs(s["request"].mean() - p.mean()) < 4 * sigma + 1e-9
    assert (s["policy_request"] == s["request"]).all()  # full overrides nothing


@pytest.mark.slow
def test_a_fixed_schedule_records_the_executed_and_the_policys_own_bit(loaded):
    policy, env, params = loaded
    fixed = policy._replace(method=parse_method("fixed-20"))
    records = behaviour.collect(env, params, fixed, EPISODES, False, batch=8)
    s = records.steps
    assert all(behaviour.check_counters(records).values())
    req = s["request"].astype(bool)
    assert req[s["t"] == 0].all()  # the schedule's first request
    assert (s["plan_age"][req & s["has_plan"].astype(bool)] == 20).all()  # then 20 steps after each arrival
    assert set(behaviour.request_intervals(records).tolist()) <= {41}  # δ + N + 1 (arrival on the δ-th step)
    assert (s["discard"] == 0).all()
    # the policy's own (sampled, untrained-for-this) bit is recorded too, and it is not the schedule
    assert (s["policy_request"] != s["request"]).any()


@pytest.mark.slow
def test_the_command_writes_records_a_summary_and_readable_figures(run, tmp_path):
    out = tmp_path / "out"
    result = rtmr_cli("analyze", str(run), str(run), "--episodes", str(EPISODES), "--batch", "8", "--sampled",
                      "--out", str(out), "--timelines", "2")
    assert result.returncode == 0, result.stderr[-3000:]
    text = (out / "summary.json").read_text()
    summaries = json.loads(text, parse_constant=lambda c: pytest.fail(f"summary.json holds {c}: not strict JSON"))
    assert len(summaries) == 2 and summaries[0]["deterministic"] is False
    assert all(summaries[0]["counters_agree"].values())
    assert summaries[0]["delay"] == "20" and summaries[0]["preset"] == "smoke" and summaries[0]["episodes"] == EPISODES
    assert "| full | sampled |" in (out / "summary.md").read_text()
    label = f"{run.name}-d20-sampled"
    steps = behaviour.read_table(out / f"steps-{label}.csv.gz")
    episodes = behaviour.read_table(out / f"episodes-{label}.csv.gz")
    requested = np.bincount(steps["episode"].astype(int), weights=steps["request"], minlength=EPISODES)
    assert requested.tolist() == episodes["plans_requested"].tolist()
    assert summaries[0]["requests"] == pytest.approx(episodes["plans_requested"].mean())
    for name in ("request_probability", "request_timing", "timeouts", f"timeline-{label}"):
        image = Image.open(out / f"{name}.png")
        assert image.width >= 400 and image.height >= 250, name
        assert len(np.unique(np.asarray(image.convert("L")))) > 10, name  # something is drawn


def test_bad_arguments_are_refused_with_their_names(tmp_path):
    both = rtmr_cli("analyze", str(tmp_path), "--deterministic", "--sampled")
    assert both.returncode == 2 and "--deterministic and --sampled" in both.stderr
    missing = rtmr_cli("analyze", str(tmp_path / "nothing"))
    assert missing.returncode == 2 and "run_dir=" in missing.stderr


@pytest.mark.slow
@pytest.mark.parametrize("deterministic", [False, True])
def test_freeze_records_the_executed_control_stay_while_waiting(loaded, deterministic):
    policy, env, params = loaded
    frozen = policy._replace(method=parse_method("freeze"))
    s = behaviour.collect(env, params, frozen, EPISODES, deterministic, batch=8).steps
    waiting = s["wait"] > 0
    assert waiting.any() and (~waiting).any()
    assert (s["control"][waiting] == 4).all()  # Stay: the method's override, not the policy's proposal
    assert len(np.unique(s["control"][~waiting])) > 1
    # the plan bit is the policy's: while waiting, deterministically, the mode of its plan marginal
    assert (s["policy_request"] == s["request"]).all()


def test_overlaid_runs_get_names_that_tell_them_apart_and_files_that_do_not_collide(tmp_path):
    from rtmr.analysis.analyze import label_of, run_names
    from rtmr.analysis.figures import run_label

    line, ahead = tmp_path / "medium/warehouse/full/seed0", tmp_path / "medium-ahead/warehouse/full/seed0"
    assert run_names([str(line), str(ahead)]) == ["medium", "medium-ahead"]
    assert run_names([str(line), str(tmp_path / "medium/warehouse/fixed-clock-20/seed0")]) == ["full", "fixed-clock-20"]
    assert run_names([str(line)]) == ["seed0"] and run_names([str(line), str(line)]) == ["seed0", "seed0-2"]
    metas = [{"run": str(p), "delay": "20", "deterministic": True, "method": "full", "name": n, "tag": n}
             for p, n in zip((line, ahead), run_names([str(line), str(ahead)]))]
    assert [label_of(m) for m in metas] == ["medium-d20-det", "medium-ahead-d20-det"]
    assert run_label(metas[1]) == "full (deterministic) · medium-ahead"
    assert run_label({**metas[1], "tag": ""}) == "full (deterministic)"


@pytest.mark.parametrize("width_in", [6.5, 18.4])
def test_a_figure_title_over_many_runs_is_wrapped_to_the_figure_and_keeps_every_run(width_in):
    import matplotlib.pyplot as plt

    from rtmr.analysis.records import Behaviour
    from rtmr.analysis.figures import title
    from rtmr.viz.plots import _extent, head_and_fit

    names = ["full_seed2", "fixed-clock-10_seed2", "fixed-clock-20_seed3", "full_seed3"]
    records = [Behaviour({"env": "Warehouse-v2", "method": n.split("_")[0], "tag": n, "preset": "medium", "delay": "20",
                        "deterministic": True, "episodes": 256}, {}, {}) for n in names]
    fig, axes = plt.subplots(1, 4, figsize=(width_in, 4))
    for ax in axes:
        ax.set_title("a panel")
    head_and_fit(fig, title(records, "When requests are made"), 9)
    fig.canvas.draw()
    (heading,) = fig.texts
    box = _extent(fig, heading)
    assert 0.0 <= box.x0 and box.x1 <= 1.0, "the title runs off the figure"
    text = heading.get_text()
    assert text.startswith("When requests are made\n") and all(n in text.replace("\n", " ") for n in names)
    renderer = fig.canvas.get_renderer()
    assert all(ax.get_tightbbox(renderer).transformed(fig.transFigure.inverted()).y1 <= box.y0 for ax in axes)
    plt.close(fig)


def test_first_request_is_the_earliest_per_episode_and_episodes_without_one_are_counted():
    # episode 0 requests at t = 2 and 4, episode 1 never, episode 2 at t = 0; rows of episode 2
    # come first and out of t order, so nothing rests on the row order
    episode = np.array([2, 2, 0, 0, 0, 0, 0, 1, 1])
    t = np.array([1, 0, 0, 1, 2, 3, 4, 0, 1])
    request = np.array([0, 1, 0, 0, 1, 0, 1, 0, 0])
    records = behaviour.Behaviour({}, {"episode": episode, "t": t, "request": request}, {"episode": np.arange(3)})
    first = behaviour.first_request_steps(records)
    np.testing.assert_array_equal(first, [2.0, np.nan, 0.0])


def test_a_figure_title_names_the_world_as_trained_with_its_options():
    from rtmr.analysis.figures import title
    from rtmr.analysis.records import Behaviour

    meta = {"env": "Warehouse-v2", "method": "freeze", "preset": "paper", "delay": "20", "deterministic": True,
            "episodes": 2048}
    lanes = Behaviour({**meta, "options": {"view_size": 4, "collision_refund": 0.0}}, {}, {})
    plain = Behaviour({**meta, "options": {}}, {}, {})
    assert "Warehouse-v2 (collision_refund=0.0 view_size=4) · freeze" in title([lanes], "x")
    assert "\nWarehouse-v2 · freeze" in title([plain], "x")
    assert "Warehouse-v2 (collision_refund=0.0 view_size=4), Warehouse-v2 ·" in title([lanes, plain], "x")


def test_records_read_back_index_their_episodes_again(tmp_path):
    # whole-number columns come back as integers, so the read-back records serve last_steps
    steps = {"episode": np.array([0, 0, 1, 1]), "t": np.array([0, 1, 0, 1]), "agent_x": np.array([1.5, 2.0, 3.0, 4.25]),
             "plan_distance": np.array([np.nan, 1.0, 2.0, 3.0]), "outcome": np.array(["timeout"] * 2 + ["success"] * 2)}
    episodes = {"episode": np.arange(2), "length": np.array([2, 2]), "outcome": np.array(["timeout", "success"])}
    for kind, table in (("steps", steps), ("episodes", episodes)):
        behaviour.write_table(tmp_path / f"{kind}.csv.gz", table)
    back = {kind: behaviour.read_table(tmp_path / f"{kind}.csv.gz") for kind in ("steps", "episodes")}
    assert back["steps"]["episode"].dtype == np.int64 and back["episodes"]["length"].dtype == np.int64
    assert back["steps"]["agent_x"].dtype == np.float64 and np.isnan(back["steps"]["plan_distance"][0])
    np.testing.assert_allclose(back["steps"]["agent_x"], steps["agent_x"])
    assert back["steps"]["outcome"].tolist() == steps["outcome"].tolist()
    rows = behaviour.last_steps(behaviour.Behaviour({}, back["steps"], back["episodes"]), n=1)
    assert rows.tolist() == [False, True, False, False]
