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

The run folder that holds them is ``rtmr.train.run_folder``; the trained policy of a checkpoint
is ``rtmr.train.policy.load_policy``.
"""

from __future__ import annotations

import hashlib
import re
from pathlib import Path
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import msgpack
import numpy as np
from flax import serialization

from rtmr.core.validation import ConfigError
from rtmr.io import atomic_write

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
