"""The plugin manager, built lazily (never at import time).

``get_registry()`` builds a :class:`pluggy.PluginManager` on first use, loads
every plugin announced in the ``sphkit`` entry-point group (the built-ins
included), checks that each hook implementation names a real hook
(a misspelled hook fails loudly) and fills one :class:`Registry`.

A broken installed plugin (it cannot be imported, it implements a hook that does
not exist, its ``sphkit_register`` raises) is left out, not fatal: every other
method stays usable, the first use of the registry warns on stderr, and
``load_errors()`` (shown by ``sphkit plugins``) says which plugin failed and why.
A plugin registered at run time with :func:`register_plugin` fails loudly instead.
"""

from __future__ import annotations

import sys

import pluggy

from . import hookspecs
from .registry import Registry

_pm: pluggy.PluginManager | None = None
_registry: Registry | None = None
_errors: list[str] = []


def load_errors() -> list[str]:
    """One line per installed plugin that was left out, naming it and what went wrong."""
    get_plugin_manager()
    return list(_errors)


def _entry_points():
    import importlib.metadata

    for dist in importlib.metadata.distributions():
        for ep in dist.entry_points:
            if ep.group == "sphkit":
                yield dist, ep


def _unknown_hooks(pm):
    """{plugin: [hook names that no hookspec declares]}"""
    bad = {}
    for name in dir(pm.hook):
        hc = getattr(pm.hook, name)
        if name.startswith("_") or not isinstance(hc, pluggy.HookCaller) or hc.spec is not None:
            continue
        for impl in hc.get_hookimpls():
            if not impl.opts.get("optionalhook"):
                bad.setdefault(impl.plugin, []).append(name)
    return bad


def get_plugin_manager() -> pluggy.PluginManager:
    global _pm
    if _pm is None:
        pm = pluggy.PluginManager("sphkit")
        pm.add_hookspecs(hookspecs)
        _errors.clear()
        for dist, ep in _entry_points():
            try:
                ep.load()
            except Exception as e:  # a broken package must not take the others down
                _errors.append(f"plugin {ep.name!r} = {ep.value!r} (from {dist.metadata['Name']}) cannot be "
                               f"imported: {type(e).__name__}: {e}")
                pm.set_blocked(ep.name)
        pm.load_setuptools_entrypoints("sphkit")
        known = [n for n in dir(hookspecs) if n.startswith("sphkit_")]
        for plugin, names in _unknown_hooks(pm).items():
            _errors.append(f"plugin {pm.get_name(plugin)!r} implements {', '.join(map(repr, names))}, which "
                           f"is not a sphkit hook (hooks: {', '.join(known)}); the plugin is left out")
            pm.unregister(plugin)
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
            try:
                impl.function(registry=reg)
            except Exception as e:
                msg = f"plugin {pm.get_name(impl.plugin)!r}: sphkit_register raised {type(e).__name__}: {e}"
                if msg not in _errors:
                    _errors.append(msg)
        reg._source = "<direct>"
        _registry = reg
        for msg in _errors:
            print(f"warning: {msg}", file=sys.stderr)
    return _registry
