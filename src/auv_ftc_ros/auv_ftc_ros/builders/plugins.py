"""Controllers found by name: every :class:`auv_ftc_ros.api.ControllerPlugin` registered under
the entry-point group ``auv_ftc.controllers`` (the packaging convention pytest, Dask and colcon
use for their extensions), the four built-ins included (``setup.py``).

A plug-in that fails to import, or is not a ``ControllerPlugin`` of its entry point's name, is
not installed: using it by name is refused with its error (exit 2, before anything runs or is
written); an unknown name is refused with the list of what is installed.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from auv_ftc_ros.core.controllers.plugin import ControllerContext, ControllerPlugin
from auv_msgs_py.params import Params, ParamSpec, ScenarioError, dataclass_from, specs_from_fields

ENTRY_POINT_GROUP = "auv_ftc.controllers"
BUILTIN_CONTROLLERS = ("fxtnn", "baseline", "los_pid", "open_loop")  # listed first, in this order
_NAME = re.compile(r"[a-z][a-z0-9_]*\Z")


@dataclass(frozen=True)
class Registry:
    """What is installed: usable plug-ins by name, and the broken ones with their error."""

    plugins: dict[str, ControllerPlugin]
    broken: dict[str, str]


_REGISTRY: Registry | None = None
_ON_REFRESH: list[Callable[[], None]] = []


def on_refresh(callback: Callable[[], None]) -> None:
    """Call ``callback`` when the registry is looked up again (caches built from it)."""
    _ON_REFRESH.append(callback)


def registry(refresh: bool = False) -> Registry:
    """The installed controllers (looked up once per process unless ``refresh``, e.g. after a
    package was installed into the running interpreter's path).
    """
    global _REGISTRY
    if _REGISTRY is not None and not refresh:
        return _REGISTRY
    for callback in _ON_REFRESH:
        callback()
    from importlib.metadata import entry_points

    plugins: dict[str, ControllerPlugin] = {}
    broken: dict[str, str] = {}
    where: dict[str, str] = {}
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        origin = f"entry point {ep.name} = {ep.value}" + (
            f" of {ep.dist.name}" if ep.dist is not None else ""
        )
        if ep.name in where:
            broken[ep.name] = f"two packages register it ({where[ep.name]}; {origin})"
            plugins.pop(ep.name, None)
            continue
        where[ep.name] = origin
        try:
            obj = ep.load()
        except Exception as exc:  # any error of a user's package at import
            broken[ep.name] = f"{origin} fails to import: {type(exc).__name__}: {exc}"
            continue
        if not isinstance(obj, ControllerPlugin) or obj.name != ep.name:
            broken[ep.name] = f"{origin} is not a ControllerPlugin named {ep.name!r}"
        elif not _NAME.match(obj.name):
            broken[ep.name] = f"{origin}: a name is lower case, digits and _, got {obj.name!r}"
        elif obj.law is None and obj.build is None:
            broken[ep.name] = f"{origin} has neither a law nor a build hook"
        else:
            plugins[ep.name] = obj
    _REGISTRY = Registry(plugins, broken)
    return _REGISTRY


def controller_names() -> tuple[str, ...]:
    """The installed controllers: the built-ins first, then the plug-ins by name."""
    found = registry().plugins
    builtin = [n for n in BUILTIN_CONTROLLERS if n in found]
    return (*builtin, *sorted(n for n in found if n not in BUILTIN_CONTROLLERS))


def find_plugin(name: str) -> ControllerPlugin:
    """The installed controller ``name``.

    Raises:
        ScenarioError: an unknown name (listing what is installed) or a broken plug-in (its
            error).

    """
    reg = registry()
    if name in reg.plugins:
        return reg.plugins[name]
    if name in reg.broken:
        raise ScenarioError(f"controller {name!r}: {reg.broken[name]}")
    installed = ", ".join(controller_names())
    hint = f" (not usable: {', '.join(sorted(reg.broken))})" if reg.broken else ""
    raise ScenarioError(
        f"unknown controller {name!r}; installed: {installed}{hint}. A plug-in registers under "
        f"the entry-point group {ENTRY_POINT_GROUP!r} (docs/your-controller.md)"
    )


def plugin_specs(name: str, variant: str = "practical") -> list[ParamSpec]:
    """The parameters of controller ``name`` (its gains' fields, ``PREFIX.FIELD``)."""
    plugin = find_plugin(name)
    if plugin.param_specs is not None:
        return plugin.param_specs(variant)
    return specs_from_fields(plugin.gains, plugin.param_prefix)


def build_plugin(name: str, p: Params, context: ControllerContext) -> Any:
    """Controller ``name`` built from the controller's parameters ``p``: a
    :class:`auv_ftc_ros.core.controllers.base.Controller` for the single-run loop and the node.
    """
    from auv_ftc_ros.core.controllers.plugin import PluginController

    plugin = find_plugin(name)
    if plugin.build is not None:
        return plugin.build(p, context)
    gains = dataclass_from(p, plugin.gains, plugin.param_prefix)
    return PluginController(plugin, gains, context)
