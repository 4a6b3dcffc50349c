"""``rtmr.make(name, **overrides)``: an environment wrapped for real-time planning, and its params.

Each registered name maps to an environment class. Overrides are routed by name to where they
belong: the wrapper's params (``delay``, ``plan_cost``), the wrapper itself (``plan_chunk``), the
environment's constructor (static, shape-defining settings: its keyword parameters) or its
``default_params`` (tunable, traced settings: the fields of its ``config_class``, or where it has
none the keyword parameters of ``default_params``). An unknown name or override is refused with
the list of what is allowed.

Environments from outside rtmr come in two ways, both usable wherever a name is (``rtmr train
--env``, ``rtmr evaluate RUN`` in a fresh process, ...):

* an import string ``package.module:Name``, where ``Name`` is a ``PlanningEnvironment`` subclass or
  a factory returning one (what ``register`` takes); the string itself is the registered name, so a
  run folder's config records it and any process rebuilds the environment from it. The working
  directory is searched too, so ``my_room.py`` beside you is ``my_room:Room``;
* an installed package's entry points in the group ``rtmr.envs`` (``MyRoom-v0 =
  my_package.room:Room``), which appear in ``names()``.

A name may carry default settings (``register("Warehouse-v1", loader, plan_view="ahead")``): a
new version of an environment is a new name with the settings that changed, so a run trained on
an older version keeps its environment exactly (its config names the version). A name without
its version (``warehouse``) means the newest one.
"""

from __future__ import annotations

import dataclasses
import functools
import inspect
from collections.abc import Callable
from typing import Any

from rtmr.core.validation import ConfigError
from rtmr.core.realtime import RealTimeEnv, RealTimeParams, make_params
from rtmr.versions import VERSIONS

_REGISTRY: dict[str, Callable[[], type]] = {}
_DEFAULTS: dict[str, dict[str, Any]] = {}
_WRAPPER_PARAMS = ("delay", "plan_cost")
#: The wrapper's settings that fix the compiled program (the rest of its settings are traced).
WRAPPER_STATIC = ("plan_chunk", "planner")


def register(name: str, loader: Callable[[], type], **defaults: Any) -> None:
    """Register ``name`` for the environment class that ``loader()`` returns (imported lazily),
    with ``defaults``: settings this name applies unless ``make`` overrides them."""
    _REGISTRY[name] = loader
    _DEFAULTS[name] = dict(defaults)


#: The entry-point group whose entries an installed package registers (``name = module:attr``).
ENTRY_POINTS = "rtmr.envs"
_entry_points_loaded = False


def environment_class(obj: Any, where: str) -> type:
    """``obj`` as an environment class: a ``PlanningEnvironment`` subclass as it is, a factory
    (any other callable) by calling it; ConfigError naming ``where`` otherwise."""
    from rtmr.core.realtime import PlanningEnvironment

    if isinstance(obj, type) and issubclass(obj, PlanningEnvironment):
        return obj
    if callable(obj) and not isinstance(obj, type):
        got = obj()
        if isinstance(got, type) and issubclass(got, PlanningEnvironment):
            return got
        raise ConfigError(f"{where} is not allowed: its factory returned {got!r}, not a PlanningEnvironment subclass")
    raise ConfigError(f"{where} is not allowed: {obj!r} is not a PlanningEnvironment subclass or a factory returning one")


def import_attribute(spec: str, where: str) -> Any:
    """The object an import string ``package.module:Name`` names (``Name`` may be dotted); the
    working directory is searched after ``sys.path``. A one-line ConfigError, led by ``where``,
    names the module or attribute that is missing."""
    import importlib
    import os
    import sys

    module_name, _, attribute = spec.partition(":")
    if not module_name.strip() or not attribute.strip():
        raise ConfigError(f"{where} is not allowed: an outside object is 'package.module:Name'")
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as err:
        missing = err.name or module_name
        ours = module_name == missing or module_name.startswith(missing + ".")
        if ours and os.getcwd() not in sys.path:
            sys.path.append(os.getcwd())
            return import_attribute(spec, where)
        what = f"no module {missing!r}" if ours else f"module {module_name!r} needs {missing!r}, which is not installed"
        raise ConfigError(f"{where} is not allowed: {what} (not installed, nor in the working directory)") from None
    obj: Any = module
    for part in attribute.split("."):
        if not hasattr(obj, part):
            raise ConfigError(f"{where} is not allowed: module {module_name!r} has no attribute {attribute!r}")
        obj = getattr(obj, part)
    return obj


def import_environment(spec: str) -> type:
    """The environment class of an import string ``package.module:Name`` (``import_attribute``)."""
    where = f"env={spec!r}"
    return environment_class(import_attribute(spec, where), where)


#: Planner name -> a loader returning the planner (``rtmr.core.planner.Planner``).
_PLANNERS: dict[str, Callable[[], Any]] = {}


