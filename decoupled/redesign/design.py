"""``redesign(...)``: the lightest (or lowest-inertia) counterweights that make
an arm of revolute joints dynamically decoupled, by semidefinite programming.

The pieces: :mod:`~decoupled.redesign.regressor` (M and g linear in the links'
pseudo-inertias, on grids where equality means equality everywhere),
:mod:`~decoupled.redesign.conditions` (decoupling in φ = T q as a reduced
linear system), :mod:`~decoupled.redesign.envelope` (where mass may go),
:mod:`~decoupled.redesign.program` (the SDP), :mod:`~decoupled.redesign.
actuator_maps` (which T to try) and :mod:`~decoupled.redesign.result`.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import time
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from decoupled.errors import InputError, ModelError
from decoupled.redesign import actuator_maps, conditions, program, pseudo_inertia
from decoupled.redesign.envelope import Ball
from decoupled.redesign.regressor import build_regressor, exact_grids
from decoupled.redesign.result import (
    HEAVY_DESIGN_FACTOR,
    AddedMass,
    Attempt,
    Infeasibility,
    RedesignResult,
    Violation,
)

OBJECTIVES = ("mass", "inertia")
ACTUATOR_MAP_CHOICES = ("auto", "identity", "model")

NOISE_MASS_FRACTION = 1e-6
"""A counterweight lighter than this fraction of the redesigned arm's moving
mass (the arm's own plus all added mass) is solver noise. The solvers stop
at a relative duality gap of 1e-10 (Clarabel) or 1e-9 (SCS) and leave mass
that the optimum does not need at about that level: up to 3e-10 of this
scale on the bundled and test arms (KR 16 at r = 0.1 m: 2.8e-5 kg on link 1
beside 8.9e4 kg elsewhere), while the lightest real counterweight seen is
8e-4 of it (a 6R's wrist). 1e-6 is also the precision to which every solver
answer is verified (:data:`~decoupled.redesign.program.VERIFY_TOLERANCE`)
and ``decoupled check``'s relative tolerance. Such a counterweight is
dropped (no inertial change, nothing drawn) if the design stays decoupled
without it, see :data:`NOISE_CHECK_SHARE`; otherwise it stays in the link's
inertial, marked ``negligible`` and not drawn."""

NOISE_CHECK_SHARE = 0.01
"""Dropping noise may change the decoupling conditions by at most this
share of ``decoupled check``'s tolerance (bounded from the reduced system,
in the 2-norm over every grid row, which bounds each row)."""

DIAGNOSIS_MASS_FACTOR = HEAVY_DESIGN_FACTOR
"""Without a user limit, the closest design may add at most this many times
the arm's moving mass (the violation can keep shrinking as mass grows
without bound, so the closest design needs a budget to be defined): the
factor above which a feasible design is called heavy."""

MAX_DIAGNOSED_MAPS = 20
"""How many infeasible maps get a closest-design diagnosis (the least
violated one is reported)."""

_CHECK_RTOL = 1e-6  # decoupled check's default tolerances, for the diagnosis


def redesign(model, *, envelope, links=None, actuator_map="auto", objective="mass",
             max_added_mass=None, solver="clarabel", oversampling=1) -> RedesignResult:
    """Finds the optimal decoupling counterweights for ``model``.

    ``model``: a URDF path or bundled model name, a
    :class:`~decoupled.models.loading.LoadedModel`, or a finalized
    ``MultibodyPlant`` (then :meth:`RedesignResult.to_urdf` is unavailable).
    Every degree of freedom must be an actuated revolute joint.

    ``envelope``: where added mass may go, in each link's frame — a radius
    (m) for a ball about every design link's origin, a
    :class:`~decoupled.redesign.envelope.Ball` for all of them, or a mapping
    link name -> Ball, radius or (x, y, z, r). ``links``: the links that may
    receive mass (default: the mapping's keys, else the child link of every
    actuated joint).

    ``actuator_map``: 'auto' (search relocations, see
    :mod:`~decoupled.redesign.actuator_maps`), 'identity', 'model' (the map
    in the URDF), a JSON file path, or an
    :class:`~decoupled.models.actuator_map.ActuatorMap`.

    ``objective``: 'mass' (total added mass, kg) or 'inertia' (sum of the
    actuator inertias, kg·m²); ``max_added_mass`` (kg) bounds the total
    added mass. ``solver``: 'clarabel' or 'scs'. ``oversampling`` k ≥ 1: the
    conditions are imposed on 4k + 1 (mass matrix) and 2k + 1 (gravity)
    angles per joint; k = 1 is already exact.

    Raises InputError / ModelError for bad input and
    :class:`~decoupled.redesign.program.SolverError` if the solver fails;
    an infeasible problem is a result with ``feasible`` False.
    """
    start = time.perf_counter()
    loaded = _load(model)
    plant, name, source = loaded.plant, loaded.name, loaded.source
    if objective not in OBJECTIVES:
        raise InputError(f"objective must be one of {', '.join(OBJECTIVES)}, got {objective!r}")
    if solver not in program.SOLVERS:
        raise InputError(f"solver must be one of {', '.join(program.SOLVERS)}, got {solver!r}")
    if max_added_mass is not None and (
            isinstance(max_added_mass, bool) or not isinstance(max_added_mass, (int, float))
            or not math.isfinite(max_added_mass) or max_added_mass < 0):
        raise InputError(f"max_added_mass must be a finite number >= 0 kg, got "
                         f"{max_added_mass!r}")
    if objective == "inertia" and max_added_mass is None:
        raise InputError("the inertia objective needs a limit on the added mass "
                         "(--max-added-mass): a counterweight that balances a moment h at "
                         "distance c adds m c² = h c, so more mass closer in always lowers "
                         "the inertia and without a limit there is no optimum")
    if isinstance(oversampling, bool) or not isinstance(oversampling, int) or oversampling < 1:
        raise InputError(f"oversampling must be an integer >= 1, got {oversampling!r}")

    base = actuator_maps.identity(plant) if plant.num_actuators() else None
    if base is None:
        raise ModelError(f"{name}: the model has no actuators")
    from decoupled.decoupling import actuated_revolute_joints

    joints = actuated_revolute_joints(plant, base)
    candidates = _candidates(actuator_map, plant, loaded)
    envelopes = resolve_envelopes(plant, envelope, links, joints)
    bodies = [plant.GetBodyByName(link) for link in envelopes]

    mass_grid, gravity_grid = exact_grids(plant, joints, oversampling)
    regressor = build_regressor(plant, joints, bodies, mass_grid, gravity_grid)
    scaling = _scaling(plant, joints, envelopes)
    original = [pseudo_inertia.from_spatial_inertia(body.default_spatial_inertia())
                for body in bodies]

    search = _Search(regressor, scaling, list(envelopes.values()), objective, solver,
                     max_added_mass)
    outcome = search.run(candidates)
    samples = {"mass_matrix_configurations": len(mass_grid),
               "gravity_configurations": len(gravity_grid), "oversampling": oversampling}
    common = dict(model=name, source=source, objective=objective, solver=solver,
                  max_added_mass=max_added_mass, samples=samples)
    if outcome is None:
        infeasibility = search.diagnose(candidates)
        return RedesignResult(
            feasible=False, objective_value=None, actuator_map=infeasibility.actuator_map,
            actuator_inertias=(), added=(), solve_time=search.solve_time,
            attempts=tuple(search.attempts), infeasibility=infeasibility,
            total_time=time.perf_counter() - start, **common)

    candidate, x, system = outcome
    x, negligible = without_noise(x, system, scaling)
    added = [AddedMass(link, ball, pseudo_inertia.to_matrix(x[10 * k:10 * k + 10]),
                       original[k], negligible=bool(negligible[k]))
             for k, (link, ball) in enumerate(envelopes.items())]
    inertias = system.inertias + system.inertia_rows @ x
    value = (sum(a.mass for a in added) if objective == "mass" else float(np.sum(inertias)))
    return RedesignResult(
        feasible=True, objective_value=value, actuator_map=candidate.actuator_map,
        actuator_inertias=tuple(float(i) for i in inertias), added=tuple(added),
        solve_time=search.solve_time, attempts=tuple(search.attempts),
        total_time=time.perf_counter() - start, moving_mass=scaling.mass, **common)


def without_noise(x, system, scaling) -> tuple[np.ndarray, np.ndarray]:
    """The design ``x`` (physical pseudo-inertia entries, body after body)
    with its noise-level counterweights (:data:`NOISE_MASS_FRACTION`) set to
    zero, lightest first, as long as the design stays within
    :data:`NOISE_CHECK_SHARE` of check's tolerances; and per body whether it
    is noise that had to stay (``negligible``)."""
    x = np.array(x, dtype=float)
    count = len(x) // 10
    masses = x[pseudo_inertia.MASS_ENTRY::10]
    scale = scaling.mass + float(np.sum(np.maximum(masses, 0.0)))
    noise = [k for k in np.argsort(masses) if masses[k] < NOISE_MASS_FRACTION * scale]
    negligible = np.zeros(count, dtype=bool)
    if not noise:
        return x, negligible
    rows, _ = system.reduced.least_squares  # |rows @ dx̃| = |scaled conditions' change|
    units = scaling.parameters(count)
    inertias = np.abs(system.inertias + system.inertia_rows @ x)
    largest = float(np.max(inertias)) if len(inertias) else 0.0
    allowed = NOISE_CHECK_SHARE * _CHECK_RTOL * min(
        largest / scaling.inertia,
        scaling.gravity * math.sqrt(largest * scale) / scaling.torque)
    dropped = x.copy()
    for k in noise:
        trial = dropped.copy()
        trial[10 * k:10 * k + 10] = 0.0
        if float(np.linalg.norm(rows @ ((trial - x) / units))) <= allowed:
            dropped = trial
        else:
            negligible[k] = True
    return dropped, negligible


def _load(model):
    """(plant, name, source path or None) of any accepted ``model``."""
    from decoupled.models.loading import LoadedModel, load_model

    if isinstance(model, (str, Path)):
        model = load_model(model)
    if isinstance(model, LoadedModel):
        return _Model(model.plant, model.name, model.path, model.actuator_map)
    if hasattr(model, "is_finalized") and hasattr(model, "CalcMassMatrix"):
        if not model.is_finalized():
            raise ModelError("the plant must be finalized before the redesign")
        return _Model(model, "plant", None, None)
    raise InputError(f"model must be a URDF path, a bundled model name, a LoadedModel or a "
                     f"finalized MultibodyPlant, got {type(model).__name__}")


@dataclasses.dataclass(frozen=True)
class _Model:
    plant: object
    name: str
    source: Path | None
    actuator_map: object  # the URDF's ActuatorMap, None for a plant


def _candidates(choice, plant, loaded) -> list[actuator_maps.Candidate]:
    from decoupled.models.actuator_map import ActuatorMap

    if isinstance(choice, ActuatorMap):
        try:
            choice.validate(plant, "actuator map")
        except ModelError as e:
            raise InputError(str(e)) from None
        # The regressor's columns are the actuated joints in the plant's order.
        order = actuator_maps.identity(plant).joint_names
        columns = [choice.joint_names.index(joint) for joint in order]
        return [_given(ActuatorMap(choice.names, order, choice.matrix[:, columns]))]
    if choice == "auto":
        return actuator_maps.relocation_candidates(plant)
    if choice == "identity":
        return [_given(actuator_maps.identity(plant))]
    if choice == "model":
        return [_given(loaded.actuator_map or actuator_maps.identity(plant))]
    if isinstance(choice, (str, Path)) and Path(choice).suffix.lower() == ".json":
        return [_given(actuator_maps.read_map_file(choice, plant))]
    raise InputError(f"actuator map must be one of {', '.join(ACTUATOR_MAP_CHOICES)} or a "
                     f".json file, got {choice!r}")


def _given(actuator_map) -> actuator_maps.Candidate:
    T = actuator_map.matrix
    relocated = int(np.sum(np.any((T - np.diag(np.diag(T))) != 0, axis=1)))
    return actuator_maps.Candidate(actuator_map, relocated, relocated)


def moving_links(plant) -> list[str]:
    """Names of the bodies not welded to the world."""
    welded = {body.index() for body in plant.GetBodiesWeldedTo(plant.world_body())}
    from pydrake.multibody.tree import BodyIndex

    return [plant.get_body(BodyIndex(i)).name() for i in range(plant.num_bodies())
            if BodyIndex(i) not in welded]


def default_links(plant) -> list[str]:
    """The links that receive mass by default: each actuated joint's child."""
    joints = [plant.GetJointByName(name) for name in actuator_maps.identity(plant).joint_names]
    return [joint.child_body().name() for joint in joints]


