"""Names a package serves on first use (PEP 562), so importing it loads no heavy stack.

A package's ``__init__`` maps each lazy name to the module that defines it and takes its
module-level ``__getattr__`` and ``__dir__`` from :func:`lazy_names`; the first access
imports the home module and caches the value in the package.

>>> import types
>>> pkg = types.ModuleType("pkg")
>>> pkg.__getattr__, pkg.__dir__ = lazy_names(vars(pkg), {"sqrt": "math"})
>>> pkg.__getattr__("sqrt")(4.0), "sqrt" in vars(pkg)
(2.0, True)
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from typing import Any

__all__ = ["lazy_names"]


def lazy_names(namespace: dict[str, Any], homes: Mapping[str, str]
               ) -> tuple[Callable[[str], object], Callable[[], list[str]]]:
    """``__getattr__`` and ``__dir__`` for a package whose ``globals()`` is ``namespace``,
    serving each name of ``homes`` from the module (absolute name) it maps to."""

    def getattr_(name: str) -> object:
        home = homes.get(name)
        if home is None:
            raise AttributeError(f"module {namespace['__name__']!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(home), name)
        namespace[name] = value
        return value

    def dir_() -> list[str]:
        return sorted(set(namespace) | set(homes))

    return getattr_, dir_
