"""The native core (``ompl_social._native``, C++ sources in ``native/``) and the backend choice.

Two backends implement the planner's hot callbacks, with the same arithmetic and so the
same answers (tests/test_native.py):

``"native"``
    The VMD objective (:class:`~ompl_social.objectives.vmd_native.NativeVMDObjective`), the
    validity checker and the motion validator in C++, built against the ompl 2.0.1 wheel's
    own nanobind ABI so that OMPL's planners call them without entering Python. The
    default whenever the extension loads.
``"python"``
    The original Python classes (:class:`~ompl_social.objectives.vmd.VMDObjective`,
    :class:`~ompl_social.planning.validity.SocialValidityChecker`, ...); the fallback when
    the extension cannot load (not built, or built with another ABI), announced by one
    warning, once.

``OMPL_SOCIAL_BACKEND=python`` in the environment makes ``"python"`` the default.
"""

from __future__ import annotations

import importlib
import os
import warnings
from types import ModuleType

from ompl_social.errors import PlanningError

__all__ = ["BACKENDS", "default_backend", "native_module", "native_available",
           "resolve_backend"]

#: The accepted ``backend=`` values (None: :func:`default_backend`).
BACKENDS = ("native", "python")

_state: dict[str, ModuleType | str | None] = {}


def native_module() -> ModuleType | None:
    """``ompl_social._native``, or None (with one warning, once) when it cannot load."""
    if "module" in _state:
        mod = _state["module"]
        return mod if isinstance(mod, ModuleType) else None
    import ompl.base  # noqa: F401  (registers OMPL's classes and loads libompl.so first)

    try:
        mod = importlib.import_module("ompl_social._native")
    except ImportError as exc:
        _state["module"] = None
        _state["reason"] = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        warnings.warn(f"ompl_social: native core unavailable ({_state['reason']}); using the "
                      "Python backend", RuntimeWarning, stacklevel=2)
        return None
    _state["module"] = mod
    return mod


def native_available() -> bool:
    """Whether the native core loads (see :func:`native_module`)."""
    return native_module() is not None


def default_backend() -> str:
    """``$OMPL_SOCIAL_BACKEND`` when set to a backend name, else ``"native"``."""
    env = os.environ.get("OMPL_SOCIAL_BACKEND", "").strip().lower()
    return env if env in BACKENDS else "native"


def resolve_backend(backend: str | None = None) -> str:
    """The backend that will run: ``"native"`` when asked for (or by default) and loadable.

    Examples
    --------
    >>> resolve_backend("python")
    'python'
    >>> resolve_backend("fortran")
    Traceback (most recent call last):
    ...
    ompl_social.errors.PlanningError: unknown backend 'fortran'; accepted: native, python
    """
    b = default_backend() if backend is None else str(backend).strip().lower()
    if b not in BACKENDS:
        raise PlanningError(f"unknown backend {backend!r}; accepted: {', '.join(BACKENDS)}")
    if b == "native" and native_module() is None:
        return "python"
    return b
