"""Checkpoints: atomic, checksummed msgpack files holding a whole training state.

A checkpoint file is a msgpack map (no pickle)::

    format         "rtmr.train.checkpoint"
    version        1
    config_hash    sha256 of the resolved TrainConfig (``config.config_hash``)
    meta           stage, iteration in the stage, env steps, wall time, the config itself (JSON)
    payload_sha256 sha256 of ``payload``
    payload        flax.serialization msgpack of the TrainState: network parameters, Adam state,
                   the environments' states and observations, the RNG key and the step counters
                   (leading [num_seeds] on every leaf)

It is written to a temporary file in the same folder, flushed, fsynced and moved into place with
``os.replace``, so a reader (or a run killed mid-write) sees either the old file or the new one.
Because the environments' states and the key are saved too, a resumed run continues exactly where
the checkpoint was taken: the same iterations follow as in an uninterrupted run.

Files: ``<run>/checkpoints/<env_steps:012d>.msgpack`` for periodic saves and
``<env_steps:012d>-stage<i>.msgpack`` at the end of stage i (never pruned).

For evaluation and rendering: ``load_policy(run_or_checkpoint)`` gives the trained policy,
``load_config`` the resolved config and ``make_env`` the environment it was trained on.
"""

from __future__ import annotations

import hashlib
import os
import re
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import msgpack
import numpy as np
from flax import serialization

from rtmr.core.validation import ConfigError
from rtmr.train import distribution
from rtmr.train.config import TrainConfig, from_json
from rtmr.train.methods import Method, parse_method

FORMAT = "rtmr.train.checkpoint"
VERSION = 1
_NAME = re.compile(r"^(\d{12})(?:-stage(\d+))?\.msgpack$")


class CheckpointError(ConfigError):
    """A checkpoint is missing, corrupt, or belongs to another configuration."""


class CheckpointInfo(NamedTuple):
    path: Path
    env_steps: int
    stage_end: int | None  # the stage it ends, or None for a periodic checkpoint


# --- writing ---------------------------------------------------------------------------------


