"""Running a sweep: chunks of runs on local processes or a Dask cluster,
written to Parquet as they finish, resumable.

The runs (:class:`~decoupled.sweep.design.SweepDesign`) are cut into
chunks of consecutive run numbers. Each chunk is a task — a batch of the
one-joint loop per controller, or a series of arm runs — executed by a
local process pool (``workers``) or by a Dask cluster (``scheduler``, the
address of a ``dask.distributed`` scheduler); the coordinating process
writes each finished chunk as ``DIR/chunks/chunk-NNNNNN.parquet`` (renamed
into place when complete, so a killed sweep leaves only whole chunks) and,
when every chunk is there, the table ``DIR/results.parquet``. ``resume``
skips the chunks already on disk: an interrupted sweep loses at most the
chunks in flight, and a finished one re-runs nothing. ``DIR/sweep.json``
records what the folder holds (the checked spec, the columns, the chunk
size), so that a resumed sweep must be the same sweep; ``DIR/spec.yaml``
is the spec, runnable as is.

Everything is checked — the options, the folder, the resumed sweep, the
connection to the Dask scheduler — before anything is written; and if the
sweep fails or is interrupted before its first chunk is on disk, what it
wrote is removed again (no folder, or the folder as it was).

Results depend on neither the chunk size nor the number of workers nor the
engine (local or Dask): each run's numbers are a function of its own
parameters (see :mod:`decoupled.sweep.joint`).
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import math
import multiprocessing
import os
import signal
import sys
import time
from collections import Counter
from pathlib import Path

from decoupled.errors import InputError
from decoupled.fileio import atomic_path, make_folder, remove_partial_files, write_text
from decoupled.sweep import table as results_table
from decoupled.sweep.design import SweepDesign
from decoupled.sweep.spec import MAX_BATCH, CheckedSpec, controller_engines

FORMAT = 1
"""Version of the folder layout and manifest."""

RESULTS = "results.parquet"
MANIFEST = "sweep.json"
SPEC = "spec.yaml"
CHUNKS = "chunks"


@dataclasses.dataclass(frozen=True)
class SweepOutcome:
    """What :func:`run_sweep` did.

    Attributes:
        folder: the output folder.
        runs: runs in the sweep.
        ran: runs executed now (the others were on disk already).
        statuses: status -> number of runs.
        wall_time: seconds, this call.
        workers: the local processes used, or the Dask workers.
        engines: the joint loop's (controller, engine), as they ran.
    """

    folder: Path
    runs: int
    ran: int
    statuses: dict
    wall_time: float
    workers: int
    #: The joint loop: (controller, engine) as they ran (engine auto resolved).
    engines: tuple[tuple[str, str], ...] = ()

    @property
    def results(self) -> Path:
        return self.folder / RESULTS


def default_workers() -> int:
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity")
               else os.cpu_count() or 1)


def batched_chunk_size(runs: int, workers: int) -> int:
    """Large batches — a batch's cost per run falls with its size (a step
    costs about 85 µs plus 0.15–0.3 µs per run) — one chunk per worker, 16
    to MAX_BATCH runs."""
    return min(MAX_BATCH, max(16, math.ceil(runs / workers)))


def simulate_chunk_size(runs: int, workers: int) -> int:
    """About four chunks per worker, 1 to 64 runs each, for runs made one at a
    time (``simulate()``, the arm): balanced, and a killed sweep loses little."""
    return min(64, max(1, math.ceil(runs / (4 * workers))))


def chunk_sizes(checked: CheckedSpec, design: SweepDesign, workers: int,
                chunk_size: int | None = None) -> dict[str, int]:
    """Each controller's chunk size in a joint-loop sweep: ``chunk_size``,
    or by default its runs split for its engine (:func:`batched_chunk_size`,
    :func:`simulate_chunk_size`)."""
    engines = dict(checked.engines)
    return {name: chunk_size or (batched_chunk_size if engines[name] == "batched" else
                                 simulate_chunk_size)(stop - start, workers)
            for name, start, stop in design.controller_ranges()}


def chunk_bounds(design: SweepDesign, size: int | None = None,
                 sizes: dict[str, int] | None = None) -> list[tuple[int, int, int]]:
    """(chunk number, first run, one past the last run) of every chunk: of
    ``size`` runs across the controllers, or each controller's runs cut
    apart into chunks of ``sizes[controller]`` (a joint loop's, since
    engine auto)."""
    total = design.total
    if sizes is None:
        return [(k, k * size, min(total, (k + 1) * size))
                for k in range(math.ceil(total / size))]
    spans = [(s, min(end, s + sizes[name])) for name, begin, end in design.controller_ranges()
             for s in range(begin, end, sizes[name])]
    return [(k, begin, stop) for k, (begin, stop) in enumerate(spans)]


def _actuators(checked: CheckedSpec) -> int:
    if checked.loop != "arm":
        return 0
    from decoupled.models.loading import load_model
    from decoupled.scenarios import robot as bundled_robot

    axis = checked.axis("model")
    models = ([bundled_robot(checked.robot).decoupled] if axis is None else
              [axis.value] if axis.distribution is None else axis.distribution.points())
    return max(len(load_model(m).actuator_map.names) for m in models)


def _identity(checked: CheckedSpec, column_types, total: int) -> str:
    text = json.dumps({"format": FORMAT, "spec": checked.describe(), "columns": column_types,
                       "runs": total}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _settings(checked: CheckedSpec) -> dict:
    """What every task of ``checked`` carries besides its rows."""
    spec = checked.spec
    if checked.loop == "arm":
        return {"loop": "arm", "robot": checked.robot, "max_wall_time": spec.max_wall_time,
                "coupled": list(checked.coupled)}
    return {"loop": "joint", "robot": checked.robot, "engines": dict(checked.engines),
            "steps": spec.steps, "tolerance": spec.tolerance, "max_steps": spec.max_steps,
            "max_wall_time": spec.max_wall_time}


def execute_chunk(task: dict) -> list[dict]:
    """A chunk's result rows (what a worker runs; plain data in and out)."""
    if task["loop"] == "arm":
        from decoupled.sweep.arm import run_rows as run_arm_rows

        return run_arm_rows(task["rows"], robot=task["robot"],
                            max_wall_time=task["max_wall_time"],
                            coupled=frozenset(task["coupled"]))
    from decoupled.sweep.joint import run_rows

    return run_rows(task["rows"], robot=task["robot"], engines=task["engines"],
                    steps=task["steps"], tolerance=task["tolerance"],
                    max_steps=task["max_steps"], max_wall_time=task["max_wall_time"])


