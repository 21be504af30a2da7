"""Build of ``ompl_social._native``, the native core (sources in ``native/``).

Everything else of the package is declared in ``pyproject.toml``; this file only adds the
C++ extension, which setuptools compiles for ``pip install .``, ``pip install -e .`` (in
place, beside ``ompl_social/__init__.py``) and ``pip wheel .``. A C++17 compiler is the only
system requirement: the build requirements of ``pyproject.toml`` give

* nanobind 2.10.2 (ABI 17, the ABI of the ompl 2.0.1 wheel), whose ``nb_combined.cpp`` is
  compiled into the extension;
* the ompl 2.0.1 wheel, whose ``libompl.so`` the extension links against (found at build
  time; at run time through the rpath ``$ORIGIN/../ompl`` or, in an editable install,
  because ``ompl.base`` is imported first and has loaded it);
* Boost's and Eigen's headers (``boost-headers``, ``cmeel-eigen``), which OMPL's headers
  include (``SpaceInformation.h`` reaches ``Eigen/Core`` through ``ProjectionEvaluator.h``).

OMPL's own headers are vendored (``native/third_party/ompl-2.0.1``); ``ompl/config.h`` is
generated from its ``config.h.in``. Flags: ``-D_GLIBCXX_USE_CXX11_ABI=0`` (the wheel's
string ABI), ``-fvisibility=hidden`` (nanobind), ``-ffp-contract=off`` (sums round exactly as
Python's, so both backends give the same costs).

Set ``OMPL_SOCIAL_NO_NATIVE=1`` to build without the extension (the Python backend only).
"""

from __future__ import annotations

import importlib.metadata
import importlib.util
import os
import re
from pathlib import Path

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

ROOT = Path(__file__).resolve().parent
NATIVE = Path("native")
OMPL_SRC = NATIVE / "third_party" / "ompl-2.0.1" / "src"
OMPL_VERSION = (2, 0, 1)
SOURCES = [str(NATIVE / "src" / "module.cpp")]
DEPENDS = [str(p) for p in sorted((NATIVE / "src").glob("*.hpp"))] if (ROOT / NATIVE).is_dir() \
    else []
CXXFLAGS = ["-std=c++17", "-fvisibility=hidden", "-D_GLIBCXX_USE_CXX11_ABI=0", "-O2",
            "-ffp-contract=off", "-fno-strict-aliasing", "-g0", "-DNDEBUG"]


def _package_dir(name: str) -> Path:
    spec = importlib.util.find_spec(name)
    if spec is None or spec.origin is None:
        raise RuntimeError(f"building ompl_social._native needs the {name!r} package "
                           "(a build requirement in pyproject.toml)")
    return Path(spec.origin).parent


def _eigen_include() -> Path:
    """Eigen's headers from the ``cmeel-eigen`` distribution (``cmeel.prefix/include/eigen3``)."""
    try:
        dist = importlib.metadata.distribution("cmeel-eigen")
    except importlib.metadata.PackageNotFoundError:
        raise RuntimeError("building ompl_social._native needs 'cmeel-eigen' (a build "
                           "requirement in pyproject.toml)") from None
    inc = Path(str(dist.locate_file("cmeel.prefix/include/eigen3")))
    if not (inc / "Eigen" / "Core").exists():
        raise RuntimeError(f"cmeel-eigen has no Eigen/Core under {inc}")
    return inc


def _config_h(build_temp: Path) -> Path:
    """``ompl/config.h`` from OMPL's ``config.h.in`` (2.0.1, no FLANN / SPOT / NumPy)."""
    text = (ROOT / OMPL_SRC / "ompl" / "config.h.in").read_text()
    major, minor, patch = OMPL_VERSION
    subs = {"PROJECT_VERSION": f"{major}.{minor}.{patch}", "PROJECT_VERSION_MAJOR": str(major),
            "PROJECT_VERSION_MINOR": str(minor), "PROJECT_VERSION_PATCH": str(patch)}
    text = re.sub(r"@(\w+)@", lambda m: subs[m.group(1)], text)
    text = re.sub(r"#cmakedefine01 (\w+)", r"#define \1 0", text)
    inc = build_temp / "native-include"
    (inc / "ompl").mkdir(parents=True, exist_ok=True)
    out = inc / "ompl" / "config.h"
    if not out.exists() or out.read_text() != text:
        out.write_text(text)
    return inc


class BuildNative(build_ext):
    """build_ext that finds nanobind, Boost and the ompl wheel when it runs."""

    def build_extension(self, ext: Extension) -> None:
        nb_dir = _package_dir("nanobind")
        ompl_dir = _package_dir("ompl")
        boost_inc = _package_dir("boost_headers") / "include"
        lib = ompl_dir / "libompl.so"
        if not lib.exists():
            raise RuntimeError(f"the ompl wheel has no {lib}")
        ext.sources = [*SOURCES, str(nb_dir / "src" / "nb_combined.cpp")]
        ext.include_dirs = [str(_config_h(Path(self.build_temp))), str(OMPL_SRC),
                            str(nb_dir / "include"), str(nb_dir / "ext" / "robin_map" / "include"),
                            str(boost_inc), str(_eigen_include())]
        ext.extra_compile_args = CXXFLAGS
        ext.extra_link_args = [str(lib), "-Wl,-rpath,$ORIGIN/../ompl",
                               f"-Wl,-rpath-link,{ompl_dir}:{ompl_dir.parent / 'ompl.libs'}"]
        super().build_extension(ext)


ext_modules = [] if os.environ.get("OMPL_SOCIAL_NO_NATIVE") else [
    Extension("ompl_social._native", sources=SOURCES, depends=DEPENDS, language="c++")]
setup(ext_modules=ext_modules, cmdclass={"build_ext": BuildNative})