def resolve_envelopes(plant, envelope, links, joints) -> dict[str, Ball]:
    """Design link name -> envelope (see :func:`redesign`), in joint order
    for the default links."""
    moving = moving_links(plant)
    default = [joint.child_body().name() for joint in joints]  # = default_links(plant)
    if isinstance(links, str):
        raise InputError("links must be a list of link names, not one string")

    def ball(value, link) -> Ball:
        if isinstance(value, Ball):
            return value
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return Ball(value)
        try:
            x, y, z, r = value
        except (TypeError, ValueError):
            raise InputError(f"envelope for link '{link}' must be a Ball, a radius or "
                             f"(x, y, z, r), got {value!r}") from None
        return Ball(r, (x, y, z))

    def check(link):
        if link in moving:
            return
        if plant.HasBodyNamed(link):
            raise InputError(f"link '{link}' does not move (it is welded to the world): "
                             "mass added there changes nothing")
        raise InputError(f"unknown link '{link}' (moving links: {', '.join(moving)})")

    if isinstance(envelope, Mapping):
        for link in envelope:
            check(link)
        names = list(links) if links is not None else list(envelope)
        missing = [link for link in names if link not in envelope]
        if missing:
            raise InputError(f"no envelope for link(s) {', '.join(missing)}")
        chosen = {link: ball(envelope[link], link) for link in names}
    else:
        names = list(links) if links is not None else default
        shared = ball(envelope, "every link")
        chosen = {link: shared for link in names}
    for link in chosen:
        check(link)
    if not chosen:
        raise InputError("no link may receive mass (empty links)")
    if len(set(names)) != len(names):
        raise InputError(f"links repeat a name: {', '.join(names)}")
    return chosen