def _chunk_path(folder: Path, k: int) -> Path:
    return folder / CHUNKS / f"chunk-{k:06d}.parquet"


def _chunk_done(path: Path, begin: int, stop: int) -> bool:
    """Whether ``path`` holds the results of runs ``begin`` to ``stop - 1``,
    in order: the right number of rows is not enough, as a chunk of another
    layout (a folder of an earlier version) can have as many."""
    import pyarrow.parquet as pq

    if not path.is_file():
        return False
    try:
        if pq.read_metadata(path).num_rows != stop - begin:
            return False
        return pq.read_table(path, columns=["run"]).column("run").to_pylist() == \
            list(range(begin, stop))
    except Exception:  # a file that is not Parquet, or has no run column: run it again
        return False


def _spec_differences(stored, current: dict) -> str:
    """What differs between a manifest's spec and ``current`` (a
    :meth:`CheckedSpec.describe`), in words: "engine: batched there, auto
    here"; "" if nothing does (or the manifest has no spec). A key on one
    side only (an option that applies to one engine) follows from another."""
    if not isinstance(stored, dict):
        return ""
    current = json.loads(json.dumps(current, default=str))

    def text(value):
        return value if isinstance(value, str) else json.dumps(value, sort_keys=True)

    words = [f"{key}: {text(stored[key])} there, {text(current[key])} here"
             for key in current if key in stored and stored[key] != current[key]]
    if "engines" in current and "engines" in stored and current["engines"] != stored["engines"]:
        words.append("engine auto runs a controller through simulate() only where a C "
                     "compiler is found")
    return "; ".join(words)


