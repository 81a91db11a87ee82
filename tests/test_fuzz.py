"""Hostile command lines and malformed URDFs against the CLI's contract.

For every command, Hypothesis builds command lines from the command's own
argparse options (so a new flag is fuzzed without editing this file), with
values that are mostly hostile — NaN, ±inf, 1e±308, negative numbers in every
notation, empty and non-numeric strings, paths into /proc, /dev/full,
missing folders — and runs ``decoupled.cli.main`` on them in a fresh folder.
URDFs are the bundled ones mutated (attributes set to hostile values,
elements deleted or duplicated, the file cut short). The contract:

* the exit status is 0, 1 or 2;
* no traceback on stderr; bad input (exit 2), a failed run and a failing verdict
  (exit 1: diverged, not decoupled, no match) say so in exactly one line on stderr
  (a verdict's report stays on stdout);
* bad input (exit 2) writes no file;
* every example ends in bounded time.

The examples are seeded (``derandomize``), so CI runs the same ones each
time: ``DECOUPLED_FUZZ_EXAMPLES`` per command (default 20 in CI; set it to
500 or more to fuzz for real; ``DECOUPLED_FUZZ_RANDOM=1`` draws new
examples on every run, and pytest's ``--hypothesis-seed=N`` repeats one;
``DECOUPLED_FUZZ_REPORT=FILE`` appends each test's exit-status counts to
FILE as JSON lines). Commands whose accepted input starts a long
job (``reproduce``, ``sweep``, ``animate``) are stopped, by a patched entry
point, at the moment the job would start: their input handling is what is
fuzzed here; the jobs themselves have their own tests.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import signal
import time
from pathlib import Path

import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from decoupled.cli import main, make_parser  # noqa: E402
from decoupled.models.bundled import BUNDLED_MODELS, bundled_path  # noqa: E402

EXAMPLES = int(os.environ.get("DECOUPLED_FUZZ_EXAMPLES", "20"))
TIME_LIMIT = float(os.environ.get("DECOUPLED_FUZZ_TIME_LIMIT", "60"))
RANDOM = os.environ.get("DECOUPLED_FUZZ_RANDOM", "") not in ("", "0")
FUZZ = settings(max_examples=EXAMPLES, derandomize=not RANDOM, deadline=None, database=None,
                suppress_health_check=[HealthCheck.too_slow,
                                       HealthCheck.function_scoped_fixture])

HOSTILE_NUMBERS = ["nan", "inf", "-inf", "1e308", "-1e308", "1e-308", "-1e-308", "0", "-0",
                   "-1", "-2e4", "1e999", "5e-324", "0x10", "1_000", "", " ", "abc", "1,5",
                   "-", "--", "1e", "٣", "+inf", "-.5", "3.0.1"]
HOSTILE_TEXT = ["", " ", "..", "/", "\x7f", "é", "-", "--", "a" * 300, "nan", "../x",
                "2r", "kr16", "3r", "lqr", "PID", "none"]
HOSTILE_PATHS = ["", ".", "/", "/proc/x.png", "/dev/full", "/dev/null", "missing/x.png",
                 "x", "x.txt", "x.PNG", "a_file/x.png", "folder", "out.html", "out.urdf",
                 "out.svg", "out.pdf", "out.dot", "/proc/self/x.html"]
URDF_CHOICES = [*BUNDLED_MODELS, "missing.urdf", "/dev/null", ".", "folder", "a_file",
                "mutated.urdf", ""]


class _Reached(Exception):
    """The command accepted its input and was about to start its long job."""


def _subparsers():
    parser = make_parser()
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return action.choices


#: A valid command line to start from: the fuzzed options are added to it.
BASES = {
    "animate": ["animate", "--robot", "2r", "--out", "a.html"],
    "check": ["check"],
    "diagram": ["diagram"],
    "draw": ["draw", "--robot", "2r", "--out", "arm.png"],
    "redesign": ["redesign", "2r_coupled", "--radius", "0.5", "--out", "new.urdf"],
    "reproduce": ["reproduce", "--out", "results"],
    "simulate": ["simulate"],
    "sweep": ["sweep", "--vary", "plant_inertia=uniform:0.3:0.7", "--samples", "3",
              "--out", "sweep"],
    "validate": ["validate", "--no-computed-torque"],
}

#: Valid file names for an option, by destination.
SANE_PATHS = {"out": ["results", "arm.png", "a.html", "new.urdf", "x.svg", "x.dot", "sweep"],
              "plot": ["fig.png", "fig.svg", "fig.pdf"]}


def _number(action, hostile: bool) -> st.SearchStrategy[str]:
    integer = getattr(action.type, "__name__", "") == "int"
    if not hostile:
        return (st.integers(1, 50).map(str) if integer else
                st.one_of(st.floats(0.01, 2.0), st.floats(2.0, 2000.0)).map(lambda x: f"{x:.4g}"))
    return st.one_of(st.sampled_from(HOSTILE_NUMBERS),
                     st.floats(allow_nan=True, allow_infinity=True).map(repr),
                     st.integers(-10**30, 10**30).map(str))


def _value(action, hostile: bool) -> st.SearchStrategy[str]:
    dest = action.dest
    if action.choices is not None:
        if hostile:
            return st.sampled_from(HOSTILE_TEXT)
        return st.sampled_from(sorted(map(str, action.choices)))
    if action.type in (float, int) or getattr(action.type, "__name__", "") in ("int",):
        return _number(action, hostile)
    if dest in ("out", "plot"):
        return st.sampled_from(HOSTILE_PATHS if hostile else SANE_PATHS[dest])
    if dest in ("urdf", "original", "spec"):
        return st.sampled_from(URDF_CHOICES if hostile else list(BUNDLED_MODELS))
    if dest in ("robot", "gains"):
        return st.sampled_from(["puma", "", "2R ", "KR 16"] if hostile else ["2r", "kr16", "3r"])
    if dest == "controller":  # sweep's comma-separated list
        return st.sampled_from(["lqr,pd", "", ","] if hostile else ["lqr", "mrac,pid", "lead"])
    if dest == "vary":
        return st.sampled_from(["plant_inertia=normal:0:1", "x=uniform:0:1", "=",
                                "plant_inertia=lognormal:0:nan", "plant_inertia"] if hostile
                               else ["plant_inertia=uniform:0.3:0.7", "tf=grid:0.5:1:2",
                                     "friction_scale=grid:0:1:2"])
    if dest == "envelope":
        return st.sampled_from(["link_9=0,0,0,1", "link_2=0,0,0,-1", "link_2=a,b,c,d",
                                "link_2=0,0,0", "=", "link_2=0,0,0,inf"] if hostile
                               else ["link_2=0,0,0,0.5", "link_1=0,0,0.1,0.3"])
    if dest == "integrator":
        return st.sampled_from(["rk99", "", "radau"] if hostile
                               else ["runge_kutta3", "runge_kutta5", "explicit_euler"])
    return st.one_of(st.sampled_from(HOSTILE_TEXT), st.text(max_size=12))


@st.composite
def command_lines(draw, command: str):
    """``BASES[command]`` and up to five of the command's options, each value
    hostile one time in three."""
    parser = _subparsers()[command]
    actions = [a for a in parser._actions if a.dest != "help"]
    positional = [a for a in actions if not a.option_strings]
    options = [a for a in actions if a.option_strings]
    argv = list(BASES[command])
    if len(argv) == 1:
        for action in positional:
            if action.nargs != "?" or draw(st.booleans()):
                argv.append(draw(_value(action, draw(st.integers(0, 2)) == 0)))
    if command in ("simulate", "diagram") or draw(st.booleans()):
        controller = next((a for a in options if a.dest == "controller"), None)
        if controller is not None and "--controller" not in argv:
            argv += ["--controller", draw(_value(controller, draw(st.integers(0, 5)) == 0))]
    for action in draw(st.lists(st.sampled_from(options), max_size=5, unique_by=id)):
        argv.append(draw(st.sampled_from(action.option_strings)))
        if action.nargs == 0:
            continue
        count = (action.nargs if isinstance(action.nargs, int) else
                 draw(st.integers(1, 3)) if action.nargs == "+" else 1)
        argv += [draw(_value(action, draw(st.integers(0, 2)) == 0)) for _ in range(count)]
    if draw(st.integers(0, 9)) == 0:
        argv.append(draw(st.sampled_from(["--no-such-flag", "-x", "--", "extra"])))
    return argv


MUTATIONS = ("number", "delete", "duplicate", "truncate", "rename")


@st.composite
def mutated_urdfs(draw) -> str:
    """A bundled URDF, hostilely edited."""
    import re

    text = bundled_path(draw(st.sampled_from(BUNDLED_MODELS))).read_text()
    for _ in range(draw(st.integers(1, 3))):
        kind = draw(st.sampled_from(MUTATIONS))
        if kind == "number":
            numbers = list(re.finditer(r'"(-?[\d.]+(?:e[-+]?\d+)?)"', text))
            if numbers:
                m = draw(st.sampled_from(numbers))
                value = draw(st.sampled_from(HOSTILE_NUMBERS + ["1e30", "-5", "0 0", "1 2 3"]))
                text = text[:m.start()] + f'"{value}"' + text[m.end():]
        elif kind in ("delete", "duplicate"):
            elements = list(re.finditer(
                r"<(link|joint|inertial|transmission|limit|mass|origin|axis)\b[^>]*/>|"
                r"<(link|joint|transmission|inertial)\b.*?</\2>", text, flags=re.S))
            if elements:
                m = draw(st.sampled_from(elements))
                replacement = "" if kind == "delete" else m.group(0) * 2
                text = text[:m.start()] + replacement + text[m.end():]
        elif kind == "truncate":
            text = text[:draw(st.integers(0, len(text)))]
        else:
            names = list(re.finditer(r'name="([^"]+)"', text))
            if names:
                m = draw(st.sampled_from(names))
                text = (text[:m.start()] + f'name="{draw(st.sampled_from(HOSTILE_TEXT))}"'
                        + text[m.end():])
    return text


@contextlib.contextmanager
def _in_fresh_folder(tmp_path_factory, urdf_text: str | None = None):
    folder = tmp_path_factory.mktemp("fuzz")
    (folder / "a_file").write_text("not a folder")
    (folder / "folder").mkdir()
    (folder / "mutated.urdf").write_text(urdf_text if urdf_text is not None else
                                         bundled_path("2r_coupled").read_text())
    before = os.getcwd()
    os.chdir(folder)
    try:
        yield folder
    finally:
        os.chdir(before)


def _files(folder: Path) -> set[Path]:
    return {p for p in folder.rglob("*") if p.is_file()}


def _alarm(signum, frame):
    raise TimeoutError


def run_contract(argv, folder: Path):
    """Runs ``main(argv)``; checks the contract; returns the exit status."""
    before = _files(folder)
    out, err = io.StringIO(), io.StringIO()
    previous = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(int(TIME_LIMIT))
    start = time.monotonic()
    reached = False
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                status = main(argv)
            except SystemExit as e:  # argparse
                status = e.code
            except _Reached:
                status, reached = 0, True
    except TimeoutError:
        pytest.fail(f"{argv!r} ran longer than {TIME_LIMIT:g} s")
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
    elapsed = time.monotonic() - start
    stderr = err.getvalue()
    assert status in (0, 1, 2), (argv, status, stderr)
    assert "Traceback" not in stderr and "Error:" not in stderr.split(":")[0], (argv, stderr)
    if status in (1, 2):  # bad input, or a run or verdict that failed: said in one line
        lines = stderr.strip("\n").split("\n")
        assert len(lines) == 1 and lines[0], (argv, stderr)
    if status == 2:
        assert _files(folder) == before, (argv, "bad input wrote",
                                          sorted(map(str, _files(folder) - before)))
    assert elapsed < TIME_LIMIT, (argv, elapsed)
    return status, reached


@pytest.fixture()
def stop_long_jobs(monkeypatch):
    """reproduce, sweep and animate stop where their long job would start."""
    import decoupled.reproduction.runner as runner
    import decoupled.sweep.runner as sweep_runner
    import decoupled.visualization.animation as animation

    def reached(*args, **kwargs):
        raise _Reached()

    monkeypatch.setattr(runner, "run_all", reached)
    monkeypatch.setattr(sweep_runner, "run_sweep", reached)
    monkeypatch.setattr(animation, "write_animation", reached)


COMMANDS = sorted(_subparsers())


REPORT = os.environ.get("DECOUPLED_FUZZ_REPORT")
"""A file to which each test appends one JSON line: its examples' exit statuses."""


