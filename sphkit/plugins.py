"""The plugin manager, built lazily (never at import time).

``get_registry()`` builds a :class:`pluggy.PluginManager` on first use, loads
every plugin announced in the ``sphkit`` entry-point group (the built-ins
included), checks that each hook implementation names a real hook
(a misspelled hook fails loudly) and fills one :class:`Registry`.
"""

from __future__ import annotations

import pluggy

from . import hookspecs
from .registry import Registry

_pm: pluggy.PluginManager | None = None
_registry: Registry | None = None


def get_plugin_manager() -> pluggy.PluginManager:
    global _pm
    if _pm is None:
        pm = pluggy.PluginManager("sphkit")
        pm.add_hookspecs(hookspecs)
        pm.load_setuptools_entrypoints("sphkit")
        pm.check_pending()
        _pm = pm
    return _pm


def register_plugin(plugin, name: str | None = None):
    """Register a plugin object or module at run time (as a test or a script would)."""
    global _registry
    pm = get_plugin_manager()
    pm.register(plugin, name=name)
    pm.check_pending()
    _registry = None
    return plugin


def unregister_plugin(plugin):
    global _registry
    get_plugin_manager().unregister(plugin)
    _registry = None


def _source_of(pm, plugin) -> str:
    for p, dist in pm.list_plugin_distinfo():
        if p is plugin:
            return f"{dist.project_name} {dist.version} ({pm.get_name(plugin)})"
    return pm.get_name(plugin) or repr(plugin)


def get_registry() -> Registry:
    """The registry of every installed method (built once, on first call)."""
    global _registry
    if _registry is None:
        pm = get_plugin_manager()
        reg = Registry()
        for impl in pm.hook.sphkit_register.get_hookimpls():
            reg._source = _source_of(pm, impl.plugin)
            impl.function(registry=reg)
        reg._source = "<direct>"
        _registry = reg
    return _registry
