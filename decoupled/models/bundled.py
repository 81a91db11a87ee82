"""The models that ship with the package.

All four are generated from code (``python -m decoupled.models`` rewrites
them); the committed files are kept identical to what the generators produce,
which the tests check. In the repository they live in the top-level
``urdf/`` folder, which the build installs as the package ``decoupled.urdf``
(``package-dir`` in pyproject.toml), so an installed copy finds them with
:mod:`importlib.resources` from any working directory, editable or not.
"""

from __future__ import annotations

import atexit
import contextlib
import importlib.resources
from pathlib import Path

from decoupled.errors import InputError, ModelError
from decoupled.fileio import make_folder, write_text
from decoupled.models import kr16, spatial_2r
from decoupled.models.urdf_writer import to_urdf

GENERATORS = {
    "2r_coupled": spatial_2r.coupled_arm,
    "2r_decoupled": spatial_2r.decoupled_arm,
    "kr16_original": kr16.original_arm,
    "kr16_decoupled": kr16.decoupled_arm,
}

BUNDLED_MODELS = tuple(GENERATORS)
"""Names accepted by :func:`decoupled.models.load_model` in place of a path."""

URDF_PACKAGE = "decoupled.urdf"
"""The package whose data files are the bundled URDFs (``urdf/`` in the repository)."""

# Files of a package imported from a zip archive are extracted once, for Drake's
# parser, and removed at exit.
_extracted = contextlib.ExitStack()
atexit.register(_extracted.close)


def urdf_directory():
    """The installed ``decoupled.urdf`` package's files (a Traversable; a
    Path unless the package is imported from an archive)."""
    try:
        return importlib.resources.files(URDF_PACKAGE)
    except ModuleNotFoundError:
        raise ModelError(f"the bundled models are not installed (no package "
                         f"{URDF_PACKAGE}); reinstall decoupled") from None


def bundled_path(name: str) -> Path:
    """The file of bundled model ``name`` on the file system."""
    resource = urdf_directory() / f"{name}.urdf"
    if isinstance(resource, Path):
        return resource
    return _extracted.enter_context(importlib.resources.as_file(resource))


def is_bundled(path) -> bool:
    """Whether ``path`` is the installed file of one of the bundled models
    (a copy elsewhere is the user's model, not the package's)."""
    path = Path(path)
    for name in BUNDLED_MODELS:
        try:
            if path.resolve() == bundled_path(name).resolve():
                return True
        except OSError:
            continue
    return False


def source_directory() -> Path:
    """The repository's ``urdf/`` folder, which ``python -m decoupled.models``
    rewrites by default: only when the package is installed editable from a
    checkout (an installed copy's files are not the source)."""
    directory = urdf_directory()
    if isinstance(directory, Path) and (directory.parent / "pyproject.toml").is_file():
        return directory
    raise InputError(f"the bundled models are installed in {directory}, not in a "
                     "checkout's urdf/ folder; give a folder to write to (--out DIR)")


def generated_urdf(name: str) -> str:
    """The URDF text that the generator of bundled model ``name`` produces."""
    generator = GENERATORS[name]
    return to_urdf(generator(), generator=f"python -m decoupled.models "
                   f"({generator.__module__}.{generator.__name__})")


def write_bundled(directory: Path | None = None) -> list[Path]:
    """Writes every bundled model into ``directory`` (default: the
    checkout's ``urdf/``, see :func:`source_directory`)."""
    directory = make_folder(directory if directory is not None else source_directory())
    return [write_text(directory / f"{name}.urdf", generated_urdf(name))
            for name in BUNDLED_MODELS]
