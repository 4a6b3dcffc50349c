"""The ``rtmr`` command: one subcommand per job. This module only wires; each job lives with its layer.

Every subcommand is a typed function; tyro builds its flags from the signature and docstring.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Sequence

# name -> "module:function"; the modules keep their heavy imports inside the functions.
SUBCOMMANDS = {
    "demo": "rtmr.demo:demo",
    "render": "rtmr.viz.commands:render",
    "train": "rtmr.train.commands:train",
    "evaluate": "rtmr.eval.commands:evaluate",
    "reproduce": "rtmr.eval.commands:reproduce",
    "analyze": "rtmr.eval.analyze:analyze",
}


def _load(target: str):
    module, _, function = target.partition(":")
    return getattr(importlib.import_module(module), function)


def _compilation_cache() -> None:
    """Keep XLA's compiled programs between runs (``JAX_COMPILATION_CACHE_DIR``, default
    ``$XDG_CACHE_HOME/rtmr/jax`` or ``~/.cache/rtmr/jax``; set it to an empty string to turn it off).
    A reproduction trains many runs of the same programs; each later one then starts in about a
    second instead of recompiling."""
    import os

    import jax

    if "JAX_COMPILATION_CACHE_DIR" not in os.environ:
        base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
        jax.config.update("jax_compilation_cache_dir", os.path.join(base, "rtmr", "jax"))


def main(argv: Sequence[str] | None = None) -> None:
    import tyro

    _compilation_cache()
    commands = {}
    for name, target in SUBCOMMANDS.items():
        try:
            commands[name] = _load(target)
        except ModuleNotFoundError as err:  # a layer not built yet
            if not (err.name or "").startswith("rtmr"):
                raise
    args = list(sys.argv[1:] if argv is None else argv)
    tyro.extras.subcommand_cli_from_dict(commands, args=args, prog="rtmr")


if __name__ == "__main__":
    main()
