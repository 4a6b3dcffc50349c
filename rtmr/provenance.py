"""Where and when a result was made: the machine as a results row names it, and today's date."""

from __future__ import annotations

import datetime
import os
import platform
from pathlib import Path

#: The widest vector extension a CPU reports, widest first: XLA compiles for it, so two CPUs that
#: differ in it may train the same seed to different numbers.
_VECTOR_UNITS = (("avx512f", "AVX-512"), ("avx2", "AVX2"), ("avx", "AVX"), ("asimd", "NEON"))


def machine() -> str:
    """This machine as a results row names it: the CPU model, its generation and widest vector unit,
    and its cores (``AMD EPYC (family 26 model 2, AVX-512), 2 cores``), or the accelerator JAX
    computes on (``NVIDIA H100 80GB HBM3 (gpu)``)."""
    import jax

    device = jax.devices()[0]
    if device.platform != "cpu":
        return f"{device.device_kind} ({device.platform})"
    try:
        cpuinfo = Path("/proc/cpuinfo").read_text()
    except OSError:
        cpuinfo = ""
    return cpu_label(cpuinfo, os.cpu_count(), platform.processor() or platform.machine())


def cpu_label(cpuinfo: str, cores: int | None, fallback: str = "CPU") -> str:
    """A CPU's name for a results row from the text of ``/proc/cpuinfo`` (its first processor):
    ``model name``, then in brackets ``family F model M`` and the widest vector unit where the text
    has them, then the cores. A model name alone ("AMD EPYC") can cover generations that compile
    differently (Zen 2 with AVX2, Zen 5 with AVX-512), so the bracket tells them apart; ``fallback``
    names the CPU where the text has no model name."""
    fields: dict[str, str] = {}
    for line in cpuinfo.splitlines():
        if not line.strip():
            if fields:
                break  # the first processor's block is enough
            continue
        key, _, value = line.partition(":")
        fields.setdefault(key.strip(), value.strip())
    model = fields.get("model name") or fallback
    detail = []
    if "cpu family" in fields and "model" in fields:
        detail.append(f"family {fields['cpu family']} model {fields['model']}")
    flags = set((fields.get("flags") or fields.get("Features") or "").split())
    detail += [name for flag, name in _VECTOR_UNITS if flag in flags][:1]
    bracket = f" ({', '.join(detail)})" if detail else ""
    return f"{model}{bracket}, {cores} cores"


def today() -> str:
    """Today as an ISO date, ``2026-12-20``."""
    return datetime.date.today().isoformat()
