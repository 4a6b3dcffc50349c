"""The versions of the paper's two environments and of Glide: one home for what each version
changes and for which one is the newest (the version a name without ``-vN`` means).

It imports nothing, so any module (configurations included) can name the newest version without
importing the environments. ``rtmr.registry`` registers every entry of ``VERSIONS``; each version is the class's
defaults plus its settings, so a run trained on an older version keeps its environment exactly
(its config names the version).

- **v0**: the plan channel draws the whole path (``plan_view="line"``), as the first runs were trained.
- **v1**: it draws the part ahead of the agent only, since the paired A/B of
  ``docs/results/medium/README.md`` (Warehouse, deterministic time-outs of ``full`` 13.3 % -> 0.3 %).
- **v2**: v1, and a collision takes back the episode's positive progress (``collision_refund=1.0``),
  so a collision never pays better than a time-out at the same place; chosen with r^p = 0.01 by
  the rules written before the reward grid (``docs/results/rewards/README.md``).
- **Glide-v0**: the class's defaults (a 32-pixel, 64-unit view, 16 disks drawn 16 units away).
- **Glide-v1**: a 16-pixel (32-unit) view, 10 disks drawn 8 units away: the world the scripted
  screen chose by its rule written first (``docs/results/glide/README.md``), the only view of its
  grid at which one plan is not enough (2.54 plans without disks) and Avoid is safer than Freeze.
"""

from __future__ import annotations

from typing import Any

#: Registered name -> the settings it applies over the environment class's defaults.
VERSIONS: dict[str, dict[str, Any]] = {}
for _family in ("Warehouse", "Evade"):
    VERSIONS[f"{_family}-v0"] = {}
    VERSIONS[f"{_family}-v1"] = {"plan_view": "ahead"}
    VERSIONS[f"{_family}-v2"] = {"plan_view": "ahead", "collision_refund": 1.0}
VERSIONS["Glide-v0"] = {}
VERSIONS["Glide-v1"] = {"view_size": 16, "num_obstacles": 10, "obstacle_clearance": 8.0}


def _newest(family: str) -> str:
    return max((n for n in VERSIONS if n.split("-v")[0] == family), key=lambda n: int(n.rsplit("-v", 1)[1]))


#: A reproduction's folder name -> the newest registered version of that environment.
NEWEST: dict[str, str] = {"warehouse": _newest("Warehouse"), "evade": _newest("Evade"), "glide": _newest("Glide")}
