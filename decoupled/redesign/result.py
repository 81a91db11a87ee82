"""What a redesign found: the counterweights, the map, the actuator
inertias, or why no design exists."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from decoupled.errors import InputError
from decoupled.models.actuator_map import ActuatorMap
from decoupled.models.rigid_body import RigidBody
from decoupled.redesign import pseudo_inertia
from decoupled.redesign.actuator_maps import describe
from decoupled.redesign.ellipsoid import EquivalentEllipsoid
from decoupled.redesign.envelope import Ball
from decoupled.redesign.point_masses import PointMass, point_masses


@dataclasses.dataclass(frozen=True, eq=False)
class AddedMass:
    """The mass added to one link, in the link frame.

    ``pseudo_inertia`` (4×4: kg·m² second moment about the link origin, kg·m
    first moment, kg mass) is the solver's answer; ``original`` the link's own
    pseudo-inertia, so that ``combined`` is what the redesigned link is."""

    link: str
    envelope: Ball
    pseudo_inertia: np.ndarray
    original: np.ndarray
    negligible: bool = False
    """True for mass at the solver's noise level that the design still needs
    to stay within ``decoupled check``'s tolerance (see
    :data:`decoupled.redesign.design.NOISE_MASS_FRACTION`): it is in the
    link's inertial but is not drawn and has no point masses."""

    @property
    def mass(self) -> float:
        """Added mass (kg)."""
        return float(self.pseudo_inertia[3, 3])

    @property
    def com(self) -> np.ndarray | None:
        """Centre of mass of the added mass (m), None if there is none."""
        return self.pseudo_inertia[:3, 3] / self.mass if self.mass > 0 else None

    @property
    def inertia(self) -> np.ndarray | None:
        """Inertia of the added mass about its centre of mass (kg·m²)."""
        return pseudo_inertia.inertia_about_com(self.pseudo_inertia) if self.mass > 0 else None

    @property
    def envelope_margin(self) -> float:
        """tr(Q J) = ∫ (r² − |p − c|²) dm (kg·m²); ≥ 0 inside the envelope."""
        return self.envelope.margin(self.pseudo_inertia)

    @property
    def smallest_eigenvalue(self) -> float:
        """Smallest eigenvalue of the pseudo-inertia (≥ 0 up to solver tolerance)."""
        return float(np.linalg.eigvalsh(self.pseudo_inertia)[0])

    def point_masses(self) -> tuple[PointMass, ...]:
        """rank J point masses inside the envelope with exactly these moments."""
        return (point_masses(self.pseudo_inertia, self.envelope)
                if self.mass > 0 and not self.negligible else ())

    @property
    def drawn(self) -> bool:
        """Whether the redesigned URDF draws this counterweight."""
        return self.mass > 0 and not self.negligible

    def ellipsoid(self) -> EquivalentEllipsoid | None:
        return (EquivalentEllipsoid.from_pseudo_inertia(self.pseudo_inertia, self.envelope)
                if self.mass > 0 else None)

    def combined(self) -> RigidBody:
        """The redesigned link: its own mass plus the added mass."""
        return pseudo_inertia.to_body(self.original + self.pseudo_inertia)

    def to_dict(self) -> dict:
        document = {"link": self.link, "mass": self.mass, "envelope": self.envelope.to_dict(),
                    "envelope_margin": self.envelope_margin, "negligible": self.negligible}
        ellipsoid = self.ellipsoid()
        if ellipsoid is None:
            return document
        combined = self.combined()
        document.update({
            "com": self.com.tolist(),
            "inertia_about_com": self.inertia.tolist(),
            "pseudo_inertia": self.pseudo_inertia.tolist(),
            "link_after": {"mass": combined.mass, "com": combined.com.tolist(),
                           "inertia_about_com": combined.inertia.tolist()},
        })
        if not self.drawn:  # solver noise kept in the inertial: no solid, no point masses
            return document
        protrusion = ellipsoid.protrusion(self.envelope)
        document.update({
            "ellipsoid": {
                "semi_axes": ellipsoid.semi_axes.tolist(),
                "drawn_semi_axes": ellipsoid.visual_semi_axes.tolist(),
                "drawn_exactly": ellipsoid.exact,
                "axes": ellipsoid.rotation.T.tolist(),
                "density": _json_number(ellipsoid.density),
                "outside_envelope_by": max(0.0, protrusion),
                "inside_envelope": protrusion <= 1e-9 * self.envelope.radius,
            },
            "point_masses": [atom.to_dict() for atom in self.point_masses()],
        })
        return document


