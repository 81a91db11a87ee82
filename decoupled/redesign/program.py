"""The semidefinite program, in Drake's ``MathematicalProgram``.

Variables: one symmetric 4×4 scaled pseudo-inertia J̃_k per link that may
receive mass. Constraints: J̃_k ⪰ 0 (realizable mass), tr(Q̃_k J̃_k) ≥ 0 (inside
its envelope), the reduced decoupling equations V x̃ = f and optionally a
limit on the total added mass. Cost: linear (added mass or the actuator
inertias). Clarabel (interior point) is the default; SCS (first order) is the
cross-check.

Optima need not be unique (mass placed where it changes no actuator
inertia, say), and an interior-point solver then returns the middle of the
optimal face, which can be arbitrarily heavy. A solve can therefore be
lexicographic: after the optimum c* of the cost, a second solve minimises a
tie-break cost subject to cost ≤ c* (1 + 1e-9). Near a unique optimum on
the curved boundary of the PSD cone that slack moves the design by about
√1e-9, so the tie-break is used only where the optimum is not unique.

If the equations cannot be met, :func:`solve_closest` keeps every physical
constraint and minimises the violation |Ã x̃ − b̃|₂ of the (scaled) decoupling
equations, a second-order cone, to show which condition fails and where
(then, among the closest designs, the lightest).
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import time

import numpy as np

from decoupled.errors import SimulationError
from decoupled.redesign import pseudo_inertia
from decoupled.redesign.conditions import ReducedSystem

SOLVERS = ("clarabel", "scs")
"""Solvers bundled with Drake that handle semidefinite constraints."""


class SolverError(SimulationError):
    """The solver stopped without a trustworthy answer (exit status 1)."""


@dataclasses.dataclass(frozen=True, eq=False)
class ScaledProgram:
    """Data of the scaled SDP (dimensionless; see
    :mod:`decoupled.redesign.conditions`). ``envelopes`` holds one Q̃ per
    body; the cost is ``cost`` · x̃, ties broken by ``tie_break`` · x̃;
    ``mass_weights`` · x̃ is the total added mass (scaled), which
    ``mass_limit`` bounds."""

    reduced: ReducedSystem
    envelopes: tuple[np.ndarray, ...]
    cost: np.ndarray
    mass_weights: np.ndarray
    tie_break: np.ndarray | None = None
    mass_limit: float | None = None


TIE_SLACK = 1e-9
"""Relative slack on the first optimum in the tie-break solve (the solves
themselves are converged to 1e-10)."""


@dataclasses.dataclass(frozen=True, eq=False)
class ProgramResult:
    """``status``: 'optimal', 'infeasible' or 'inaccurate' (an answer that
    fails :func:`violation`); ``x`` the scaled pseudo-inertia entries (None
    unless optimal); ``solve_time`` the wall time of Drake's
    ``Solve`` (s)."""

    status: str
    x: np.ndarray | None
    cost: float | None
    solver: str
    solve_time: float


def _solver(name: str):
    from pydrake.solvers import ClarabelSolver, ScsSolver, SolverOptions

    options = SolverOptions()
    if name == "clarabel":
        solver = ClarabelSolver()
        for option in ("tol_feas", "tol_gap_abs", "tol_gap_rel"):
            options.SetOption(ClarabelSolver.id(), option, 1e-10)
        options.SetOption(ClarabelSolver.id(), "max_iter", 500)
    elif name == "scs":
        solver = ScsSolver()
        options.SetOption(ScsSolver.id(), "eps_abs", 1e-9)
        options.SetOption(ScsSolver.id(), "eps_rel", 1e-9)
        # feasible cases converge in far fewer
        options.SetOption(ScsSolver.id(), "max_iters", 20000)
    else:
        raise ValueError(f"unknown solver {name!r}")
    return solver, options


def _program(data: ScaledProgram):
    from pydrake.solvers import MathematicalProgram

    prog = MathematicalProgram()
    variables = []
    for k, Q in enumerate(data.envelopes):
        X = prog.NewSymmetricContinuousVariables(4, f"J{k}")
        prog.AddPositiveSemidefiniteConstraint(X)
        entries = np.array([X[a, b] for a, b in pseudo_inertia.ENTRIES])
        coefficients = np.array([Q[a, b] * (1 if a == b else 2)
                                 for a, b in pseudo_inertia.ENTRIES])
        prog.AddLinearConstraint(coefficients.reshape(1, 10), [0.0], [np.inf], entries)
        variables.append(entries)
    x = np.concatenate(variables)
    if data.mass_limit is not None:
        prog.AddLinearConstraint(data.mass_weights.reshape(1, -1), [-np.inf],
                                 [data.mass_limit], x)
    return prog, x


VERIFY_TOLERANCE = 1e-6
"""Largest violation (dimensionless) of any constraint that a returned
solution may have. Drake reports SCS's "solved inaccurate" as a solution,
so every answer is checked independently before it is used."""


def violation(data: ScaledProgram, x) -> float:
    """Largest violation of the program's constraints by scaled ``x``:
    equations, J̃ ⪰ 0 (relative to |J̃|), envelopes, mass limit."""
    worst = float(np.max(np.abs(data.reduced.V @ x - data.reduced.f), initial=0.0))
    for k, Q in enumerate(data.envelopes):
        J = pseudo_inertia.to_matrix(x[10 * k:10 * k + 10])
        size = max(1.0, float(np.max(np.abs(J))))
        worst = max(worst, -float(np.linalg.eigvalsh(J)[0]) / size,
                    -float(np.sum(Q * J)) / size)
    if data.mass_limit is not None:
        worst = max(worst, float(data.mass_weights @ x) - data.mass_limit)
    return worst


def solve(data: ScaledProgram, solver: str = "clarabel") -> ProgramResult:
    """Minimises the cost, then the tie-break, subject to every constraint.
    Status 'infeasible' if the solver proves it, 'inaccurate' if its answer
    violates the constraints (then there is no usable x either)."""
    prog, x = _program(data)
    if data.reduced.rank:
        prog.AddLinearEqualityConstraint(data.reduced.V, data.reduced.f, x)
    cost = prog.AddLinearCost(data.cost, 0.0, x)
    result, elapsed = _run(prog, solver)
    status = _status(result, solver)
    if status == "infeasible":
        return ProgramResult("infeasible", None, None, solver, elapsed)
    solution = result.GetSolution(x)
    if violation(data, solution) > VERIFY_TOLERANCE:
        return ProgramResult("inaccurate", None, None, solver, elapsed)
    best = float(data.cost @ solution)
    if data.tie_break is not None:
        prog.RemoveCost(cost)
        prog.AddLinearConstraint(data.cost.reshape(1, -1), [-np.inf],
                                 [best + TIE_SLACK * abs(best) + 1e-12], x)
        prog.AddLinearCost(data.tie_break, 0.0, x)
        second, more = _run(prog, solver)
        elapsed += more
        if second.is_success() and violation(data, second.GetSolution(x)) <= VERIFY_TOLERANCE:
            solution = second.GetSolution(x)
    return ProgramResult("optimal", solution, float(data.cost @ solution), solver, elapsed)


def _status(result, solver: str) -> str:
    from pydrake.solvers import SolutionResult

    status = result.get_solution_result()
    if status == SolutionResult.kSolutionFound:
        return "optimal"
    if status in (SolutionResult.kInfeasibleConstraints, SolutionResult.kInfeasibleOrUnbounded):
        return "infeasible"
    raise SolverError(f"{solver} stopped without a solution ({status.name}); "
                      f"try the other solver (--solver {_other(solver)})")


def solve_closest(data: ScaledProgram, solver: str = "clarabel") -> ProgramResult:
    """The realizable design, inside the envelopes (and the mass limit),
    that comes closest to satisfying the decoupling equations (least squares
    in the scaled rows), and among those the lightest. ``cost`` is that
    smallest violation (dimensionless, without the part no design reaches)."""
    prog, x = _program(data)
    t = prog.NewContinuousVariables(1, "violation")
    rows, rhs = data.reduced.least_squares
    A = np.zeros((1 + len(rows), 1 + len(x)))
    A[0, 0] = 1.0
    A[1:, 1:] = rows
    prog.AddLorentzConeConstraint(A, np.concatenate([[0.0], -rhs]), np.concatenate([t, x]))
    cost = prog.AddLinearCost(np.array([1.0]), 0.0, t)
    result, elapsed = _run(prog, solver)
    if _status(result, solver) != "optimal":
        raise SolverError(f"{solver} could not solve the closest-design problem")
    violation = float(result.GetSolution(t)[0])
    solution = result.GetSolution(x)
    prog.RemoveCost(cost)
    prog.AddBoundingBoxConstraint(-np.inf, violation * (1 + 1e-6) + 1e-9, t)
    prog.AddLinearCost(data.mass_weights, 0.0, x)
    second, more = _run(prog, solver)
    elapsed += more
    if second.is_success():
        solution = second.GetSolution(x)
    return ProgramResult("optimal", solution, violation, solver, elapsed)


def _run(prog, solver_name: str):
    solver, options = _solver(solver_name)
    with _quiet_drake():
        start = time.perf_counter()
        result = solver.Solve(prog, None, options)
        elapsed = time.perf_counter() - start
    return result, elapsed


@contextlib.contextmanager
def _quiet_drake():
    """Drake logs the solvers' exit codes at INFO ("SCS returns code 2"); the
    status is handled here, so those lines are noise on a user's terminal."""
    logger = logging.getLogger("drake")
    level = logger.level
    logger.setLevel(max(level, logging.WARNING))
    try:
        yield
    finally:
        logger.setLevel(level)


def _other(solver: str) -> str:
    return "scs" if solver == "clarabel" else "clarabel"
