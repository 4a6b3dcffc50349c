"""The Ray test's SIGKILL (tests/eval/test_ray.py): every Python process the test's cluster starts
has this folder on its path, so this runs at start-up. Where ``RTMR_RAY_TEST_SIGKILL_RUN`` names a
run folder (``warehouse/full/seed1``), the worker that trains it kills itself with a real SIGKILL,
once, after the run's first checkpoint; Ray then retries the task. Nothing of this is in rtmr."""

import os
import sys

RUN = os.environ.get("RTMR_RAY_TEST_SIGKILL_RUN")


def _wrap(specs) -> None:
    import json
    import signal
    import threading
    import time

    train_spec = specs.train_spec

    def killing_train_spec(sweep, spec, folder, progress, num_seeds=1):
        if str(folder).endswith(RUN):
            marker = folder.with_name(f"{folder.name}.sigkilled")
            try:
                fd = os.open(marker, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
            except FileExistsError:
                fd = None  # killed once already: this is the retry
            if fd is not None:
                def watch() -> None:
                    from rtmr.train.checkpoint import list_checkpoints

                    while not (found := list_checkpoints(folder / "checkpoints")):
                        time.sleep(0.002)
                    os.write(fd, (json.dumps({"pid": os.getpid(), "env_steps": found[-1].env_steps}) + "\n").encode())
                    os.fsync(fd)
                    os.kill(os.getpid(), signal.SIGKILL)

                threading.Thread(target=watch, daemon=True).start()
        return train_spec(sweep, spec, folder, progress, num_seeds)

    specs.train_spec = killing_train_spec


if RUN:
    import importlib.abc
    import importlib.util

    class _Patch(importlib.abc.MetaPathFinder):
        """Wraps ``rtmr.sweep.specs.train_spec`` as the module is first imported."""

        def find_spec(self, name, path, target=None):
            if name != "rtmr.sweep.specs":
                return None
            sys.meta_path.remove(self)
            found = importlib.util.find_spec(name)
            sys.meta_path.insert(0, self)
            loader = found.loader
            exec_module = loader.exec_module

            def patched(module):
                exec_module(module)
                _wrap(module)

            loader.exec_module = patched
            return found

    sys.meta_path.insert(0, _Patch())