@dataclasses.dataclass(frozen=True)
class Violation:
    """The largest violation of one decoupling condition (SI: kg·m² or N·m)
    by the closest design, the entry (actuator names) and configuration
    (rad, ordered as the map's joints) where it occurs, and the tolerance
    ``decoupled check`` holds it to."""

    condition: str
    unit: str
    value: float
    tolerance: float
    entry: tuple[str, ...]
    configuration: tuple[float, ...]

    def describe(self) -> str:
        if self.condition == "off_diagonal":
            what = f"off-diagonal inertia M[{self.entry[0]}, {self.entry[1]}] cannot be made zero"
        elif self.condition == "inertia_variation":
            what = f"inertia M[{self.entry[0]}, {self.entry[-1]}] cannot be made constant"
        else:
            what = f"gravity torque on {self.entry[0]} cannot be cancelled"
        degrees = ", ".join(f"{math.degrees(_wrap(q)):.1f}" for q in self.configuration)
        return (f"{what}: the closest design still has {self.value:.4g} {self.unit} "
                f"(tolerance {self.tolerance:.3g} {self.unit}) at q = ({degrees}) deg")

    def to_dict(self) -> dict:
        return {"condition": self.condition, "value": self.value, "unit": self.unit,
                "tolerance": self.tolerance, "entry": list(self.entry),
                "configuration_rad": [_wrap(q) for q in self.configuration],
                "configuration_deg": [math.degrees(_wrap(q)) for q in self.configuration]}


def _wrap(angle: float) -> float:
    """An angle in (−π, π]."""
    wrapped = math.remainder(angle, 2 * math.pi)
    return math.pi if wrapped == -math.pi else wrapped


@dataclasses.dataclass(frozen=True, eq=False)
class Infeasibility:
    """Why no design exists: ``reason`` in one sentence, and for a failing
    decoupling condition the ``violations`` of the closest design (worst
    first, relative to check's tolerances) for the map ``actuator_map`` it
    was computed with, among designs adding at most ``diagnosis_budget`` kg.
    ``minimum_added_mass`` (kg) is set when only the mass limit is in the way."""

    reason: str
    actuator_map: ActuatorMap | None = None
    violations: tuple[Violation, ...] = ()
    minimum_added_mass: float | None = None
    diagnosis_budget: float | None = None

    def to_dict(self) -> dict:
        return {"reason": self.reason,
                "actuator_map": (None if self.actuator_map is None
                                 else self.actuator_map.matrix.tolist()),
                "violations": [v.to_dict() for v in self.violations],
                "minimum_added_mass": self.minimum_added_mass,
                "closest_design_mass_limit": self.diagnosis_budget}


HEAVY_DESIGN_FACTOR = 10.0
"""A design that adds more than this many times the arm's own moving mass
comes with a warning (on stderr, and in ``warnings``): it is feasible, but
the envelopes are so small that the counterweights need a very short lever
arm, hence a lot of mass. The same factor bounds the closest-design search
of an infeasible problem (``DIAGNOSIS_MASS_FACTOR``)."""


@dataclasses.dataclass(frozen=True)
class Attempt:
    """One actuator map tried: its matrix, relocated motors and outcome."""

    matrix: tuple[tuple[float, ...], ...]
    relocations: int
    status: str
    objective: float | None


