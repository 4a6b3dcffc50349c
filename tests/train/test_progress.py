"""What a log file learns of a run's progress: share done, steps per second, time left."""

from rtmr.train.progress import Progress, duration


def test_position_reports_the_share_done_the_smoothed_rate_and_the_time_left():
    progress = Progress(total_steps=10_000, done_steps=2_000, enabled=False)
    progress.update(4_000, "stage 1", {}, sps=100.0)
    assert progress.position(4_000) == "40.0 % of 10,000 steps, 100 steps/s, 1 min left"
    progress.update(5_000, "stage 1", {}, sps=200.0)  # smoothed: 0.8 * 100 + 0.2 * 200
    assert progress.position(5_000) == "50.0 % of 10,000 steps, 120 steps/s, 42 s left"
    assert progress.position(10_000).endswith("0 s left")
    progress.close()


def test_before_any_timed_iteration_the_rate_is_since_the_start_and_an_unknown_eta_says_so():
    progress = Progress(total_steps=1_000, done_steps=0, enabled=False)
    assert progress.position(0).endswith("0 steps/s, ? left")


def test_durations_read_as_a_person_would_write_them():
    assert [duration(s) for s in (12.4, 60, 7 * 60 + 59, 3600 + 5 * 60, 26 * 3600)] == \
        ["12 s", "1 min", "7 min", "1 h 05 min", "26 h 00 min"]
