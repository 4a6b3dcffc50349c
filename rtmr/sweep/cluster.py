"""``rtmr reproduce --ray``: the reproduction's runs as Ray tasks on a cluster.

One Ray task per (environment, method, block of seeds): it takes the block's locks, trains (or
resumes from the newest checkpoint), splits a block of K vmapped seeds into one run folder per
seed, evaluates every seed, and releases the locks. The report step (``write_outputs``) is the
in-process one, unchanged. Ray is imported only here and only inside functions.

Files, all under one ``OUT`` that every node sees at the same path (``docs/cluster.md``)::

    OUT/<env>/<method>/seed<k>/           a run folder, exactly as without --ray
    OUT/<env>/<method>/seeds<a>-<b>/      the training folder of a block of seeds a..b (K > 1)
    OUT/<env>/<method>/<name>.lock        the run's lock (fcntl), holding its owner (host, pid, since)
    OUT/<env>/<method>/<name>.log         the task's stdout and stderr, every attempt appended

The lock and the log sit beside the run folder, not inside it: ``train_run`` refuses to start a
new run in a folder that is not empty, and an interrupted run without a checkpoint is moved aside
whole (``runs.train_spec``).
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import json
import os
import shutil
import socket
import sys
import time
import traceback
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rtmr.core.validation import ConfigError, check_int, check_number, require
from rtmr.sweep.specs import TRAINED, RunSpec, Sweep

EXTRA = 'pip install -e ".[ray]"'


class RunsFailed(RuntimeError):
    """Some runs failed on the cluster; the message lists them with their log files."""


@dataclass(frozen=True)
class RayOptions:
    """How the runs are placed on the cluster."""

    address: str | None
    """Ray address: None connects to the cluster on this machine or starts one (``ray.init()``);
    ``local`` always starts a new local one; ``auto``, ``HOST:PORT`` or ``ray://HOST:PORT``."""
    cpus_per_run: float = 1.0
    """CPUs each task declares."""
    gpus_per_run: float = 0.0
    """GPUs each task declares (a fraction shares a GPU)."""
    seeds_per_run: int = 1
    """Seeds trained together in one vmapped program per task."""
    max_retries: int = 3
    """Times Ray retries a task whose worker died; the retry resumes from the checkpoint."""


def ray_options(address: str | None, cpus_per_run: float, gpus_per_run: float, seeds_per_run: int,
                max_retries: int) -> RayOptions | None:
    """The validated options, or None without ``--ray`` (refusing cluster settings given without it)."""
    defaults = RayOptions(None)
    given = {"cpus_per_run": cpus_per_run, "gpus_per_run": gpus_per_run, "seeds_per_run": seeds_per_run,
             "max_retries": max_retries}
    if address is None:
        for name, value in given.items():
            if value != getattr(defaults, name):
                raise ConfigError(f"{name}={value!r} is not allowed without --ray: it places runs on a Ray cluster")
        return None
    check_int("seeds_per_run", seeds_per_run, 1)
    check_number("cpus_per_run", cpus_per_run, 0, low_open=True)
    check_number("gpus_per_run", gpus_per_run, 0)
    require(gpus_per_run <= 1 or gpus_per_run == int(gpus_per_run), "gpus_per_run", gpus_per_run,
            "a fraction of one GPU or a whole number of GPUs")
    check_int("max_retries", max_retries, 0)
    address = None if address in ("", "default") else address
    if address not in (None, "auto", "local"):
        host, sep, port = address.removeprefix("ray://").rpartition(":")
        if not (sep and host and port.isdigit()):
            raise ConfigError(f"ray={address!r} is not allowed: ray must be HOST:PORT, ray://HOST:PORT, auto, local, "
                              "or left out (--ray alone)")
    return RayOptions(address, float(cpus_per_run), float(gpus_per_run), seeds_per_run, max_retries)


# --- blocks of seeds ----------------------------------------------------------------------------


@dataclass(frozen=True)
class Block:
    """Consecutive seeds of one (env, method), trained as one program: ``num_seeds = len(seeds)``."""

    env: str
    method: str
    seeds: tuple[int, ...]

    @property
    def specs(self) -> list[RunSpec]:
        return [RunSpec(self.env, self.method, s) for s in self.seeds]

    def folder(self, out: Path) -> Path:
        """The training folder: the seed's run folder itself for one seed."""
        if len(self.seeds) == 1:
            return self.specs[0].folder(out)
        return out / self.env / self.method / f"seeds{self.seeds[0]}-{self.seeds[-1]}"

    @property
    def label(self) -> str:
        seeds = str(self.seeds[0]) if len(self.seeds) == 1 else f"{self.seeds[0]}-{self.seeds[-1]}"
        return f"{self.env} {self.method} seed {seeds}"


