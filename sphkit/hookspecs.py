"""The hooks sphkit calls on its plugins (pluggy, project name ``"sphkit"``).

A plugin is a module or object with functions marked ``@sphkit.hookspecs.hookimpl``,
announced through the ``sphkit`` entry-point group in its ``pyproject.toml``::

    [project.entry-points.sphkit]
    myplugin = "mypackage.sphkit_plugin"

The built-in methods (``sphkit_plugins``) come in the same way.
"""

import pluggy

hookspec = pluggy.HookspecMarker("sphkit")
hookimpl = pluggy.HookimplMarker("sphkit")


@hookspec
def sphkit_register(registry):
    """Add methods to ``registry`` (a :class:`sphkit.registry.Registry`), e.g. ``registry.add_kernel(MyKernel)``."""
