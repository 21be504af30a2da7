"""The examples in the docstrings run and print what they show (``doctest``).

Modules are imported by their installed names (``ompl_social.hardware.bridge``, not
``hardware.bridge``), so the package-dir mapping of ``objectives/`` and ``hardware/`` is
what is tested.
"""

from __future__ import annotations

import doctest
import importlib
import pkgutil

import pytest

import ompl_social
import ompl_social.hardware
import ompl_social.objectives


def _modules() -> list[str]:
    names = set()
    # objectives/ and hardware/ live outside ompl_social/: walk their own paths too
    for pkg in (ompl_social, ompl_social.objectives, ompl_social.hardware):
        names.add(pkg.__name__)
        names.update(m.name for m in pkgutil.walk_packages(pkg.__path__,
                                                           prefix=pkg.__name__ + "."))
    # ``python -m ompl_social`` runs the CLI;
    # the compiled core (``_native``) is private: it is loaded through
    # ``objectives.backend.native_module``, which loads OMPL's libompl.so first
    return sorted(n for n in names
                  if not n.endswith("__main__") and not n.rpartition(".")[2].startswith("_"))


MODULES = _modules()


def test_every_stage_is_collected():
    for stage in ("model", "scene", "planning", "cruising", "experiments", "viz", "cli",
                  "objectives", "hardware"):
        assert any(m.startswith(f"ompl_social.{stage}.") for m in MODULES), stage


def test_the_docstrings_have_examples():
    # a guard against a collection that silently finds nothing to run
    total = sum(len(doctest.DocTestFinder().find(importlib.import_module(m)))
                for m in MODULES)
    assert total > 30


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS,
                             verbose=False, report=False)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples failed"