def _manifest(folder: Path, resume: bool) -> dict | None:
    """The manifest of the sweep already in ``folder`` (None: there is none);
    InputError if there is one and not ``resume``; writes nothing."""
    if _exists(folder) and not folder.is_dir():
        raise InputError(f"--out {folder}: not a folder")
    manifest_path = folder / MANIFEST
    if not _exists(manifest_path):
        return None
    if not resume:
        raise InputError(f"{folder} already holds a sweep; pass --resume to finish it, "
                         "or choose another --out")
    try:
        manifest = json.loads(manifest_path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as e:
        raise InputError(f"cannot read {manifest_path}: {e}") from None
    if not isinstance(manifest, dict):
        raise InputError(f"cannot read {manifest_path}: not a sweep manifest")
    return manifest


def _stored_sizes(manifest: dict, folder: Path, chunk_size: int | None
                  ) -> tuple[int | None, dict[str, int] | None]:
    """(chunk size, per-controller chunk sizes) the sweep in ``folder`` was
    cut with: one of them, the other None (the chunk size None where the
    controllers' sizes were the defaults); InputError for another
    ``chunk_size``."""
    path = folder / MANIFEST
    try:
        stored = manifest.get("chunk_size")
        stored = None if stored is None else int(stored)
        sizes = manifest.get("chunk_sizes")
        sizes = None if sizes is None else {str(k): int(v) for k, v in sizes.items()}
        if stored is None and sizes is None:
            raise KeyError("chunk_size")
        if any(n is not None and n < 1 for n in (stored, *(sizes or {}).values())):
            raise ValueError("a chunk size below 1")
    except (AttributeError, KeyError, TypeError, ValueError) as e:
        raise InputError(f"cannot read {path}: no valid chunk_size ({e!r})") from None
    if chunk_size is not None and chunk_size != stored:
        if stored:
            raise InputError(f"--chunk-size: the sweep in {folder} was cut into chunks of "
                             f"{stored} runs; resume it with the same (or no) --chunk-size")
        raise InputError(f"--chunk-size: the sweep in {folder} was cut into each "
                         "controller's default chunks; resume it without --chunk-size")
    return (None if sizes is not None else stored), sizes


def _check_same_sweep(manifest: dict, identity: str, folder: Path, spec: dict) -> None:
    """InputError naming what differs unless ``manifest`` is this sweep's
    (``spec``: its :meth:`CheckedSpec.describe`)."""
    if manifest.get("identity") != identity:
        what = _spec_differences(manifest.get("spec"), spec)
        raise InputError(f"--resume: {folder} holds a different sweep ("
                         + (what or "its spec, columns or number of runs differ")
                         + "); choose another --out")


def _exists(path: Path) -> bool:
    try:
        return path.exists()
    except OSError as e:  # e.g. a name too long for the file system
        raise InputError(f"--out {path}: {e.strerror or e}") from None


class _Written:
    """What a sweep has created in its folder, removed again (files, then the
    folders it made, innermost first) if it fails before its first chunk."""

    def __init__(self):
        self.files: list[Path] = []
        self.folders: list[Path] = []
        self.first_chunk = False

    def folder(self, path: Path) -> Path:
        missing = []
        for parent in (path, *path.parents):
            if _exists(parent):
                break
            missing.append(parent)
        path = make_folder(path)
        self.folders[:0] = missing  # the latest and innermost first
        return path

    def undo(self):
        if self.first_chunk:
            return
        for path in self.files:
            with contextlib.suppress(OSError):
                path.unlink()
        for path in self.folders:
            if path.is_dir():
                remove_partial_files(path)
            with contextlib.suppress(OSError):
                path.rmdir()


def _refuse_a_controller_without_valid_runs(checked: CheckedSpec, design: SweepDesign,
                                            batch: int = 256) -> None:
    """InputError, before anything is written, when a controller of a joint
    sweep would refuse every one of its runs (e.g. a fixed ``nu`` at or below
    ``mu``), instead of a table whose rows all say ``invalid``. A run that a
    controller refuses among valid ones stays an ``invalid`` row. Stops at the
    first valid run of each controller, so it costs one check in the usual case."""
    if checked.spec.loop != "joint":
        return
    from decoupled.sweep.joint import resolve

    def rows(begin, end):
        for start in range(begin, end, batch):
            yield from design.rows(start, min(end, start + batch))

    built: set = set()
    for controller, begin, end in design.controller_ranges():
        reason = None
        for row in rows(begin, end):
            try:
                resolve(row, checked.robot, built)
                break
            except InputError as e:
                reason = reason or str(e)
        else:
            runs = "its only run is" if end - begin == 1 else f"all {end - begin} of its runs are"
            raise InputError(f"{controller}: {runs} refused: {reason}")


def _plan(checked: CheckedSpec, folder: Path, resume: bool, chunk_size: int | None,
          workers: int):
    """What :func:`run_sweep` runs, checked against ``folder`` before anything
    is written: (the spec with its engines, its design, the folder's
    manifest or None, the identity, the column types, the chunk size and the
    per-controller chunk sizes)."""
    design = SweepDesign(checked)
    _refuse_a_controller_without_valid_runs(checked, design)
    total = design.total
    manifest = _manifest(folder, resume)
    stored_size, stored_sizes = (None, None) if manifest is None else \
        _stored_sizes(manifest, folder, chunk_size)
    if checked.loop == "joint" and checked.spec.engine == "auto":
        # Engine auto weighs the batch a controller's runs would make: a chunk.
        batch = stored_sizes or stored_size or {
            name: chunk_size or batched_chunk_size(stop - start, workers)
            for name, start, stop in design.controller_ranges()}
        checked = dataclasses.replace(checked, engines=controller_engines(checked, batch, design))
    column_types = results_table.columns(checked, _actuators(checked))
    identity = _identity(checked, column_types, total)
    if manifest is not None:
        _check_same_sweep(manifest, identity, folder, checked.describe())
        size, sizes = stored_size, stored_sizes
    elif checked.loop == "joint":
        size, sizes = chunk_size, chunk_sizes(checked, design, workers, chunk_size)
    else:
        size, sizes = chunk_size or simulate_chunk_size(total, workers), None
    return checked, design, manifest, identity, column_types, size, sizes


def run_sweep(checked: CheckedSpec, folder, *, workers: int | None = None,
              scheduler=None, resume: bool = False, chunk_size: int | None = None,
              progress: bool = True, connect_timeout: float = 10.0) -> SweepOutcome:
    """Runs every run of ``checked`` not yet on disk in ``folder`` and writes
    ``folder/results.parquet`` (see the module docstring).

    Args:
        checked: the sweep, from :func:`decoupled.sweep.check_spec`.
        folder: where the table, its chunks, ``spec.yaml`` and ``sweep.json``
            go (created; a relative path is relative to the working folder).
        workers: local processes (default: the CPUs this process may use);
            1 runs in this process. With ``scheduler``, the workers the
            chunks are cut for (default: the cluster's when it is reached).
        scheduler: a ``dask.distributed`` scheduler address (or Client)
            instead of local processes.
        resume: finish the sweep already in ``folder``.
        chunk_size: runs per chunk (default: see :func:`chunk_sizes`, and
            for the arm :func:`simulate_chunk_size`).
        progress: a tqdm progress bar on stderr (runs, runs/s, time left).
        connect_timeout: seconds to wait for the Dask scheduler.

    Raises:
        InputError: bad workers or chunk size, a scheduler that cannot be
            reached, a folder that cannot be written, holds another sweep,
            or a sweep without ``resume`` — each before anything is written.
    """
    start = time.perf_counter()
    if not str(folder).strip():
        raise InputError("--out: the output folder is empty")
    folder = Path(folder)
    given_workers, workers = workers, default_workers() if workers is None else workers
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise InputError(f"--workers must be at least 1, got {workers!r}")
    if chunk_size is not None and (isinstance(chunk_size, bool)
                                   or not isinstance(chunk_size, int) or chunk_size < 1):
        raise InputError(f"--chunk-size must be at least 1, got {chunk_size!r}")
    if isinstance(scheduler, str):
        _check_address(scheduler)
    client, own = (_connect(scheduler, connect_timeout) if scheduler is not None
                   else (None, False))
    try:
        if client is not None and given_workers is None:   # chunks for the cluster's workers
            workers = _cluster_workers(client, connect_timeout)
        checked, design, manifest, identity, column_types, size, sizes = _plan(
            checked, folder, resume, chunk_size, workers)
    except BaseException:
        if own:
            client.close()
        raise
    total = design.total
    written = _Written()
    try:
        written.folder(folder)
        if manifest is None:
            written.files += [folder / SPEC, folder / MANIFEST]
            write_text(folder / SPEC, checked.to_yaml())
            write_text(folder / MANIFEST, json.dumps({
                "format": FORMAT, "identity": identity, "runs": total, "chunk_size": size,
                **({} if sizes is None else {"chunk_sizes": sizes}),
                "spec": checked.describe()}, indent=2, default=str) + "\n")
        written.folder(folder / CHUNKS)
        remove_partial_files(folder / CHUNKS)  # temporary files of a killed sweep
        bounds = chunk_bounds(design, size, sizes)
        todo = [b for b in bounds if not _chunk_done(_chunk_path(folder, b[0]), b[1], b[2])]
        if sizes is not None:   # the batches, the longest tasks, first
            batched = [(begin, end) for name, begin, end in design.controller_ranges()
                       if dict(checked.engines)[name] == "batched"]
            todo.sort(key=lambda b: not any(lo <= b[1] < hi for lo, hi in batched))
        done_runs = total - sum(stop - begin for _, begin, stop in todo)
        settings = _settings(checked)

        def tasks():
            for k, begin, stop in todo:
                yield k, {**settings, "rows": design.rows(begin, stop)}

        def write(k: int, rows: list[dict]):
            import pyarrow.parquet as pq

            with atomic_path(_chunk_path(folder, k)) as tmp:
                pq.write_table(results_table.to_arrow(rows, column_types), tmp)
            written.first_chunk = True

        bar = _progress_bar(total, done_runs, progress)
        try:
            if not todo:
                used = 0
            elif client is not None:
                used = _run_dask(client, tasks(), write, bar)
            elif workers == 1 or len(todo) == 1:
                used = 1
                for k, task in tasks():
                    rows = execute_chunk(task)
                    write(k, rows)
                    bar.update(len(rows))
            else:
                used = min(workers, len(todo))
                _run_pool(used, list(tasks()), write, bar)
        finally:
            bar.close()
        statuses = _combine(folder, bounds, column_types)
    except BaseException:
        written.undo()
        raise
    finally:
        if own:
            client.close()
    return SweepOutcome(folder=folder, runs=total, ran=total - done_runs, statuses=statuses,
                        wall_time=time.perf_counter() - start, workers=used,
                        engines=checked.engines)


def _progress_bar(total: int, initial: int, enabled: bool):
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit="run", desc="sweep", file=sys.stderr,
                disable=not enabled, dynamic_ncols=True, smoothing=0.1)


