"""The package installs like a real one: a built wheel, installed into a fresh
environment, works from any directory."""

import importlib.metadata
import os
import shutil
import subprocess
import sys
import sysconfig
import tomllib
from pathlib import Path

import pytest

import decoupled
from decoupled.models import BUNDLED_MODELS
from decoupled.models.bundled import URDF_PACKAGE, bundled_path, source_directory

ROOT = Path(__file__).resolve().parents[1]
# What a source distribution of the project holds (the wheel is built from these).
SOURCES = ("pyproject.toml", "README.md", "LICENSE", "decoupled", "urdf")


def pyproject() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))


def test_every_package_is_listed_in_pyproject():
    import setuptools

    listed = set(pyproject()["tool"]["setuptools"]["packages"])
    found = set(setuptools.find_packages(str(ROOT), include=["decoupled", "decoupled.*"]))
    assert found | {URDF_PACKAGE} == listed


def test_version_is_single_sourced():
    assert importlib.metadata.version("decoupled") == decoupled.__version__
    out = subprocess.run([sys.executable, "-m", "decoupled", "--version"], capture_output=True,
                         text=True, check=True).stdout
    assert out.strip() == f"decoupled {decoupled.__version__}"


def test_bundled_models_resolve_through_the_urdf_package():
    folder = source_directory()  # this checkout, installed editable
    assert folder == ROOT / "urdf"
    for name in BUNDLED_MODELS:
        assert bundled_path(name) == folder / f"{name}.urdf"


def test_license_and_citation_files():
    assert pyproject()["project"]["license"] == "BSD-3-Clause"
    assert (ROOT / "LICENSE").read_text().startswith("BSD 3-Clause License")
    citation = (ROOT / "CITATION.cff").read_text(encoding="utf-8")
    assert "cff-version: 1.2.0" in citation
    assert f'version: "{decoupled.__version__}"' in citation
    assert "Mechatronic design of dynamically decoupled manipulators" in citation
    changelog = (ROOT / "CHANGELOG.md").read_text(encoding="utf-8")
    assert f"## [{decoupled.__version__}]" in changelog


def _copy_sources(destination: Path) -> Path:
    ignore = shutil.ignore_patterns("__pycache__", "*.egg-info")
    destination.mkdir()
    for name in SOURCES:
        source = ROOT / name
        if source.is_dir():
            shutil.copytree(source, destination / name, ignore=ignore)
        else:
            shutil.copy2(source, destination / name)
    return destination


@pytest.fixture(scope="module")
def installed_wheel(tmp_path_factory):
    """A wheel built from a copy of the sources (offline, with this
    environment's setuptools), installed with --no-deps into a fresh venv that
    sees this environment's site-packages for drake, numpy and matplotlib."""
    work = tmp_path_factory.mktemp("wheel")
    source = _copy_sources(work / "source")
    dist = work / "dist"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
                    "--no-index", "-q", "-w", str(dist), str(source)], check=True,
                   capture_output=True, text=True)
    (wheel,) = dist.glob("decoupled-*.whl")
    venv = work / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    python = venv / "bin" / "python"
    site = Path(subprocess.run([str(python), "-c", "import sysconfig; "
                                "print(sysconfig.get_paths()['purelib'])"], check=True,
                               capture_output=True, text=True).stdout.strip())
    # A plain path, not site.addsitedir: this environment's .pth files (the
    # editable install of this checkout) are not processed there.
    (site / "dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    subprocess.run([sys.executable, "-m", "pip", "--python", str(python), "install",
                    "--no-deps", "--no-index", "-q", str(wheel)], check=True,
                   capture_output=True, text=True)
    elsewhere = work / "elsewhere"
    elsewhere.mkdir()
    return venv, site, elsewhere, wheel


def run_installed(installed_wheel, *args):
    venv, _, elsewhere, _ = installed_wheel
    environment = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH",)}
    return subprocess.run([str(venv / "bin" / "decoupled"), *args], cwd=elsewhere,
                          capture_output=True, text=True, env=environment)


def test_wheel_holds_the_bundled_models_and_the_license(installed_wheel):
    import zipfile

    names = zipfile.ZipFile(installed_wheel[3]).namelist()
    for model in BUNDLED_MODELS:
        assert f"decoupled/urdf/{model}.urdf" in names
    assert "decoupled/data/paper_tables.json" in names
    assert any(n.endswith(".dist-info/licenses/LICENSE") for n in names)


def test_installed_wheel_checks_a_bundled_model_from_another_directory(installed_wheel):
    import json

    _, site, _, _ = installed_wheel
    done = run_installed(installed_wheel, "check", "kr16_decoupled", "--json")
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout)
    assert report["decoupled"] is True
    assert Path(report["path"]) == site / "decoupled" / "urdf" / "kr16_decoupled.urdf"
    version = run_installed(installed_wheel, "--version")
    assert version.stdout.strip() == f"decoupled {decoupled.__version__}"


def test_installed_wheel_runs_the_native_engine(installed_wheel, tmp_path):
    import json

    from decoupled.compiled.c_build import compiler_available

    if not compiler_available():
        pytest.skip("no C compiler (cc or $CC) for the native engine")
    names = __import__("zipfile").ZipFile(installed_wheel[3]).namelist()
    assert "decoupled/compiled/native_integrator.c" in names
    assert "decoupled/compiled/native_plant.c" in names
    venv, _, elsewhere, _ = installed_wheel
    environment = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH",)}
    environment["DECOUPLED_CACHE"] = str(tmp_path)
    done = subprocess.run([str(venv / "bin" / "decoupled"), "simulate", "--controller", "lqr",
                           "--engine", "native", "--json"], cwd=elsewhere,
                          capture_output=True, text=True, env=environment)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["parameters"]["engine"] == "native"
    assert list((tmp_path / "native").glob("loop_*.so"))
    done = subprocess.run([str(venv / "bin" / "decoupled"), "validate", "--robot", "2r",
                           "--engine", "native", "--no-computed-torque", "--json"],
                          cwd=elsewhere, capture_output=True, text=True, env=environment)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["redesigned"]["run"]["parameters"]["engine"] == "native"


def test_installed_copy_does_not_regenerate_into_site_packages(installed_wheel):
    venv, _site, elsewhere, _ = installed_wheel
    done = subprocess.run([str(venv / "bin" / "python"), "-m", "decoupled.models"],
                          cwd=elsewhere, capture_output=True, text=True)
    assert done.returncode == 2
    assert "not in a checkout's urdf/ folder; give a folder to write to (--out DIR)" in done.stderr


def test_ci_runs_exactly_the_readmes_test_command():
    root = Path(__file__).resolve().parents[1]
    command = (root / ".ci" / "run").read_text().strip().splitlines()[-1]
    assert command.startswith("python3.11 -m venv .venv && ") and "pytest" in command
    assert f"```bash\n{command}\n```" in (root / "README.md").read_text()