def _scaling(plant, joints, envelopes: dict[str, Ball]) -> conditions.Scaling:
    """The arm's moving mass and size for the rows, and per design link the
    mass it carries and its envelope's extent: dimensionless SDP data."""
    context = plant.CreateDefaultContext()
    moving = moving_links(plant)
    mass = sum(plant.GetBodyByName(name).default_mass() for name in moving)
    origin = joints[0].frame_on_parent().CalcPoseInWorld(context).translation()
    reach = max([np.linalg.norm(plant.GetBodyByName(name).body_frame()
                                .CalcPoseInWorld(context).translation() - origin)
                 for name in moving] + [ball.extent for ball in envelopes.values()])
    gravity = float(np.linalg.norm(plant.gravity_field().gravity_vector()))
    mass = mass if mass > 0 else 1.0
    carried = _carried_masses(plant, moving)
    return conditions.Scaling(
        mass, reach if reach > 0 else 1.0, gravity if gravity > 0 else 1.0,
        body_masses=tuple(carried[link] if carried[link] > 0 else mass for link in envelopes),
        body_lengths=tuple(ball.extent for ball in envelopes.values()))


def _carried_masses(plant, moving) -> dict[str, float]:
    """Each moving link's mass plus that of every link after it (kg)."""
    parent = {}
    for index in plant.GetJointIndices():
        joint = plant.get_joint(index)
        parent[joint.child_body().name()] = joint.parent_body().name()
    carried = {name: 0.0 for name in moving}
    for name in moving:
        body_mass = plant.GetBodyByName(name).default_mass()
        link = name
        while link in carried:
            carried[link] += body_mass
            link = parent.get(link)
    return carried


