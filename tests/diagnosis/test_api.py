"""Meta-test: every public module-level function and class of the diagnosis package, and every
public method of its classes, has a docstring; every module defines its error class.

A module of the list may be a package (``sensitivity``): then the names it re-exports from its
own submodules are checked, and its error class may live in one of them."""

from __future__ import annotations

import importlib
import inspect

import pytest

from coach_rig_ros.errors import CoachRigError

MODULES = ["doe", "response_surface", "selection", "discrepancy", "sensitivity", "explain",
           "config"]
TRIVIAL = {"to_dict", "from_dict", "validate", "k", "m", "n", "names", "rss", "cause",
           "log_likelihood", "parameter_names", "count", "n_runs", "families"}


def _defined_in(obj: object, mod: object) -> bool:
    """``obj`` is defined in the module ``mod`` or, for a package, in one of its submodules."""
    where, name = getattr(obj, "__module__", None), getattr(mod, "__name__", "")
    return isinstance(where, str) and (where == name or where.startswith(name + "."))


@pytest.mark.parametrize("name", MODULES)
def test_public_api_documented(name: str) -> None:
    mod = importlib.import_module(f"coach_rig_ros.diagnosis.{name}")
    assert mod.__doc__ and len(mod.__doc__) > 200
    missing = []
    for attr, obj in vars(mod).items():
        if attr.startswith("_") or not _defined_in(obj, mod):
            continue
        if not (inspect.isfunction(obj) or inspect.isclass(obj)):
            continue
        if not inspect.getdoc(obj):
            missing.append(attr)
        if inspect.isclass(obj):
            for m, f in vars(obj).items():
                if m.startswith("_") or m in TRIVIAL:
                    continue
                if (inspect.isfunction(f) or isinstance(f, property)) and not inspect.getdoc(f):
                    missing.append(f"{attr}.{m}")
    assert not missing, f"{name}: undocumented {missing}"


@pytest.mark.parametrize("name", [m for m in MODULES if m not in ("explain", "config")])
def test_module_error_class(name: str) -> None:
    mod = importlib.import_module(f"coach_rig_ros.diagnosis.{name}")
    errs = [o for o in vars(mod).values() if inspect.isclass(o) and issubclass(o, CoachRigError)
            and _defined_in(o, mod)]
    assert len(errs) == 1
