"""Ctrl-C and SIGTERM end a command within a second: one line, exit 130 / 143, no workers left."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

COMMAND = [sys.executable, "-m", "decoupled"]


def _children(pid: int) -> set[int]:
    out = set()
    for task in Path(f"/proc/{pid}/task").glob("*"):
        children = (task / "children")
        if children.exists():
            out |= {int(c) for c in children.read_text().split()}
    return out


def _alive(pid: int) -> bool:
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except FileNotFoundError:
        return False
    return "\nState:\tZ" not in status


def _default_signals():
    """In the child: SIGINT and SIGTERM handled by default, unblocked, whatever the test
    process inherited (an ignored SIGINT would leave Python's ignored too)."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, [signal.SIGINT, signal.SIGTERM])


def _start(argv, tmp_path):
    process = subprocess.Popen([*COMMAND, *argv], stdout=subprocess.DEVNULL,
                               stderr=subprocess.PIPE, text=True, cwd=tmp_path,
                               preexec_fn=_default_signals)
    return process


@pytest.mark.skipif(not Path("/proc/self/task").exists(), reason="needs Linux /proc")
@pytest.mark.parametrize("sig, status, word", [(signal.SIGINT, 130, "interrupted"),
                                               (signal.SIGTERM, 143, "terminated")])
def test_reproduce_and_its_workers_stop(tmp_path, sig, status, word):
    began = time.monotonic()
    process = _start(["reproduce", "--out", str(tmp_path / "out"), "--jobs", "2", "--quiet"],
                     tmp_path)
    deadline = time.monotonic() + 20
    while len(_children(process.pid)) < 2 and time.monotonic() < deadline:
        time.sleep(0.05)
    workers = _children(process.pid)
    assert len(workers) >= 2, "the workers did not start"
    # reproduce's tasks now take 1.5–2.5 s on 2 workers: signal them early, mid-run.
    time.sleep(0.2)
    assert process.poll() is None, "reproduce finished before the signal"
    process.send_signal(sig)
    start = time.monotonic()
    _, err = process.communicate(timeout=10)
    timing = (f"workers after {start - 0.2 - began:.2f} s, stopped "
              f"{time.monotonic() - start:.2f} s after the signal; stderr {err!r}")
    # Usually 0.2–0.4 s. That it did not finish the run instead is shown by the status
    # and the missing tables.json.
    assert time.monotonic() - start < 5.0, timing
    assert process.returncode == status, timing
    assert err == f"decoupled reproduce: {word}\n"
    time.sleep(0.3)
    assert not [w for w in workers if _alive(w)]
    assert not (tmp_path / "out" / "tables.json").exists()
    leftovers = [p for p in (tmp_path / "out").rglob(".*") if p.is_file()]
    assert not leftovers  # no half-written temporary files


@pytest.mark.parametrize("argv", [
    # ε = 0.55: 9.3e5 steps, 13 s on the compiled engine.
    ["--engine", "compiled"],
    # The native engine takes them in 0.4 s: a motion 20 times as long (> 20 s).
    ["--engine", "auto", "--tf", "20", "--max-steps", "100000000"],
], ids=["compiled", "auto"])
def test_a_long_simulation_stops_on_sigterm(tmp_path, argv):
    process = _start(["simulate", "--controller", "twisting", "--epsilon", "0.55", *argv],
                     tmp_path)
    time.sleep(3.0)
    process.send_signal(signal.SIGTERM)
    _, err = process.communicate(timeout=10)
    assert process.returncode == 143 and err == "decoupled simulate: terminated\n"
    assert not os.listdir(tmp_path)