def register_planner(name: str, loader: Callable[[], Any]) -> None:
    """Register the planner ``name``: ``loader()`` returns a ``Planner`` (imported lazily)."""
    _PLANNERS[name] = loader


def planner_names() -> list[str]:
    return sorted(_PLANNERS)


def make_planner(spec: Any) -> Any:
    """A planner from its registered name, an import string ``package.module:Name`` (a
    ``Planner`` instance, subclass or factory), or a ``Planner`` itself; None stays None (the
    environment's own)."""
    from rtmr.core.planner import Planner

    if spec is None or isinstance(spec, Planner):
        return spec
    where = f"planner={spec!r}"
    if spec in _PLANNERS:
        return _PLANNERS[spec]()
    if not (isinstance(spec, str) and ":" in spec):
        raise ConfigError(f"{where} is not allowed: registered planners are {', '.join(planner_names())}, "
                          "or give package.module:Name")
    obj = import_attribute(spec, where)
    if isinstance(obj, type):
        got = obj() if issubclass(obj, Planner) else None
    else:
        got = obj() if callable(obj) and not isinstance(obj, Planner) else obj
    if not isinstance(got, Planner):
        raise ConfigError(f"{where} is not allowed: {obj!r} is not a Planner, a Planner subclass or a factory of one")
    return got


def _load_entry_points() -> None:
    """Register every ``rtmr.envs`` entry point of the installed packages (once; a name rtmr
    already has is kept)."""
    global _entry_points_loaded
    if _entry_points_loaded:
        return
    _entry_points_loaded = True
    from importlib.metadata import entry_points

    for ep in entry_points(group=ENTRY_POINTS):
        if ep.name not in _REGISTRY:
            register(ep.name, lambda ep=ep: environment_class(ep.load(), f"entry point {ep.name} = {ep.value}"))


def defaults(name: str) -> dict[str, Any]:
    """The settings that the registered ``name`` applies by default (``register``)."""
    return dict(_DEFAULTS[_canonical(name)])


def names() -> list[str]:
    """Every registered name, the installed packages' ``rtmr.envs`` entry points included (import
    strings appear once a process has used them)."""
    _load_entry_points()
    return sorted(_REGISTRY)


def family(name: str) -> str:
    """The registered name without its version: ``Warehouse-v2`` -> ``Warehouse``; an import
    string's attribute (``my_room:Room`` -> ``Room``)."""
    if ":" in name:
        name = name.rpartition(":")[2].rpartition(".")[2]
    base, _, version = name.rpartition("-v")
    return base if base and version.isdigit() else name


def _default_values(cls: type) -> dict[str, Any]:
    """Every setting of ``cls`` that has a default: its constructor's keywords and its tunable
    settings (the fields of ``config_class``, or the keywords of ``default_params``)."""
    out = {}
    for fn in (cls.__init__, cls.default_params):
        for p in inspect.signature(fn).parameters.values():
            if p.name != "self" and p.default is not inspect.Parameter.empty:
                out[p.name] = p.default
    if cls.config_class is not None:
        for f in dataclasses.fields(cls.config_class):
            if f.default is not dataclasses.MISSING:
                out[f.name] = f.default
    return out


def identity(name: str, plan_cost: float = 0.01, options: dict[str, Any] | None = None) -> tuple[str, dict[str, Any]]:
    """The registered name and the settings that differ from it, of an environment configured as
    ``name`` with r^p ``plan_cost`` and ``options``: of every version of ``name``'s family, the
    one whose settings leave the fewest differences (the newest on a tie), so a configuration that
    equals a registered version is recorded under that version with ``{}``. r^p is ``plan_cost``
    among the differences when it is not the paper's 0.01.

    >>> identity("Warehouse-v1", options={"collision_refund": 1.0})
    ('Warehouse-v2', {})
    """
    key = _canonical(name)
    cls = _REGISTRY[key]()
    base = {**_default_values(cls), "plan_cost": 0.01}
    wanted = {**base, **_DEFAULTS[key], **(options or {}), "plan_cost": float(plan_cost)}
    best: tuple[int, int, str, dict[str, Any]] | None = None
    for other in _REGISTRY:
        if family(other) != family(key) or _REGISTRY[other]() is not cls:
            continue
        theirs = {**base, **_DEFAULTS[other]}
        diff = {k: v for k, v in sorted(wanted.items()) if k not in theirs or theirs[k] != v}
        version = int(other.rpartition("-v")[2]) if other.rpartition("-v")[2].isdigit() else 0
        rank = (len(diff), -version)
        if best is None or rank < best[:2]:
            best = (*rank, other, diff)
    assert best is not None
    return best[2], best[3]


def _keywords(fn: Callable) -> list[str]:
    return [p for p in inspect.signature(fn).parameters if p != "self"]


