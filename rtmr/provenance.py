"""Where and when a result was made: the machine as a results row names it, and today's date."""

from __future__ import annotations

import datetime
import os
import platform
from pathlib import Path


def machine() -> str:
    """This machine as a results row names it: the CPU model and its cores
    (``AMD EPYC, 2 cores``), or the accelerator JAX computes on (``NVIDIA H100 80GB HBM3 (gpu)``)."""
    import jax

    device = jax.devices()[0]
    if device.platform != "cpu":
        return f"{device.device_kind} ({device.platform})"
    model = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.partition(":")[2].strip()
                break
    except OSError:
        pass
    return f"{model}, {os.cpu_count()} cores"


def today() -> str:
    """Today as an ISO date, ``2026-12-20``."""
    return datetime.date.today().isoformat()