class _Search:
    """Solves the SDP for each candidate map, fewest relocations first."""

    def __init__(self, regressor, scaling, envelopes, objective, solver, max_added_mass):
        self.regressor = regressor
        self.scaling = scaling
        self.envelopes = envelopes
        self.objective = objective
        self.solver = solver
        self.max_added_mass = max_added_mass
        self.solve_time = 0.0
        self.attempts: list[Attempt] = []
        self.failures: list[str] = []
        self.shared = conditions.shared_system(regressor, scaling)
        self._systems = {}

    def system(self, candidate) -> conditions.MapSystem:
        key = candidate.actuator_map.matrix.tobytes()
        if key not in self._systems:
            self._systems[key] = conditions.map_system(self.shared, candidate.actuator_map.matrix)
        return self._systems[key]

    def data(self, system, objective, mass_limit, tie_break=False) -> program.ScaledProgram:
        s = self.scaling
        count = len(self.envelopes)
        envelopes = tuple(s.envelope(ball, k, count) for k, ball in enumerate(self.envelopes))
        columns = s.parameters(count)
        mass = s.mass_weights(count)
        inertia = system.inertia_rows.sum(axis=0) * columns / s.inertia
        # Minimum-mass designs are generically unique (mass costs wherever it
        # goes); minimum-inertia ones are not (mass on a joint axis changes no
        # inertia), so only the inertia objective gets the tie-break.
        cost, second = (mass, None) if objective == "mass" else (inertia, mass)
        limit = None if mass_limit is None else mass_limit / s.mass
        return program.ScaledProgram(system.reduced, envelopes, cost, mass,
                                     second if tie_break else None, limit)

    def run(self, candidates, objective=None, mass_limit="default", record=True):
        """(candidate, physical x, map system) of the best feasible design in
        the first relocation group that has one, or None. Within a group maps
        are compared on the objective alone; for the inertia objective the
        winner is then solved again with the tie-break."""
        objective = objective or self.objective
        limit = self.max_added_mass if mass_limit == "default" else mass_limit
        for _, group in itertools.groupby(candidates, key=lambda c: c.relocations):
            best = None
            for candidate in group:
                system = self.system(candidate)
                if not system.reduced.consistent:
                    status, value = "inconsistent", None
                else:
                    try:
                        result = program.solve(self.data(system, objective, limit), self.solver)
                    except program.SolverError as e:
                        self.failures.append(str(e))
                        status, value = "failed", None
                    else:
                        self.solve_time += result.solve_time
                        status = result.status
                        value = (None if result.x is None
                                 else self._value(self._physical(result.x), system, objective))
                if record:
                    self.attempts.append(Attempt(
                        tuple(tuple(float(v) for v in row)
                              for row in candidate.actuator_map.matrix),
                        candidate.relocations, status, value))
                if value is not None and (best is None or value < best[0]):
                    best = (value, candidate, system, result.x)
            if best is not None:
                _, candidate, system, x = best
                data = self.data(system, objective, limit, tie_break=True)
                if data.tie_break is None:
                    return candidate, self._physical(x), system
                result = program.solve(data, self.solver)
                self.solve_time += result.solve_time
                if result.x is not None:
                    return candidate, self._physical(result.x), system
        return None

    def _physical(self, x_scaled) -> np.ndarray:
        return x_scaled * self.scaling.parameters(len(self.envelopes))

    def _value(self, x, system, objective) -> float:
        if objective == "mass":
            return float(np.sum(x[pseudo_inertia.MASS_ENTRY::10]))  # physical x
        return float(np.sum(system.inertias + system.inertia_rows @ x))

    def diagnose(self, candidates) -> Infeasibility:
        """Why no candidate works: the mass limit, or the decoupling
        condition that the least violated candidate's closest design misses.
        SolverError if the solver could not decide some map."""
        if self.failures:
            raise program.SolverError(
                f"{len(self.failures)} of {len(self.attempts)} actuator maps could not be "
                f"decided and no other is feasible: {self.failures[0]}")
        if self.max_added_mass is not None:
            lightest = self.run(candidates, objective="mass", mass_limit=None, record=False)
            if lightest is not None:
                candidate, x, _ = lightest
                needed = float(np.sum(x[pseudo_inertia.MASS_ENTRY::10]))
                return Infeasibility(
                    f"the lightest decoupling design needs {needed:.4g} kg of added mass, "
                    f"more than the limit of {self.max_added_mass:.4g} kg",
                    candidate.actuator_map, (), needed)
        budget = (self.max_added_mass if self.max_added_mass is not None
                  else DIAGNOSIS_MASS_FACTOR * self.scaling.mass)
        closest = None
        for candidate in candidates[:MAX_DIAGNOSED_MAPS]:
            data = self.data(self.system(candidate), "mass", budget)
            result = program.solve_closest(data, self.solver)
            self.solve_time += result.solve_time
            if closest is None or result.cost < closest[0]:
                closest = (result.cost, candidate, self._physical(result.x))
        _, candidate, x = closest
        rows = conditions.decoupling_conditions(self.regressor, candidate.actuator_map.matrix,
                                                self.scaling)
        violations = _violations(rows, x, candidate.actuator_map, self.scaling)
        tried = len(self.attempts)
        scope = (f"with the actuator map {_map_text(candidate.actuator_map)}" if tried <= 1
                 else f"with any of the {tried} actuator maps tried (closest: "
                      f"{_map_text(candidate.actuator_map)})")
        if violations:
            reason = (f"no mass inside the envelopes decouples the arm {scope}: "
                      f"{violations[0].describe()} (closest design with at most "
                      f"{budget:.4g} kg added)")
        else:
            reason = (f"no mass inside the envelopes decouples the arm {scope}, although the "
                      "closest design meets every condition to within check's tolerances "
                      "(numerically borderline: try a slightly larger envelope)")
        return Infeasibility(reason, candidate.actuator_map, tuple(violations),
                             diagnosis_budget=budget)


