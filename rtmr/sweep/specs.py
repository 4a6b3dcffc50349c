"""A sweep's runs: a base ``TrainConfig`` (a preset with any ``rtmr train`` setting) and the axes
it is swept over (environments, methods, seeds). One run (``RunSpec``) lives in its own folder
``OUT/<env>/<method>/seed<k>/`` and trains the base config with its environment, method and seed
(``spec_config``); ``train_spec`` trains it.
"""

from __future__ import annotations

import dataclasses
import shutil
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from rtmr.core.validation import ConfigError
from rtmr.versions import NEWEST

if TYPE_CHECKING:
    from rtmr.train.config import TrainConfig

#: ``--env both``: the paper's two environments, each its newest version.
BOTH = (NEWEST["warehouse"], NEWEST["evade"])
#: Written into a reproduction's run folder when its training is complete.
TRAINED = "trained.json"


def folder_name(env: str) -> str:
    """The folder a sweep keeps an environment's runs in: its family in lower case
    (``Warehouse-v2`` -> ``warehouse``, ``ToyMaze-v0`` -> ``toymaze``)."""
    from rtmr import registry

    return registry.family(registry.canonical(env)).lower()


@dataclass(frozen=True)
class RunSpec:
    """One run of a sweep: ``OUT/<env>/<method>/seed<k>/``; ``env`` is the folder name."""

    env: str
    method: str
    seed: int

    def folder(self, out: Path) -> Path:
        return out / self.env / self.method / f"seed{self.seed}"


def parse_envs(text: str) -> list[str]:
    """The registered names of a comma-separated ``--env`` (``both``: the paper's two, newest
    versions; a name without a version: its newest). Two versions of one family are refused: their
    runs would share the family's folders (a version needs its own ``--out``)."""
    from rtmr import registry

    names = list(BOTH) if text.strip() in ("both", "all") else [registry.canonical(t.strip()) for t in text.split(",")]
    folders = [folder_name(n) for n in names]
    if len(set(folders)) < len(folders):
        raise ConfigError(f"env={text!r} is not allowed: it names an environment twice (its runs would share "
                          f"the folder OUT/{max(folders, key=folders.count)}/)")
    return names


def parse_methods(text: str) -> list[str]:
    from rtmr.train.methods import paper_methods, parse_method

    if text == "all":
        return list(paper_methods())
    return [str(parse_method(t)) for t in text.split(",")]


@dataclass(frozen=True)
class Sweep:
    """What ``rtmr reproduce`` runs: ``base`` swept over ``envs`` (registered names) × methods ×
    seeds. Every setting of ``base`` (PPO, network, curriculum, r^p, environment options, ...) is
    every run's; its environment name, method and seed are the axes'."""

    base: TrainConfig
    envs: tuple[str, ...]

    def env_of(self, spec: RunSpec) -> str:
        for name in self.envs:
            if folder_name(name) == spec.env:
                return name
        raise ConfigError(f"env={spec.env!r} is not allowed: this sweep runs {', '.join(self.envs)}")

    def config(self, spec: RunSpec, num_seeds: int = 1) -> TrainConfig:
        """The ``TrainConfig`` of ``spec``'s run (with ``num_seeds``, the block of seeds from ``spec.seed``)."""
        env = dataclasses.replace(self.base.env, name=self.env_of(spec))
        return dataclasses.replace(self.base, env=env, method=spec.method, seed=spec.seed, num_seeds=num_seeds)

    def settings(self) -> str:
        """What ``base`` sets beyond its preset, in words (``""``: nothing), for tables and titles."""
        from rtmr.train.config import config_diff, to_json
        from rtmr.train.presets import preset

        plain = preset(self.base.preset, env=self.base.env.name, method=self.base.method, seed=self.base.seed,
                       num_seeds=self.base.num_seeds)
        return "; ".join(config_diff(to_json(plain), to_json(self.base)))


def check_folder(sweep: Sweep, spec: RunSpec, out: Path) -> None:
    """Refuse ``spec``'s run folder under ``out`` if it holds a run of another configuration than
    the sweep asks for (e.g. the same ``--out`` with other ``--options``), before anything is
    trained or tabulated (``RunFolder.mismatch``, the check a resumed run makes)."""
    from rtmr.train.run_folder import CONFIG, RunFolder

    folder = RunFolder(spec.folder(out))
    if not (folder.path / CONFIG).is_file():
        return
    detail = folder.mismatch(sweep.config(spec))
    if detail is not None:
        raise ConfigError(
            f"out={str(out)!r} is not allowed: {folder.path} holds a run of another configuration than this sweep "
            f"asks for ({detail}); use another --out for another configuration")


def train_spec(sweep: Sweep, spec: RunSpec, folder: Path, progress: bool, num_seeds: int = 1) -> None:
    """Train (or resume) ``spec``'s run, or with ``num_seeds`` the block of seeds from ``spec.seed``."""
    from rtmr.io import write_json
    from rtmr.train import checkpoint as ckpt
    from rtmr.train.config import RunOptions
    from rtmr.train.loop import train_run

    config = sweep.config(spec, num_seeds)
    resume = (folder / "config.json").exists()
    if resume and not ckpt.list_checkpoints(folder / "checkpoints"):
        # Interrupted before its first checkpoint: nothing to resume; keep the logs aside.
        aside = folder.with_name(f"{folder.name}.incomplete-{int(time.time())}")
        shutil.move(str(folder), aside)
        print(f"  {folder} had no checkpoint yet; moved it to {aside.name} and started again")
        resume = False
    t0 = time.monotonic()
    train_run(config, RunOptions(out=folder, resume=resume, final_eval=False, progress=progress, tensorboard=False))
    marker = {"seconds_this_session": time.monotonic() - t0, "preset": config.preset}
    write_json(folder / TRAINED, marker, indent=None)
