"""The study scripts under ``docs/results`` (``pages.py``, ``confirm.py``, ``reask.py``, ...) are
files, not modules of the package: ``load_script`` loads one by its path, under a name of its own,
so that a bare ``import compare`` can never find another module first (bench/compare.py, say)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType


def load_script(path: str | Path, name: str | None = None) -> ModuleType:
    """The script at ``path`` as a module named ``name`` (default: its file's stem). Its folder is
    on ``sys.path`` while it loads, so it can import a script beside it."""
    path = Path(path)
    folder = str(path.parent)
    sys.path.insert(0, folder)
    try:
        spec = importlib.util.spec_from_file_location(name or path.stem, path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        return module
    finally:
        sys.path.remove(folder)
