"""How fast is ``decoupled.redesign.redesign``, and what does the reduced
formulation buy?

Cases (arms from ``tests/arms.py`` and the bundled KR 16):

* ``planar 3R``: three parallel horizontal joints, ``--actuator-map auto``
  (6 maps; the feasible one relocates two motors), ball 0.3 m;
* ``KR 16``: ``kr16_original``, auto (2 maps), ball 0.72 m;
* ``turntable 6R``: a vertical joint and five parallel horizontal ones,
  auto (120 maps; the feasible one relocates four motors), ball 0.4 m.

Each is timed end to end (``redesign(path, ...)``: URDF parsing, regressor,
conditions, every map's SDP), after ``import pydrake`` and one warm-up call,
as the median of ``--repeats`` calls: wall time and process CPU time. The
process's very first call (planar 3R, lazy imports included) is timed too.

Peers, in the same run and on the same map (the one ``auto`` picks):

* ``unreduced``: the same SDP with every grid equation given to the solver
  as an equality row, instead of the reduced orthonormal system — the
  "thousands of equality rows" formulation;
* ``scs``: the same reduced SDP with SCS instead of Clarabel.

Each peer's added mass is compared with the reference's (relative
difference).

    python benchmarks/benchmark_redesign.py [--repeats N] [--skip-six] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import platform
import statistics
import sys
import tempfile
import time

_TESTS = pathlib.Path(__file__).resolve().parent.parent / "tests"
if str(_TESTS) not in sys.path:
    sys.path.insert(0, str(_TESTS))

import arms  # noqa: E402  (tests/arms.py: arms built in code)
import numpy as np  # noqa: E402
import pydrake  # noqa: E402,F401  (imported before timing: "after import")

from decoupled.decoupling import actuated_revolute_joints  # noqa: E402
from decoupled.fileio import write_text  # noqa: E402
from decoupled.models.loading import load_model  # noqa: E402
from decoupled.redesign import conditions, design, program, redesign  # noqa: E402
from decoupled.redesign.regressor import build_regressor, exact_grids  # noqa: E402


def _timed(function, repeats):
    function()  # warm-up
    walls, cpus, value = [], [], None
    for _ in range(repeats):
        wall, cpu = time.perf_counter(), time.process_time()
        value = function()
        walls.append(time.perf_counter() - wall)
        cpus.append(time.process_time() - cpu)
    return statistics.median(walls), statistics.median(cpus), value


def _single_map_program(path, radius, T, reduced_rows: bool):
    """The SDP for one map, reduced or with every grid row, ready to solve."""
    model = load_model(path)
    plant = model.plant
    joints = actuated_revolute_joints(plant, model.actuator_map)
    envelopes = design.resolve_envelopes(plant, radius, None, joints)
    bodies = [plant.GetBodyByName(link) for link in envelopes]
    regressor = build_regressor(plant, joints, bodies, *exact_grids(plant, joints))
    scaling = design._scaling(plant, joints, envelopes)
    search = design._Search(regressor, scaling, list(envelopes.values()), "mass", "clarabel",
                            None)
    system = conditions.map_system(search.shared, T)
    data = search.data(system, "mass", None)
    if not reduced_rows:
        rows = conditions.decoupling_conditions(regressor, T, scaling)
        columns = scaling.parameters(len(bodies))
        A = rows.A * columns[None, :] / rows.row_scale[:, None]
        b = rows.b / rows.row_scale
        full = conditions.ReducedSystem(V=A, f=b, least_squares=(A, b), inconsistency=0.0,
                                        outside=0.0, norm=float(np.linalg.norm(b)))
        data = program.ScaledProgram(full, data.envelopes, data.cost, data.mass_weights)
        return data, scaling, len(b)
    return data, scaling, system.reduced.rank


def _mass(result, scaling, data):
    if result.x is None:
        return float("nan")
    return float(data.mass_weights @ result.x) * scaling.mass


def run_case(name, path, radius, repeats):
    wall, cpu, result = _timed(lambda: redesign(path, envelope=radius), repeats)
    assert result.feasible, name
    T = result.actuator_map.matrix
    row = {"case": name, "maps_tried": len(result.attempts), "wall_s": wall, "cpu_s": cpu,
           "solve_s": result.solve_time, "added_mass_kg": result.total_added_mass,
           "samples": result.samples, "map": T.tolist()}
    reference = result.total_added_mass
    for peer, reduced, solver in (("reduced, clarabel", True, "clarabel"),
                                  ("unreduced, clarabel", False, "clarabel"),
                                  ("reduced, scs", True, "scs")):
        data, scaling, rows = _single_map_program(path, radius, T, reduced)
        try:
            peer_wall, peer_cpu, solved = _timed(
                lambda data=data, solver=solver: program.solve(data, solver), repeats)
            mass, status = _mass(solved, scaling, data), solved.status
        except program.SolverError as e:
            peer_wall = peer_cpu = mass = float("nan")
            status = f"failed: {e}"
        row[peer] = {"rows": rows, "solve_wall_s": peer_wall, "solve_cpu_s": peer_cpu,
                     "status": status, "added_mass_kg": mass,
                     "relative_difference": abs(mass - reference) / reference}
    return row


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--skip-six", action="store_true", help="leave out the 6-link arm")
    parser.add_argument("--json", type=pathlib.Path, help="also write the rows to FILE")
    args = parser.parse_args(argv)

    folder = pathlib.Path(tempfile.mkdtemp(prefix="benchmark_redesign_"))
    cases = [("planar 3R", arms.write(arms.planar_arm(**arms.THREE_LINK), folder / "p3.urdf"),
              0.3, args.repeats),
             ("KR 16", "kr16_original", 0.72, args.repeats)]
    if not args.skip_six:
        cases.append(("turntable 6R", arms.write(arms.turntable_arm(**arms.SIX_LINK),
                                                 folder / "t6.urdf"), 0.4,
                      max(1, args.repeats // 2)))
    conditions_text = (f"{platform.platform()}, {os.cpu_count()} CPUs, load average "
                       f"{' '.join(f'{x:.2f}' for x in os.getloadavg())} at start, "
                       f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', 'unset')}, "
                       f"Python {platform.python_version()}")
    print(conditions_text)
    name, path, radius, _ = cases[0]
    wall, cpu = time.perf_counter(), time.process_time()
    redesign(path, envelope=radius)  # the first call of the process: lazy imports included
    first = {"case": name, "wall_s": time.perf_counter() - wall,
             "cpu_s": time.process_time() - cpu}
    print(f"first call in this process ({name}, after import): {first['wall_s'] * 1e3:.0f} ms "
          f"wall, {first['cpu_s'] * 1e3:.0f} ms CPU")
    rows = []
    for name, path, radius, repeats in cases:
        row = run_case(name, path, radius, repeats)
        rows.append(row)
        print(f"\n{name}: {row['maps_tried']} maps, added {row['added_mass_kg']:.6g} kg; "
              f"redesign {row['wall_s'] * 1e3:.0f} ms wall, {row['cpu_s'] * 1e3:.0f} ms CPU "
              f"(solvers {row['solve_s'] * 1e3:.0f} ms), median of {repeats}")
        base = row["reduced, clarabel"]
        for peer in ("reduced, clarabel", "unreduced, clarabel", "reduced, scs"):
            p = row[peer]
            ratio = p["solve_wall_s"] / base["solve_wall_s"]
            print(f"  {peer:<20} {p['rows']:>6} rows  solve {p['solve_wall_s'] * 1e3:8.2f} ms "
                  f"({ratio:5.1f}x)  {p['status']:<11} "
                  f"mass rel. diff {p['relative_difference']:.1e}")
    if args.json:
        write_text(args.json, json.dumps({"conditions": conditions_text, "first_call": first,
                                          "rows": rows}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
