"""The models that ship in the repository's ``urdf/`` folder.

All four are generated from code (``python -m decoupled.models`` rewrites
them); the committed files are kept identical to what the generators produce,
which the tests check.
"""

from __future__ import annotations

from pathlib import Path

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


def urdf_directory() -> Path:
    """The repository's ``urdf/`` folder (next to the ``decoupled`` package;
    the package is installed editable)."""
    return Path(__file__).resolve().parents[2] / "urdf"


def bundled_path(name: str) -> Path:
    return urdf_directory() / f"{name}.urdf"


def generated_urdf(name: str) -> str:
    """The URDF text that the generator of bundled model ``name`` produces."""
    generator = GENERATORS[name]
    return to_urdf(generator(), generator=f"python -m decoupled.models "
                   f"({generator.__module__}.{generator.__name__})")


def write_bundled(directory: Path | None = None) -> list[Path]:
    """Writes every bundled model into ``directory`` (default: ``urdf/``)."""
    directory = make_folder(directory if directory is not None else urdf_directory())
    return [write_text(directory / f"{name}.urdf", generated_urdf(name))
            for name in BUNDLED_MODELS]