def plan_blocks(pending: list[RunSpec], trained: set[RunSpec], seeds_per_run: int) -> list[Block]:
    """The tasks for ``pending`` runs: the untrained seeds of each (env, method) in runs of
    consecutive seeds cut into blocks of at most ``seeds_per_run``; a trained seed still to be
    evaluated is a block of its own. The same state and K give the same blocks, so an interrupted
    block is found again by its folder name."""
    blocks: list[Block] = []
    groups: dict[tuple[str, str], list[int]] = {}
    for spec in pending:
        if spec in trained:
            blocks.append(Block(spec.env, spec.method, (spec.seed,)))
        else:
            groups.setdefault((spec.env, spec.method), []).append(spec.seed)
    for (env, method), seeds in groups.items():
        run: list[int] = []
        for seed in sorted(seeds) + [None]:
            if run and (seed is None or seed != run[-1] + 1 or len(run) == seeds_per_run):
                blocks.append(Block(env, method, tuple(run)))
                run = []
            if seed is not None:
                run.append(seed)
    return blocks


def side_file(folder: Path, suffix: str) -> Path:
    """``<folder>.lock`` / ``<folder>.log``: beside the run folder (see the module docstring)."""
    return folder.with_name(folder.name + suffix)


# --- inside a task ----------------------------------------------------------------------------


@contextlib.contextmanager
def captured(log: Path) -> Iterator[None]:
    """Send this process's stdout and stderr (file descriptors 1 and 2, so XLA's too) to ``log``."""
    log.parent.mkdir(parents=True, exist_ok=True)
    sys.stdout.flush()
    sys.stderr.flush()
    target = os.open(log, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
    saved = os.dup(1), os.dup(2)
    os.dup2(target, 1)
    os.dup2(target, 2)
    columns = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = "160"  # rich wraps its log lines at 80 columns in a file otherwise
    try:
        yield
    finally:
        sys.stdout.flush()
        sys.stderr.flush()
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, target):
            os.close(fd)
        if columns is None:
            os.environ.pop("COLUMNS", None)
        else:
            os.environ["COLUMNS"] = columns


def owner() -> dict[str, Any]:
    return {"host": socket.gethostname(), "pid": os.getpid(), "since": time.time()}


def read_owner(lock: Path) -> dict[str, Any] | None:
    try:
        return json.loads(lock.read_text())
    except (OSError, ValueError):
        return None