def _tunable(cls: type) -> list[str]:
    """The settings ``cls.default_params`` accepts."""
    if cls.config_class is not None:
        return [f.name for f in dataclasses.fields(cls.config_class)]
    return _keywords(cls.default_params)


def canonical(name: str) -> str:
    """The registered spelling of ``name`` (case-insensitive; without a version, the newest);
    ConfigError if unknown."""
    return _canonical(name)


def settings(name: str) -> dict[str, list[str]]:
    """The overrides ``make(name, ...)`` accepts, by where they go: ``wrapper``, ``static`` (the
    environment's constructor) and ``tunable`` (its traced params)."""
    cls = _REGISTRY[_canonical(name)]()
    return {
        "wrapper": list(_WRAPPER_PARAMS) + list(WRAPPER_STATIC),
        "static": _keywords(cls.__init__),
        "tunable": _tunable(cls),
    }


def make(name: str, **overrides: Any) -> tuple[RealTimeEnv, RealTimeParams]:
    """Build the real-time environment ``name`` with ``overrides``; returns ``(env, params)``."""
    key = _canonical(name)
    cls = _REGISTRY[key]()
    static_keys = _keywords(cls.__init__)
    param_keys = _tunable(cls)
    allowed = list(_WRAPPER_PARAMS) + list(WRAPPER_STATIC) + static_keys + param_keys
    unknown = [k for k in overrides if k not in allowed]
    if unknown:
        raise ConfigError(f"{key} has no setting {', '.join(unknown)}; allowed: {', '.join(sorted(allowed))}")
    overrides = {**_DEFAULTS[key], **overrides}
    static = {k: v for k, v in overrides.items() if k in static_keys}
    tunable = {k: v for k, v in overrides.items() if k in param_keys}
    wrapper = {k: v for k, v in overrides.items() if k in WRAPPER_STATIC}
    if "planner" in wrapper:
        wrapper["planner"] = make_planner(wrapper["planner"])
    env = cls(**static)
    env_params = env.default_params(**tunable)
    params = make_params(env_params, overrides.get("delay", 2), overrides.get("plan_cost", 0.01))
    return RealTimeEnv(env, **wrapper), params


def _canonical(name: str) -> str:
    if name in _REGISTRY:
        return name
    if ":" in name:  # an outside environment: the import string is its name
        cls = import_environment(name)
        register(name, lambda: cls)
        return name
    _load_entry_points()
    if name in _REGISTRY:
        return name
    lowered = {k.lower(): k for k in _REGISTRY}
    if name.lower() in lowered:
        return lowered[name.lower()]
    versions = [(int(k.rsplit("-v", 1)[1]), k) for k in _REGISTRY
                if k.lower().rsplit("-v", 1)[0] == name.lower() and k.rsplit("-v", 1)[1].isdigit()]
    if versions:
        return max(versions)[1]
    raise ConfigError(f"unknown environment {name!r}; registered: {', '.join(names())}")


def _toy_maze() -> type:
    from rtmr.envs.toy_maze import ToyMaze

    return ToyMaze


register("ToyMaze-v0", _toy_maze)


def _navix(name: str) -> type:
    from rtmr.envs.navix.adapter import bound  # navix itself is imported when the class is built

    return bound(name)


def _gridworld_planner(name: str) -> Any:
    from rtmr.envs.gridworld import planners

    return {"bfs": planners.GridBFS, "bfs-host": planners.GridBFSHost}[name]()


for _planner in ("bfs", "bfs-host"):
    register_planner(_planner, functools.partial(_gridworld_planner, _planner))


def _mppi() -> Any:
    from rtmr.envs.glide import MPPI

    return MPPI()  # S, H, I: the environment's plan_samples, plan_horizon, plan_iterations


register_planner("mppi", _mppi)


def register_navix(name: str) -> None:
    """Register the Navix environment ``name`` under the same name (``rtmr.envs.navix``; navix is
    imported when it is first made)."""
    register(name, functools.partial(_navix, name))


for _name in ("Navix-Empty-Random-8x8-v0", "Navix-Dynamic-Obstacles-6x6-Random-v0"):  # rtmr.envs.navix.NAVIX_NAMES
    register_navix(_name)


def _warehouse() -> type:
    from rtmr.envs.warehouse import Warehouse

    return Warehouse


def _evade() -> type:
    from rtmr.envs.evade import Evade

    return Evade


def _glide() -> type:
    from rtmr.envs.glide import Glide

    return Glide


# Every version of the paper's environments and of Glide, with what each changes: rtmr.versions.
# Glide's planner is ``mppi`` (which reports its work, for ``rtmr latency --by work``); the
# environment's own planner is the same MPPI.
for _name, _settings in VERSIONS.items():
    if _name.startswith("Glide"):
        register(_name, _glide, planner="mppi", **_settings)
    else:
        register(_name, _warehouse if _name.startswith("Warehouse") else _evade, **_settings)