def atomic_write(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` via a temporary file and ``os.replace``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644)  # mkstemp creates 0600; run files are meant to be shared
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def encode(state: Any, meta: dict[str, Any], config_hash: str) -> bytes:
    payload = serialization.msgpack_serialize(serialization.to_state_dict(jax.device_get(state)))
    return msgpack.packb(
        {
            "format": FORMAT,
            "version": VERSION,
            "config_hash": config_hash,
            "meta": meta,
            "payload_sha256": hashlib.sha256(payload).hexdigest(),
            "payload": payload,
        },
        use_bin_type=True,
    )


def save(directory: Path, state: Any, meta: dict[str, Any], config_hash: str, stage_end: int | None) -> Path:
    """Write a checkpoint of ``state`` into ``directory``; returns its path."""
    name = f"{int(meta['env_steps']):012d}" + (f"-stage{stage_end}" if stage_end is not None else "") + ".msgpack"
    path = Path(directory) / name
    atomic_write(path, encode(state, {**meta, "stage_end": stage_end}, config_hash))
    return path


def prune(directory: Path, keep: int) -> None:
    """Delete all but the newest ``keep`` periodic checkpoints (stage-end ones stay)."""
    periodic = [c for c in list_checkpoints(directory) if c.stage_end is None]
    for c in periodic[:-keep] if keep > 0 else periodic:
        c.path.unlink(missing_ok=True)


# --- reading ---------------------------------------------------------------------------------


def list_checkpoints(directory: Path) -> list[CheckpointInfo]:
    """Checkpoints in ``directory``, oldest first (by env steps; a stage end after a periodic one)."""
    directory = Path(directory)
    if not directory.is_dir():
        return []
    found = []
    for p in directory.iterdir():
        m = _NAME.match(p.name)
        if m:
            found.append(CheckpointInfo(p, int(m.group(1)), int(m.group(2)) if m.group(2) is not None else None))
    return sorted(found, key=lambda c: (c.env_steps, c.stage_end is not None))


def read(path: Path) -> dict[str, Any]:
    """The decoded checkpoint map, its checksum verified; ``CheckpointError`` if it is not sound."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as err:
        raise CheckpointError(f"cannot read checkpoint {path}: {err}") from err
    try:
        data = msgpack.unpackb(raw, raw=False)
    except Exception as err:  # noqa: BLE001 - any decoding failure means a damaged file
        raise CheckpointError(f"checkpoint {path} is corrupt (not a readable msgpack file: {err})") from err
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise CheckpointError(f"{path} is not an rtmr training checkpoint")
    if data.get("version") != VERSION:
        raise CheckpointError(f"checkpoint {path} has version {data.get('version')!r}; this rtmr reads {VERSION}")
    payload = data.get("payload")
    if not isinstance(payload, bytes) or hashlib.sha256(payload).hexdigest() != data.get("payload_sha256"):
        raise CheckpointError(f"checkpoint {path} is corrupt (its payload does not match its checksum)")
    return data


def state_dict(data: dict[str, Any]) -> dict[str, Any]:
    """The TrainState of a decoded checkpoint, as a flax state dict of numpy arrays."""
    try:
        return serialization.msgpack_restore(data["payload"])
    except Exception as err:  # noqa: BLE001
        raise CheckpointError(f"checkpoint payload cannot be decoded: {err}") from err


def restore(template: Any, data: dict[str, Any]) -> Any:
    """``template`` (a TrainState, possibly of ShapeDtypeStructs) filled from a decoded checkpoint.

    Refuses a checkpoint whose arrays do not have the template's structure, shapes and dtypes.
    """
    restored_dict = state_dict(data)
    try:
        restored = serialization.from_state_dict(template, restored_dict)
    except Exception as err:  # noqa: BLE001
        raise CheckpointError(f"checkpoint does not fit this configuration's training state: {err}") from err
    want = jax.tree.leaves(template)
    got = jax.tree.leaves(restored)
    if len(want) != len(got):
        raise CheckpointError("checkpoint does not fit this configuration's training state (different structure)")
    for w, g in zip(want, got):
        g = np.asarray(g)
        if tuple(w.shape) != tuple(g.shape) or np.dtype(w.dtype) != g.dtype:
            raise CheckpointError(
                f"checkpoint array {g.shape} {g.dtype} does not fit the training state's {w.shape} {w.dtype}"
            )
    return jax.tree.map(jnp.asarray, restored)


def resolve(run_or_checkpoint: str | Path) -> Path:
    """A checkpoint file: the path itself, or the newest checkpoint of a run folder."""
    path = Path(run_or_checkpoint)
    if path.is_file():
        return path
    found = list_checkpoints(path / "checkpoints") or list_checkpoints(path)
    if not found:
        raise CheckpointError(f"no checkpoint found in {path} (looked for {path / 'checkpoints'}/*.msgpack)")
    return found[-1].path


def load_config(run_or_checkpoint: str | Path) -> TrainConfig:
    """The resolved ``TrainConfig`` of a run folder (``config.json``) or a checkpoint file."""
    import json

    path = Path(run_or_checkpoint)
    if path.is_dir() and (path / "config.json").is_file():
        return from_json(json.loads((path / "config.json").read_text())["config"])
    return from_json(read(resolve(path))["meta"]["config"])


def make_env(run_or_checkpoint: str | Path | TrainConfig, delay: int | None = None):
    """``(env, params)`` the run trained on, at ``delay`` (default: the final evaluation's δ)."""
    from rtmr.train.config import final_delay
    from rtmr.train.loop import build_env

    config = run_or_checkpoint if isinstance(run_or_checkpoint, TrainConfig) else load_config(run_or_checkpoint)
    env, params = build_env(config)
    from rtmr.core import delays

    return env, params.replace(delay=delays.fixed(delay if delay is not None else final_delay(config)))


class PolicyApply:
    """``policy_apply(params, observation, key, deterministic) -> joint action`` (before the method).

    Attributes:
        params: the checkpoint's trained parameters (one seed's; see ``load_policy``).
        network: the flax module.

    ``observation`` may carry any leading batch shape; ``key`` is one key or one per row. With
    ``deterministic`` the action is the mode; pass ``control_learned`` / ``plan_learned`` (from
    ``rtmr.train.methods.learned_components``) to take the mode of the part the method leaves to
    the policy, which is what training-time evaluation does (``rtmr.train.distribution``).
    """

    def __init__(self, network: Any, params: Any):
        self.network = network
        self.params = params

    def logits(self, params: Any, observation: Any) -> jax.Array:
        return self.network.apply(params, observation)[0]

    def __call__(
        self,
        params: Any,
        observation: Any,
        key: jax.Array,
        deterministic: bool = True,
        control_learned: jax.Array | bool = True,
        plan_learned: jax.Array | bool = True,
    ) -> jax.Array:
        logits = self.logits(params, observation)
        if deterministic:
            return distribution.mode(logits, control_learned, plan_learned)
        return distribution.sample(key, logits)


class LoadedPolicy(NamedTuple):
    policy_apply: PolicyApply
    method: Method
    config: TrainConfig


def load_policy(run_or_checkpoint: str | Path, seed_index: int | None = 0) -> LoadedPolicy:
    """The trained policy of a run folder (its newest checkpoint) or of a checkpoint file.

    Args:
        run_or_checkpoint: a run folder or a ``.msgpack`` checkpoint.
        seed_index: which of the run's ``num_seeds`` seeds; None keeps the leading [num_seeds] axis
            on every parameter (vmap ``policy_apply`` over it).

    Returns:
        ``(policy_apply, method, config)``; the parameters are ``policy_apply.params``.
    """
    from rtmr.train.networks import make_network

    data = read(resolve(run_or_checkpoint))
    meta = data["meta"]
    config = from_json(meta["config"])
    params = state_dict(data)["params"]
    if seed_index is not None:
        if not 0 <= seed_index < config.num_seeds:
            raise ConfigError(f"seed_index={seed_index} is not allowed: the run has {config.num_seeds} seed(s)")
        params = jax.tree.map(lambda x: jnp.asarray(x[seed_index]), params)
    else:
        params = jax.tree.map(jnp.asarray, params)
    network = make_network(int(meta["num_actions"]), config.network)
    return LoadedPolicy(PolicyApply(network, params), parse_method(config.method), config)


def make_act(loaded: LoadedPolicy, deterministic: bool = True) -> Callable[[jax.Array, Any, Any], jax.Array]:
    """A batched ``act(keys [E], states [E], observations [E]) -> executed joint actions [E]`` with the
    method applied, in the form ``rtmr.eval.evaluate`` takes."""
    from rtmr.train.methods import apply_method, learned_components

    policy, method = loaded.policy_apply, loaded.method

    def act(keys, states, observations):
        cl, pl = learned_components(method, states, observations)
        proposal = policy(policy.params, observations, keys, deterministic, cl, pl)
        return apply_method(method, states, observations, proposal)

    return act
