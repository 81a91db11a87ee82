"""Compiling a loop's C into a shared library, once per machine.

The library is the generated C (:mod:`decoupled.compiled.c_code`) with
``native_integrator.c``, built by the system's C compiler (``$CC``, else
``cc``) into :func:`cache_dir`, named by a hash of its source, compiler and
flags, written atomically (two processes may build the same one), and
loaded with ctypes, its entry points (``initialize``, ``evaluate``,
``outputs``, ``advance_to``: see ``native_integrator.c``) typed. Without a compiler,
:func:`compiler` raises an InputError that says so.
"""

from __future__ import annotations

import ctypes
import functools
import hashlib
import os
import pathlib
import platform
import shutil
import subprocess
import tempfile

from decoupled.errors import InputError


class BuildError(InputError):
    """The native engine cannot build or load a loop here (compiler, cache)."""

FLAGS = ("-O2", "-std=c99", "-fPIC", "-shared", "-ffp-contract=off", "-fno-math-errno")
"""``-ffp-contract=off``: no fused multiply-adds, which would round
differently from Drake's arithmetic; ``-fno-math-errno``: the math functions
are pure (no errno), so repeated calls are computed once."""

@functools.cache
def shipped_source(name: str) -> str:
    """The text of the C file ``name`` shipped beside this module (the
    integrator, the rigid-body dynamics)."""
    return pathlib.Path(__file__).with_name(name).read_text()


def cache_dir() -> pathlib.Path:
    """Where compiled loops are kept: ``$DECOUPLED_CACHE``, else
    ``$XDG_CACHE_HOME/decoupled`` (``~/.cache/decoupled``), subfolder native/."""
    root = os.environ.get("DECOUPLED_CACHE")
    if not root:
        xdg = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"),
                                                               ".cache")
        root = os.path.join(xdg, "decoupled")
    return pathlib.Path(root) / "native"


def compiler() -> str:
    """The C compiler: ``$CC`` (its first word), else ``cc``; InputError if absent."""
    name = (os.environ.get("CC") or "cc").split()[0]
    path = _which(name)
    if path is None:
        raise InputError(f"the native engine needs a C compiler: {name!r} was not found "
                         "(install gcc or set CC), or use the compiled engine")
    return path


@functools.lru_cache(maxsize=8)
def _which(name: str) -> str | None:
    """``shutil.which``, looked up once per name (every run asks)."""
    return shutil.which(name)


_LIBRARIES: dict[str, ctypes.CDLL] = {}


def _build(cc: str, source: str, shared: pathlib.Path) -> None:
    """Compiles ``source`` into ``shared``, atomically (another process may
    be building the same library)."""
    folder = shared.parent
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=folder) as work:
            c_file = pathlib.Path(work) / "loop.c"
            c_file.write_text(source)
            built = pathlib.Path(work) / "loop.so"
            done = subprocess.run([cc, *FLAGS, "-o", str(built), str(c_file), "-lm"],
                                  capture_output=True, text=True)
            if done.returncode != 0:
                lines = done.stderr.strip().splitlines() or ["no message"]
                first = next((line for line in lines if "error" in line), lines[-1])
                raise BuildError(f"the native engine could not compile a loop with {cc}: "
                                 f"{first.strip()}")
            os.replace(built, shared)
    except OSError as e:
        raise BuildError(f"the native engine could not write its compiled loops to {folder} "
                         f"({e.strerror or e}); set DECOUPLED_CACHE to a writable folder, or "
                         "use the compiled engine") from None


def library(source: str) -> ctypes.CDLL:
    """``source`` with the integrator, compiled (once per machine) and loaded."""
    # The integrator's text itself, not an #include of its path: the library's
    # name then depends on what is compiled, not on where the package lives.
    full = source + "\n" + shipped_source("native_integrator.c")
    cc = compiler()
    key = hashlib.sha256("\0".join([full, cc, platform.machine(), *FLAGS])
                         .encode()).hexdigest()[:24]
    if key in _LIBRARIES:
        return _LIBRARIES[key]
    shared = cache_dir() / f"loop_{key}.so"
    if not shared.exists():
        _build(cc, full, shared)
    try:
        lib = ctypes.CDLL(str(shared))
    except OSError as e:
        raise BuildError(f"the native engine could not load {shared} ({e}); delete it to have "
                         "it built again, or use the compiled engine") from None
    pointer = ctypes.POINTER(ctypes.c_double)
    lib.initialize.restype = ctypes.c_long
    lib.initialize.argtypes = [pointer] * 6
    lib.evaluate.restype = None
    lib.evaluate.argtypes = [pointer, ctypes.c_double, pointer, pointer, pointer]
    lib.outputs.restype = None
    lib.outputs.argtypes = [pointer, ctypes.c_double, pointer, pointer]
    lib.advance_to.restype = ctypes.c_long
    lib.advance_to.argtypes = [pointer, pointer, pointer, pointer, ctypes.c_double, pointer,
                               pointer, ctypes.c_long]
    _LIBRARIES[key] = lib
    return lib


def compiler_available() -> bool:
    """Whether :func:`compiler` finds one."""
    try:
        compiler()
    except InputError:
        return False
    return True