def _execute_numbered(item):
    k, task = item
    return k, execute_chunk(task)


def _worker_signals():
    """A worker leaves interrupts to the coordinator (which terminates it)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _run_pool(workers: int, tasks: list, write, bar):
    method = "fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn"
    pool = multiprocessing.get_context(method).Pool(workers, initializer=_worker_signals)
    try:
        for k, rows in pool.imap_unordered(_execute_numbered, tasks):
            write(k, rows)
            bar.update(len(rows))
        pool.close()
    except BaseException:
        pool.terminate()  # an interrupt (Ctrl-C, SIGTERM) stops the workers too
        raise
    finally:
        pool.join()


def _distributed():
    """The ``distributed`` package, or InputError saying how to install it."""
    try:
        import distributed
    except ImportError:
        raise InputError("--scheduler needs dask.distributed: pip install "
                         "'dask[distributed]'") from None
    return distributed


def _check_address(address: str):
    """InputError unless ``address`` is a Dask scheduler address
    (SCHEME://HOST:PORT, or HOST:PORT for tcp)."""
    _distributed()
    from distributed.comm import get_address_host_port

    try:
        get_address_host_port(address)
    except ValueError as e:
        raise InputError(f"--scheduler {address!r}: not a scheduler address ({e}); expected "
                         "e.g. tcp://10.0.0.5:8786") from None


def _connect(scheduler, timeout: float):
    """(A Client of ``scheduler``, whether it is ours to close)."""
    Client = _distributed().Client
    if isinstance(scheduler, Client):
        return scheduler, False
    try:
        return Client(scheduler, timeout=timeout), True
    except (OSError, TimeoutError, ValueError) as e:
        raise InputError(f"--scheduler: cannot reach a Dask scheduler at {scheduler}: "
                         f"{e}") from None


def _cluster_workers(client, timeout: float) -> int:
    """The cluster's workers, waiting up to ``timeout`` s for a first one
    (a cluster just started may have none yet); at least 1."""
    if not client.nthreads():
        with contextlib.suppress(TimeoutError, OSError):
            client.wait_for_workers(1, timeout=timeout)
    return max(1, len(client.nthreads()))


def _run_dask(client, tasks, write, bar) -> int:
    from dask.distributed import as_completed

    futures = {}
    for k, task in tasks:
        futures[client.submit(execute_chunk, task, pure=False)] = k
    for future in as_completed(futures):
        rows = future.result()
        write(futures[future], rows)
        bar.update(len(rows))
    return len(client.nthreads())


def _combine(folder: Path, bounds, column_types) -> dict:
    """Writes results.parquet from the chunks; returns the status counts."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    schema = results_table.arrow_schema(column_types)
    tables = [pq.read_table(_chunk_path(folder, k), schema=schema) for k, _, _ in bounds]
    combined = pa.concat_tables(tables) if tables else schema.empty_table()
    with atomic_path(folder / RESULTS) as tmp:
        pq.write_table(combined, tmp)
    return dict(Counter(combined.column("status").to_pylist()))