@dataclasses.dataclass(frozen=True, eq=False)
class RedesignResult:
    """The outcome of :func:`decoupled.redesign.redesign` (SI units).

    Feasible: ``added`` per design link, ``actuator_map`` used and the
    ``actuator_inertias`` (diagonal of M_φ, kg·m²) it gives; ``objective``
    ('mass' or 'inertia') and its optimal value ``objective_value`` (kg or
    kg·m²). Infeasible: ``infeasibility`` says why. ``attempts`` lists every
    map tried; ``solve_time`` (s) is the solvers' wall time summed over them;
    ``samples`` the grid sizes of the decoupling conditions; ``total_time``
    (s) the whole call, model loading included; ``moving_mass`` (kg) the
    arm's own mass that is not welded to the world, before the redesign.
    """

    model: str
    source: Path | None
    feasible: bool
    objective: str
    objective_value: float | None
    actuator_map: ActuatorMap | None
    actuator_inertias: tuple[float, ...]
    added: tuple[AddedMass, ...]
    solver: str
    solve_time: float
    attempts: tuple[Attempt, ...]
    samples: dict
    max_added_mass: float | None = None
    infeasibility: Infeasibility | None = None
    total_time: float = 0.0
    moving_mass: float | None = None

    @property
    def total_added_mass(self) -> float:
        return float(sum(a.mass for a in self.added))

    @property
    def added_mass_ratio(self) -> float | None:
        """Total added mass / the arm's moving mass (None if unknown or infeasible)."""
        if not self.feasible or not self.moving_mass:
            return None
        return self.total_added_mass / self.moving_mass

    @property
    def warnings(self) -> tuple[str, ...]:
        """One line each: what a feasible design does that a user should
        know before building it (a design far heavier than the arm)."""
        ratio = self.added_mass_ratio
        if ratio is None or ratio <= HEAVY_DESIGN_FACTOR:
            return ()
        return (f"the design adds {self.total_added_mass:.4g} kg, {ratio:.3g} times the "
                f"arm's own moving mass of {self.moving_mass:.4g} kg (warned above "
                f"{HEAVY_DESIGN_FACTOR:g} times): the envelopes are small, so the "
                "counterweights sit close to the joints and must be heavy; larger envelopes "
                "(--radius, --envelope) need less mass, and --max-added-mass KG caps it "
                "(no design if none fits under the cap)",)

    def added_mass(self, link: str) -> AddedMass:
        for added in self.added:
            if added.link == link:
                return added
        raise KeyError(link)

    def to_dict(self) -> dict:
        document = {
            "feasible": self.feasible,
            "total_added_mass": self.total_added_mass if self.feasible else None,
            "added_mass": {a.link: a.mass for a in self.added} if self.feasible else None,
            "actuator_map": (None if self.actuator_map is None
                             else self.actuator_map.matrix.tolist()),
            "actuator_names": (None if self.actuator_map is None
                               else list(self.actuator_map.names)),
            "joint_names": (None if self.actuator_map is None
                            else list(self.actuator_map.joint_names)),
            "actuator_map_description": (None if self.actuator_map is None
                                         else describe(self.actuator_map)),
            "actuator_inertias": list(self.actuator_inertias) if self.feasible else None,
            "objective": {"name": self.objective, "value": self.objective_value,
                          "unit": "kg" if self.objective == "mass" else "kg·m²"},
            "max_added_mass": self.max_added_mass,
            "solver": self.solver,
            "solve_time": self.solve_time,
            "total_time": self.total_time,
            "model": self.model,
            "source": None if self.source is None else str(self.source),
            "samples": dict(self.samples),
            "maps_tried": [{"matrix": [list(r) for r in a.matrix], "relocations": a.relocations,
                            "status": a.status, "objective": a.objective}
                           for a in self.attempts],
            "links": [a.to_dict() for a in self.added] if self.feasible else None,
            "moving_mass": self.moving_mass,
            "added_mass_ratio": self.added_mass_ratio,
            "warnings": list(self.warnings),
            "infeasibility": None if self.infeasibility is None else self.infeasibility.to_dict(),
        }
        return document

    def to_urdf(self, path) -> Path:
        """Writes the redesigned URDF to ``path`` (atomically) and returns it:
        the source URDF with the added mass folded into the link inertials,
        the actuator map and each counterweight drawn; see
        :mod:`decoupled.redesign.urdf_output`."""
        from decoupled.redesign.urdf_output import write_redesigned_urdf

        if not self.feasible:
            raise InputError(f"no redesign to write: {self.infeasibility.reason}")
        if self.source is None:
            raise InputError("to_urdf needs the URDF the redesign started from; this result "
                             "came from a plant: call redesign() with the URDF's path")
        return write_redesigned_urdf(self, path)


def _json_number(value: float) -> float | None:
    return value if math.isfinite(value) else None
