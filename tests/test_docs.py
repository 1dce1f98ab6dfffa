"""Documentation matches the code: every hook documented, every built-in method in docs/methods.md."""

import inspect
from pathlib import Path

from sphkit import hookspecs
from sphkit.plugins import get_registry

ROOT = Path(__file__).resolve().parents[1]


def test_every_hook_has_a_docstring():
    hooks = [f for n, f in inspect.getmembers(hookspecs, inspect.isfunction) if n.startswith("sphkit_")]
    assert hooks
    for f in hooks:
        assert f.__doc__ and f.__doc__.strip(), f.__name__


def test_every_builtin_method_is_in_the_methods_doc():
    text = (ROOT / "docs" / "methods.md").read_text()
    for e in get_registry().entries():
        if e.cls.__module__.startswith("sphkit_plugins"):
            assert f"`{e.name}`" in text, f"{e.kind} {e.name} missing from docs/methods.md"


def test_every_builtin_parameter_has_a_description():
    for e in get_registry().entries():
        for name, f in e.cls.model_fields.items():
            assert f.description, f"{e.kind} {e.name}: parameter {name!r} has no description"