def _report(kind: str, command: str, statuses: list[int]) -> None:
    if REPORT:
        import collections
        import json

        with open(REPORT, "a") as f:
            f.write(json.dumps({"kind": kind, "command": command, "examples": len(statuses),
                                "exit_statuses": dict(collections.Counter(statuses))}) + "\n")


@pytest.mark.parametrize("command", COMMANDS)
def test_hostile_command_lines_keep_the_contract(command, tmp_path_factory, stop_long_jobs):
    seen = []

    @FUZZ
    @given(argv=command_lines(command))
    def check(argv):
        with _in_fresh_folder(tmp_path_factory) as folder:
            seen.append(run_contract(argv, folder)[0])

    check()
    assert len(seen) >= min(EXAMPLES, 5)
    _report("command lines", command, seen)


@pytest.mark.parametrize("command", ["check", "validate", "redesign", "draw"])
def test_mutated_urdfs_keep_the_contract(command, tmp_path_factory, stop_long_jobs):
    argv = {"check": ["check", "mutated.urdf"],
            "validate": ["validate", "mutated.urdf", "--no-computed-torque",
                         "--max-wall-time", "5"],
            "redesign": ["redesign", "mutated.urdf", "--radius", "0.5", "--out", "new.urdf"],
            "draw": ["draw", "mutated.urdf", "--out", "arm.png"]}[command]

    seen = []

    @FUZZ
    @given(text=mutated_urdfs())
    def check(text):
        with _in_fresh_folder(tmp_path_factory, text) as folder:
            seen.append(run_contract(argv, folder)[0])

    check()
    _report("mutated URDFs", command, seen)
