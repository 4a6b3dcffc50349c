"""The persistent XLA compilation cache shared by every rtmr process: the command line and the Ray
workers of ``rtmr reproduce --ray`` (``rtmr.sweep.cluster``)."""

from __future__ import annotations


def use_compilation_cache() -> None:
    """Keep XLA's compiled programs between runs (``JAX_COMPILATION_CACHE_DIR``, default
    ``$XDG_CACHE_HOME/rtmr/jax`` or ``~/.cache/rtmr/jax``; set it to an empty string to turn it off).
    A reproduction trains many runs of the same programs; each later one then starts in about a
    second instead of recompiling."""
    import os

    import jax

    if "JAX_COMPILATION_CACHE_DIR" not in os.environ:
        base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
        jax.config.update("jax_compilation_cache_dir", os.path.join(base, "rtmr", "jax"))