@contextlib.contextmanager
def locked(locks: list[Path]) -> Iterator[dict[str, Any] | None]:
    """Take every lock without waiting; yields None when all are held, else the blocking owner.

    ``fcntl.lockf`` (POSIX record locks, which NFS supports): the kernel releases them when the
    process dies, so a task retried after its worker was killed gets the lock back at once.
    """
    files = []
    try:
        for path in locks:
            path.parent.mkdir(parents=True, exist_ok=True)
            f = open(path, "a+")
            files.append(f)
            try:
                fcntl.lockf(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as err:
                if err.errno not in (errno.EACCES, errno.EAGAIN):  # e.g. ENOLCK: no locks on this filesystem
                    raise OSError(err.errno, f"cannot lock {path} ({err.strerror}): OUT must be on a filesystem "
                                  "with POSIX locks (docs/cluster.md)") from None
                yield read_owner(path) or {"host": "?", "pid": "?"}
                return
        for f in files:
            f.seek(0)
            f.truncate()
            f.write(json.dumps(owner()) + "\n")
            f.flush()
        yield None
    finally:
        for f in files:
            f.close()  # closing releases the lock


def split_block(block: Block, out: Path) -> None:
    """One run folder per seed from a trained block: its config (``num_seeds = 1``, the hash of the
    single-seed run), its slice of the final checkpoint, its records. Seeds already trained are
    left alone; each folder appears whole (written aside, then renamed)."""
    import dataclasses

    import jax

    from rtmr.io import atomic_write, write_json
    from rtmr.train import checkpoint as ckpt
    from rtmr.train.config import config_hash, to_json
    from rtmr.train.policy import load_config
    from rtmr.train.records import RECORDS, Records, read_records

    source = block.folder(out)
    block_config = load_config(source)
    final = ckpt.list_checkpoints(source / "checkpoints")[-1]
    data = ckpt.read(final.path)
    state = ckpt.state_dict(data)
    records = read_records(source)
    body = json.loads((source / "config.json").read_text())
    for index, spec in enumerate(block.specs):
        dest = spec.folder(out)
        if (dest / TRAINED).exists():
            continue
        config = dataclasses.replace(block_config, seed=spec.seed, num_seeds=1)
        tmp = side_file(dest, ".split")
        shutil.rmtree(tmp, ignore_errors=True)
        tmp.mkdir(parents=True)
        write_json(tmp / "config.json", {**body, "config_hash": config_hash(config), "config": to_json(config)})
        one = jax.tree.map(lambda x, i=index: x[i:i + 1], state)
        mine = [r for r in records if r.get("seed") == spec.seed]
        meta = {**data["meta"], "config": to_json(config), "records": len(mine)}
        ckpt.save(tmp / "checkpoints", one, meta, config_hash(config), final.stage_end)
        atomic_write(tmp / RECORDS, "".join(json.dumps(r) + "\n" for r in mine).encode())
        Records(tmp, [spec.seed], tensorboard=False, resume_step=final.env_steps).close()  # writes train.csv, eval.csv
        marker = {"preset": block_config.preset, "block": source.name, "seed_index": index}
        write_json(tmp / TRAINED, marker, indent=None)
        if dest.exists():  # an earlier, interrupted run of this seed alone: keep it aside
            dest.rename(dest.with_name(f"{dest.name}.incomplete-{int(time.time())}"))
        tmp.rename(dest)


def run_block(out: str, block: Block, sweep: Sweep, delay: str, episodes: int, eval_batch: int,
              deterministic: bool) -> dict[str, Any]:
    """The Ray task: train (resuming), split and evaluate one block; its output goes to its log.

    Returns:
        {"status": "done" | "busy", "trained": bool, "seconds", "log", "owner" (for busy)}
    """
    from rtmr.sweep.specs import train_spec
    from rtmr.eval.runs import evaluate_run, evaluation_path
    from rtmr.jax_cache import use_compilation_cache
    from rtmr.xla_flags import multi_seed_flags

    root = Path(out)
    folder = block.folder(root)
    log = side_file(folder, ".log")
    t0 = time.monotonic()
    with captured(log):
        print(f"--- {time.strftime('%Y-%m-%d %H:%M:%S')} {block.label} on {socket.gethostname()} pid {os.getpid()}",
              flush=True)
        locks = [side_file(folder, ".lock")] + ([side_file(s.folder(root), ".lock") for s in block.specs]
                                                if len(block.seeds) > 1 else [])
        with locked(locks) as busy:
            if busy is not None:
                print(f"busy: held by {busy.get('host')} pid {busy.get('pid')}; not touched", flush=True)
                return {"status": "busy", "trained": False, "seconds": 0.0, "log": str(log), "owner": busy}
            try:
                if len(block.seeds) > 1:
                    multi_seed_flags()  # as the command line does (rtmr.xla_flags)
                use_compilation_cache()  # as the command line does
                trained = False
                if not all((s.folder(root) / TRAINED).exists() for s in block.specs):
                    if not (folder / TRAINED).exists():
                        train_spec(sweep, block.specs[0], folder, progress=False, num_seeds=len(block.seeds))
                        trained = True
                    if len(block.seeds) > 1:
                        split_block(block, root)
                for spec in block.specs:
                    if not evaluation_path(spec.folder(root), delay, episodes, deterministic).exists():
                        print(f"evaluating {spec.folder(root)}: {episodes} episodes at δ = {delay}", flush=True)
                        evaluate_run(spec.folder(root), episodes=episodes, delay=delay, batch=eval_batch,
                                     deterministic=deterministic, progress=False)
            except BaseException:
                traceback.print_exc()
                raise
        print(f"--- done in {time.monotonic() - t0:.1f} s", flush=True)
    return {"status": "done", "trained": trained, "seconds": time.monotonic() - t0, "log": str(log)}


# --- the driver -------------------------------------------------------------------------------


def connect(options: RayOptions) -> None:
    """``ray.init`` for ``options.address``; ConfigError naming the extra or the address."""
    try:
        import ray
    except ImportError:
        raise ConfigError(f"ray={options.address or 'default'!r} is not allowed: Ray is not installed; "
                          f"install the extra: {EXTRA}") from None
    address = options.address
    if address not in (None, "auto", "local"):
        host, _, port = address.removeprefix("ray://").rpartition(":")
        try:
            socket.create_connection((host, int(port)), timeout=5).close()
        except OSError as err:
            raise ConfigError(f"ray={address!r} is not allowed: nothing answers at {host}:{port} ({err})") from None
    try:
        ray.init(address=address, log_to_driver=False, configure_logging=False,
                 **({"include_dashboard": False} if address in (None, "local") else {}))
    except Exception as err:  # noqa: BLE001 - ConnectionError, AuthenticationError, ...
        raise ConfigError(f"ray={address or 'default'!r} is not allowed: cannot connect ({type(err).__name__}: "
                          f"{str(err).splitlines()[0] if str(err) else ''})") from None


@dataclass
class RunState:
    """What the driver knows about one task (mutable: the live table's rows)."""

    block: Block
    steps: int  # per seed, to train
    state: str = "pending"  # pending | running | done | failed | skipped (held by another process)
    done_steps: int = 0
    sps: float | None = None
    pids: set = field(default_factory=set)
    message: str = ""
    seconds: float = 0.0

    def eta(self) -> float | None:
        if self.state != "running" or not self.sps:
            return None
        return (self.steps - self.done_steps) * len(self.block.seeds) / self.sps


def _tail_records(path: Path, size: int = 16384) -> list[dict[str, Any]]:
    """The last complete records of a metrics.jsonl, without reading the whole file."""
    try:
        with open(path, "rb") as f:
            start = max(0, f.seek(0, os.SEEK_END) - size)
            f.seek(start)
            lines = f.read().decode(errors="replace").splitlines()
    except OSError:
        return []
    out = []
    for line in lines[1:] if start else lines:  # a cut first line is dropped
        with contextlib.suppress(ValueError):
            out.append(json.loads(line))
    return out


def _poll(run: RunState, out: Path, started: float) -> None:
    """Update a not yet finished task from the shared folder: its lock's owner, its newest records."""
    folder = run.block.folder(out)
    holder = read_owner(side_file(folder, ".lock"))
    if holder and holder.get("since", 0) >= started:
        run.state = "running"
        run.pids.add((holder.get("host"), holder.get("pid")))
    trains = [r for r in _tail_records(folder / "metrics.jsonl") if r.get("kind") == "train"]
    if trains:
        run.done_steps = int(trains[-1]["step"])
        run.sps = trains[-1].get("sps") or run.sps


def _hms(seconds: float | None) -> str:
    from rtmr.train.progress import duration

    return "-" if seconds is None else duration(seconds)


def table(runs: list[RunState], elapsed: float):
    """The live table (rich): one row per task, and the totals in the title."""
    from rich.table import Table

    counts = {s: sum(r.state == s for r in runs) for s in ("pending", "running", "done", "failed", "skipped")}
    left = sum((r.steps - (r.done_steps if r.state == "running" else 0)) * len(r.block.seeds)
               for r in runs if r.state in ("pending", "running"))
    speed = sum(r.sps or 0 for r in runs if r.state == "running")
    title = (", ".join(f"{n} {s}" for s, n in counts.items() if n) + f"; elapsed {_hms(elapsed)}"
             + (f", ETA {_hms(left / speed)} at {speed:,.0f} steps/s" if speed else ""))
    # The totals in the title and the running and failed runs first: a table of 280 runs is taller
    # than a terminal, and rich's Live cuts it at the bottom.
    view = Table("run", "state", "steps", "steps/s", "ETA", title=title)
    colours = {"running": "yellow", "done": "green", "failed": "red", "skipped": "magenta"}
    order = {"running": 0, "failed": 1, "skipped": 2, "pending": 3, "done": 4}
    for r in sorted(runs, key=lambda r: order[r.state]):
        attempts = f" (attempt {len(r.pids)})" if len(r.pids) > 1 else ""
        state = f"[{colours.get(r.state, 'white')}]{r.state}{attempts}"
        view.add_row(r.block.label, state, f"{r.done_steps:,}/{r.steps:,}",
                     f"{r.sps:,.0f}" if r.sps and r.state == "running" else "-", _hms(r.eta()))
    return view


def run_on_ray(options: RayOptions, out: Path, pending: list[RunSpec], trained: set[RunSpec], steps: dict,
               sweep: Sweep, delay: str, episodes: int, eval_batch: int, deterministic: bool,
               progress: bool) -> list[RunState]:
    """Train and evaluate ``pending`` as Ray tasks; returns the tasks' final states (failed ones
    carry their log path in ``message``). The caller writes the tables."""
    from rich.console import Console
    from rich.live import Live

    connect(options)  # first: it names the extra when Ray is not installed
    import ray

    try:
        resources = ray.cluster_resources()
        blocks = plan_blocks(pending, trained, options.seeds_per_run)
        slots = resources.get("CPU", 0) / options.cpus_per_run
        if options.gpus_per_run:
            slots = min(slots, resources.get("GPU", 0) / options.gpus_per_run)
        print(f"ray: {len(blocks)} tasks ({options.seeds_per_run} seed(s) per task, {options.cpus_per_run:g} CPU, "
              f"{options.gpus_per_run:g} GPU each) on a cluster of {resources.get('CPU', 0):g} CPUs and "
              f"{resources.get('GPU', 0):g} GPUs: {int(slots)} at a time", flush=True)
        if blocks and slots < 1:
            raise ConfigError(f"gpus_per_run={options.gpus_per_run:g} and cpus_per_run={options.cpus_per_run:g} "
                              f"are not allowed: no node of this cluster ({resources}) can run one task")
        placement: dict[str, Any] = {"num_cpus": options.cpus_per_run, "num_gpus": options.gpus_per_run,
                                     "max_retries": options.max_retries, "retry_exceptions": False}
        if options.gpus_per_run:
            placement["max_calls"] = 1  # JAX keeps the GPU it found first: a fresh worker per GPU task
        if 0 < options.gpus_per_run < 1:  # a shared GPU: not JAX's default of 75% of its memory each
            placement["runtime_env"] = {"env_vars": {
                "XLA_PYTHON_CLIENT_MEM_FRACTION": f"{0.9 * options.gpus_per_run:.2f}"}}
        task = ray.remote(**placement)(run_block)
        runs = [RunState(b, steps.get(b.specs[0], 0)) for b in blocks]  # per seed; 0: evaluation only
        started = time.time()  # before any task can take its lock (``_poll`` compares)
        refs = {task.remote(str(out), r.block, sweep, delay, episodes, eval_batch, deterministic): r for r in runs}
        console = Console()
        live = Live(table(runs, 0.0), console=console, refresh_per_second=1, transient=False) \
            if progress and console.is_terminal else None
        say = (live.console.print if live else lambda text: print(text, flush=True))
        with live or contextlib.nullcontext():
            while refs:
                ready, _ = ray.wait(list(refs), num_returns=len(refs), timeout=1.0)
                for ref in ready:
                    run = refs.pop(ref)
                    try:
                        result = ray.get(ref)
                        run.seconds = result["seconds"]
                        run.state = "skipped" if result["status"] == "busy" else "done"
                        if run.state == "skipped":
                            o = result["owner"]
                            run.message = f"another process holds it ({o.get('host')} pid {o.get('pid')})"
                        elif result["trained"]:
                            run.done_steps = run.steps
                    except ray.exceptions.RayTaskError as err:  # the task raised: the cause, in a line
                        run.state = "failed"
                        cause = err.cause if isinstance(err.cause, BaseException) else err
                        run.message = f"{type(cause).__name__}: {(str(cause).strip().splitlines() or [''])[0]}"
                    except ray.exceptions.RayError as err:  # e.g. its worker died max_retries + 1 times
                        run.state = "failed"
                        lines = [line for line in str(err).splitlines() if line.strip()]
                        run.message = f"{type(err).__name__}: {lines[0] if lines else ''}"
                    log = side_file(run.block.folder(out), ".log")
                    say(f"{run.block.label}: {run.state} ({run.seconds:.0f} s)"
                        + (f": {run.message}; log {log}" if run.message else ""))
                for run in refs.values():
                    before = len(run.pids)
                    _poll(run, out, started)
                    if len(run.pids) > before:
                        say(f"{run.block.label}: running"
                            + (f" (attempt {len(run.pids)}: its last worker died)" if before else ""))
                if live:
                    live.update(table(runs, time.time() - started))
        print_summary(runs, out)
        return runs
    finally:
        ray.shutdown()


def print_summary(runs: list[RunState], out: Path) -> None:
    failed = [r for r in runs if r.state == "failed"]
    busy = [r for r in runs if r.state == "skipped"]
    done = [r for r in runs if r.state == "done"]
    print(f"ray: {len(done)} tasks done, {len(failed)} failed, {len(busy)} skipped (held by another process)")
    for r in busy:
        print(f"  skipped {r.block.label}: {r.message}")
    if failed:
        print("failed runs (rerun the same command to retry them; finished runs are kept):")
        for r in failed:
            print(f"  {r.block.label}: {r.message}\n    log: {side_file(r.block.folder(out), '.log')}")