def _violations(cond, x, actuator_map, scaling) -> list[Violation]:
    """The worst row of each decoupling condition that exceeds check's
    tolerance in the closest design, most violated (relative) first."""
    residual = np.abs(cond.residual(x))
    inertias = np.abs(cond.inertias + cond.inertia_rows @ x)
    largest = float(np.max(inertias)) if len(inertias) else 0.0
    moving = scaling.mass + float(np.sum(x[pseudo_inertia.MASS_ENTRY::10]))
    tolerances = {0: _CHECK_RTOL * largest, 1: _CHECK_RTOL * largest,
                  2: _CHECK_RTOL * scaling.gravity * math.sqrt(max(largest, 0.0) * moving)}
    found = []
    for kind, name in enumerate(conditions.CONDITIONS):
        rows = np.flatnonzero(cond.kinds == kind)
        if not len(rows):
            continue
        worst = rows[np.argmax(residual[rows])]
        tolerance = tolerances[kind]
        if residual[worst] <= tolerance:
            continue
        found.append((residual[worst] / max(tolerance, 1e-300), Violation(
            name, conditions.UNITS[name], float(residual[worst]), float(tolerance),
            tuple(actuator_map.names[i] for i in cond.entries[worst]),
            tuple(float(q) for q in cond.configurations[worst]))))
    found.sort(key=lambda item: -item[0])
    return [violation for _, violation in found]


def _map_text(actuator_map) -> str:
    if actuator_map.is_identity:
        return "identity (one motor on each joint)"
    return "; ".join(actuator_maps.describe(actuator_map))
