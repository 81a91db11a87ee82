"""The KUKA KR 16 R1610 supporting structure (paper, Table I) and its redesign.

Frames follow Table I: link i's frame has its origin on joint i's axis, z along
that axis and x along the link towards joint i + 1, so Table I's Ix, Iy, Iz are
the diagonal of the link's inertia in its own frame. Link 1 stands vertical
(z1 up, centre of mass lc1 up the axis, joint 2 at l1). Joints 2 and 3 are
horizontal and parallel; at q = 0 links 2 and 3 point horizontally along the
world x axis (the paper's θ2 = θ3 = 0 in eq. 9) and positive q2, q3 raise them.

The redesign (:func:`redesign`) makes the arm dynamically decoupled:

* the third motor moves onto joint 2's axis and drives link 3's absolute
  angle through a parallelogram or belt, φ3 = q2 + q3 (taken massless);
* gravity is balanced by counterweights: link 3's centre of mass is brought
  onto joint 3 (the paper's lc3 = 0) and links 2 + 3 onto joint 2
  (m2 r2 = m3 l2, with the counterweighted masses);
* the inertia conditions (12) Ix2 = Iy2 + m3 l2² + m2 r2² and (13) Ix3 = Iy3.

Each counterweight is a pair of equal steel spheres at (−setback, ±lateral
offset, 0) in its link's frame. Set beside the link in its plane of motion,
the same masses balance gravity (through the setback) and supply the moment
about the link's x axis that (12) and (13) ask for (through the lateral
offset), which costs far less mass than a counterweight on the link's axis plus
a separate inertia addition. The lateral offset is the one design choice; the
masses and setbacks follow from the conditions in closed form, link 3 first
(its counterweight adds to the mass that link 2 must balance).

Drawn geometry: each Table I link is the uniform solid cylinder with its mass
and moments (:meth:`~decoupled.models.rigid_body.RigidBody.equivalent_cylinder`:
radii 0.16, 0.14, 0.08 m, lengths within 0.5 % of l1, l2, l3), orange; the
counterweights are their steel spheres, blue (their cross-bars and struts are
drawn but massless). The motors sit on their joint axes: motor 1 on the base,
motor 2 on link 1, motor 3 at the elbow (original) or on link 1 coaxial with
joint 2 with a belt along link 2 (redesign). Like the paper's model, ours gives
motors and belt no mass.

The paper's own redesign (:func:`paper_printed_redesign`) keeps Table I's
Iy2 = Iz2 = 6.43 kg·m² while raising Ix2 to ≈ 57.7 kg·m², which violates the
triangle inequality Ix ≤ Iy + Iz: no rigid body has that inertia.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from decoupled import paper
from decoupled.models.actuator_map import ActuatorMap
from decoupled.models.counterweights import CounterweightPair, counterweight_pair
from decoupled.models.rigid_body import RigidBody
from decoupled.models.urdf_writer import Link, RevoluteJoint, SerialArm
from decoupled.models.visuals import BASE, MOTOR, ORIGINAL, TRANSMISSION, Visual, box, cylinder

GRAVITY = 9.81
"""Magnitude of gravity (m/s²), as in Drake's default gravity field."""

DEFAULT_LATERAL_OFFSET = 0.6
"""Lateral offset (m) of the counterweight spheres from the link's axis. The
first two actuator inertias have a shallow minimum over the offset near
0.65–0.7 m and are within 1 % of it here; larger offsets save mass (about
440 kg moving at 0.9 m against 650 kg here) but sweep a wider envelope,
smaller ones cost both (about 1240 kg and +20 % inertia at 0.4 m)."""



PEAK_ACCELERATION = paper.trajectory().acceleration
"""Peak acceleration (rad/s²) of the paper's bang-bang motion, eq. (18):
4 θf / tf², 2π rad/s² for θf = 90° and tf = 1 s. Effort limits are sized
from it."""

_EFFORT_MARGIN = 1.5
_POSITION_LIMITS = ((-185.0, 185.0), (-35.0, 155.0), (-130.0, 154.0))  # deg
_VELOCITY_LIMIT = 3.5  # rad/s, above the bang-bang peak of π rad/s

# Drawn only (m): motors (radius, length), base, belt, counterweight struts.
_BIG_MOTOR = (0.08, 0.24)
_SMALL_MOTOR = (0.06, 0.18)
_MOTOR_AXIAL_OFFSET = 0.32  # motors 2 and 3 on joint 2's axis, either side of link 2
_ELBOW_MOTOR_OFFSET = 0.23  # the original motor 3, along joint 3's axis
_BASE_SIZE = (0.75, 0.75, 0.12)
_BELT_PLANE = -0.17  # along joints 2 and 3's axes, on motor 3's side
_PULLEY = (0.07, 0.04)
_STRUT_RADIUS = 0.03

ORIGINAL_NAME = "kr16_original"
DECOUPLED_NAME = "kr16_decoupled"


@dataclasses.dataclass(frozen=True)
class TableI:
    """The paper's Table I (SI): lengths l, masses m, centre-of-mass distances
    lc along each link from its joint, and moments Ix, Iy, Iz about each link's
    centre of mass (z = joint axis, x = along the link)."""

    l: tuple[float, float, float]
    m: tuple[float, float, float]
    lc: tuple[float, float, float]
    Ix: tuple[float, float, float]
    Iy: tuple[float, float, float]
    Iz: tuple[float, float, float]

    @classmethod
    def from_paper(cls) -> TableI:
        values = paper.parameters()["kuka_kr16_table1"]
        return cls(**{key: tuple(float(v) for v in values[key])
                      for key in ("l", "m", "lc", "Ix", "Iy", "Iz")})

    def link_body(self, i: int) -> RigidBody:
        """Link i (0-based) as built, in its link frame."""
        com = (0.0, 0.0, self.lc[0]) if i == 0 else (self.lc[i], 0.0, 0.0)
        return RigidBody.from_principal(self.m[i], com, (self.Ix[i], self.Iy[i], self.Iz[i]))


@dataclasses.dataclass(frozen=True)
class Kr16Redesign:
    """The decoupled KR 16 and every quantity derived on the way (SI).

    ``links`` are the composite links (Table I link plus counterweights) in
    their link frames. The starred and subscripted names follow the paper:
    ``Ix2``, ``Iy2``, ``Iz2`` are link 2's moments about its centre of mass,
    ``r2`` the distance of that centre of mass behind joint 2, ``I2_star`` and
    ``I3_star`` the moments that (12) and (13) equalise.
    """

    table: TableI
    counterweight_2: CounterweightPair
    counterweight_3: CounterweightPair
    links: tuple[RigidBody, RigidBody, RigidBody]
    r2: float
    Ix2: float
    Iy2: float
    Iz2: float
    Ix3: float
    Iy3: float
    Iz3: float

    @property
    def masses(self) -> tuple[float, float, float]:
        """Link masses (kg) with counterweights."""
        return tuple(float(body.mass) for body in self.links)

    @property
    def I2_star(self) -> float:
        """Eq. (12): Iy2 + m3 l2² + m2 r2² (kg·m²), which Ix2 equals."""
        m2, m3 = self.masses[1:]
        return self.Iy2 + m3 * self.table.l[1]**2 + m2 * self.r2**2

    @property
    def I3_star(self) -> float:
        """Eq. (13): Ix3 = Iy3 (kg·m²)."""
        return self.Ix3

    @property
    def actuator_inertias(self) -> tuple[float, float, float]:
        """Eqs. (15)–(17) (kg·m²): what motors 1, 2, 3 see."""
        m2, m3 = self.masses[1:]
        Iz1 = float(self.links[0].inertia[2, 2])
        return (Iz1 + self.I2_star + self.I3_star,
                self.Iz2 + m3 * self.table.l[1]**2 + m2 * self.r2**2,
                self.Iz3)

    def effort_limits(self) -> tuple[float, float, float]:
        """Motor torque limits (N·m): the bang-bang peak acceleration on each
        actuator inertia, with margin (no gravity load to carry)."""
        return tuple(_round_up(_EFFORT_MARGIN * inertia * PEAK_ACCELERATION)
                     for inertia in self.actuator_inertias)


def redesign(table: TableI | None = None,
             lateral_offset: float = DEFAULT_LATERAL_OFFSET) -> Kr16Redesign:
    """Computes the decoupled KR 16 from Table I (see the module docstring).

    ``lateral_offset`` (m) places both counterweight pairs; everything else is
    derived from Table I.
    """
    table = table or TableI.from_paper()
    l2 = table.l[1]
    link_2, link_3 = table.link_body(1), table.link_body(2)

    # Link 3 about joint 3: balance its first moment, and make Ix = Iy.
    inertia_3 = link_3.inertia_about((0, 0, 0))
    counterweight_3 = counterweight_pair(
        first_moment=link_3.mass * link_3.com[0],
        inertia_gap=inertia_3[1, 1] - inertia_3[0, 0],
        lateral_offset=lateral_offset)
    composite_3 = link_3 + counterweight_3.body()
    m3 = composite_3.mass

    # Link 2 about joint 2, carrying link 3's whole mass at joint 3: balance
    # both, and make Ix = Iy + m3 l2² (eq. 12 written about joint 2).
    inertia_2 = link_2.inertia_about((0, 0, 0))
    counterweight_2 = counterweight_pair(
        first_moment=link_2.mass * link_2.com[0] + m3 * l2,
        inertia_gap=inertia_2[1, 1] + m3 * l2**2 - inertia_2[0, 0],
        lateral_offset=lateral_offset)
    composite_2 = link_2 + counterweight_2.body()

    return Kr16Redesign(
        table=table,
        counterweight_2=counterweight_2,
        counterweight_3=counterweight_3,
        links=(table.link_body(0), composite_2, composite_3),
        r2=float(-composite_2.com[0]),
        Ix2=float(composite_2.inertia[0, 0]), Iy2=float(composite_2.inertia[1, 1]),
        Iz2=float(composite_2.inertia[2, 2]),
        Ix3=float(composite_3.inertia[0, 0]), Iy3=float(composite_3.inertia[1, 1]),
        Iz3=float(composite_3.inertia[2, 2]))


def paper_formula_inertias(table: TableI | None = None) -> tuple[float, float, float]:
    """Eqs. (15)–(17) evaluated as the paper does (kg·m²): Table I's masses and
    moments, r2 = m3 l2 / m2 without counterweights, I2* from (12) and
    I3* = Iy3 from (13). About 61.5, 57.7 and 2.25."""
    table = table or TableI.from_paper()
    _r2, moment = _paper_balance(table)
    I2_star = table.Iy[1] + moment
    I3_star = table.Iy[2]
    return (table.Iz[0] + I2_star + I3_star, table.Iz[1] + moment, table.Iz[2])


def _paper_balance(table: TableI) -> tuple[float, float]:
    """The paper's gravity balance without counterweights: r2 = m3 l2 / m2 (m)
    and the moment m3 l2² + m2 r2² (kg·m²) it adds about joint 2."""
    m2, m3 = table.m[1:]
    l2 = table.l[1]
    r2 = m3 * l2 / m2
    return r2, m3 * l2**2 + m2 * r2**2


def paper_printed_redesign(table: TableI | None = None) -> tuple[RigidBody, RigidBody, RigidBody]:
    """The links as the paper prints its redesign: Table I's masses, link 3's
    centre of mass on joint 3 with Ix3 = Iy3, link 2's a distance r2 behind
    joint 2 with Ix2 = I2* (≈ 57.7 kg·m²) and Iy2 = Iz2 = 6.43 kg·m².
    Link 2 is not a physical rigid body (its moments violate the triangle
    inequality); this exists to show that the toolkit rejects it."""
    table = table or TableI.from_paper()
    m2, m3 = table.m[1:]
    r2, moment = _paper_balance(table)
    I2_star = table.Iy[1] + moment
    link_2 = RigidBody.from_principal(m2, (-r2, 0, 0), (I2_star, table.Iy[1], table.Iz[1]))
    link_3 = RigidBody.from_principal(m3, (0, 0, 0), (table.Iy[2], table.Iy[2], table.Iz[2]))
    return (table.link_body(0), link_2, link_3)


def original_gravity_torques(table: TableI | None = None) -> tuple[float, float, float]:
    """Gravity torques (N·m) that motors 1, 2, 3 hold at q = 0 (arm horizontal)."""
    table = table or TableI.from_paper()
    (_, l2, _), (_, m2, m3), (_, lc2, lc3) = table.l, table.m, table.lc
    return (0.0, GRAVITY * (m2 * lc2 + m3 * (l2 + lc3)), GRAVITY * m3 * lc3)


def _original_inertias_outstretched(table: TableI) -> tuple[float, float, float]:
    """Diagonal of M(q = 0) (kg·m²) of the arm as built: links 2 and 3 along
    the horizontal; about the vertical, link i's y axis is vertical."""
    (_, l2, _), (_, m2, m3), (_, lc2, lc3) = table.l, table.m, table.lc
    reach_3 = l2 + lc3
    return (table.Iz[0] + table.Iy[1] + m2 * lc2**2 + table.Iy[2] + m3 * reach_3**2,
            table.Iz[1] + m2 * lc2**2 + table.Iz[2] + m3 * reach_3**2,
            table.Iz[2] + m3 * lc3**2)


def _round_up(torque: float, step: float = 10.0) -> float:
    return step * math.ceil(torque / step)


def _joints(table: TableI, efforts) -> tuple[RevoluteJoint, ...]:
    placements = (((0, 0, 0), (0, 0, 0)),
                  ((0, 0, table.l[0]), (math.pi / 2, 0, 0)),
                  ((table.l[1], 0, 0), (0, 0, 0)))
    comments = ("A1: vertical.",
                "A2: horizontal, on joint 1's axis at l1; rpy turns z to -y of "
                "link 1 so that positive q2 raises link 2.",
                "A3: parallel to A2, at l2 along link 2.")
    parents = ("world", "link_1", "link_2")
    joints = []
    for i in range(3):
        lower, upper = _POSITION_LIMITS[i]
        joints.append(RevoluteJoint(
            name=f"joint_{i + 1}", parent=parents[i], child=f"link_{i + 1}",
            xyz=placements[i][0], rpy=placements[i][1], axis=(0, 0, 1),
            lower=math.radians(lower), upper=math.radians(upper),
            velocity=_VELOCITY_LIMIT, effort=efforts[i], comment=comments[i]))
    return tuple(joints)


def _link_cylinder(name: str, body: RigidBody, i: int) -> Visual:
    """Link i (0-based) of Table I as the solid cylinder with its inertia."""
    axis = 2 if i == 0 else 0
    radius, length = body.equivalent_cylinder(axis)
    return cylinder(name, ORIGINAL, body.com, radius, length, axis)


def _motor(name: str, size, centre, axis: int) -> Visual:
    radius, length = size
    return cylinder(name, MOTOR, centre, radius, length, axis)


def _base_visuals() -> tuple[Visual, ...]:
    """The base and motor 1 on it, beside joint 1 (world frame)."""
    radius, length = _BIG_MOTOR
    return (box("base", BASE, (0, 0, -_BASE_SIZE[2] / 2), _BASE_SIZE),
            _motor("motor_1", _BIG_MOTOR, (-(0.16 + 0.04 + radius), 0, length / 2), 2))


def _link_visuals(table: TableI, relocated: bool) -> tuple[tuple[Visual, ...], ...]:
    """Visuals of links 1-3 from Table I, motors 2 and 3, and (redesign) the
    belt from motor 3 on joint 2's axis to link 3. Joint 2's axis is link 1's
    -y and links 2 and 3's z."""
    l1, l2 = table.l[0], table.l[1]
    links = [[_link_cylinder(f"link_{i + 1}_structure", table.link_body(i), i)]
             for i in range(3)]
    links[0].append(_motor("motor_2", _BIG_MOTOR, (0, -_MOTOR_AXIAL_OFFSET, l1), 1))
    if relocated:
        links[0].append(_motor("motor_3", _SMALL_MOTOR, (0, _MOTOR_AXIAL_OFFSET, l1), 1))
        radius, width = _PULLEY
        links[1] += [cylinder("belt_pulley_joint_2", TRANSMISSION, (0, 0, _BELT_PLANE),
                              radius, width, 2)]
        links[1] += [box(f"belt_{side}", TRANSMISSION, (l2 / 2, sign * radius, _BELT_PLANE),
                         (l2, 0.012, 0.6 * width))
                     for side, sign in (("upper", 1), ("lower", -1))]
        links[2].append(cylinder("belt_pulley_joint_3", TRANSMISSION, (0, 0, _BELT_PLANE),
                                 radius, width, 2))
    else:
        links[1].append(_motor("motor_3", _SMALL_MOTOR, (l2, 0, _ELBOW_MOTOR_OFFSET), 2))
    return tuple(tuple(v) for v in links)


def _limits_note() -> str:
    ranges = ", ".join(f"{lower:g}..{upper:g}" for lower, upper in _POSITION_LIMITS)
    return (f"Joint ranges {ranges} deg: plausible for an industrial\n"
            "arm's first three axes (the paper gives none). Speed limits "
            f"{_VELOCITY_LIMIT:g} rad/s,\nabove the bang-bang peak of pi rad/s.")


def original_arm(table: TableI | None = None) -> SerialArm:
    """The KR 16 supporting structure as built (Table I)."""
    table = table or TableI.from_paper()
    gravity = original_gravity_torques(table)
    inertias = _original_inertias_outstretched(table)
    efforts = tuple(_round_up(_EFFORT_MARGIN * (g + inertia * PEAK_ACCELERATION))
                    for g, inertia in zip(gravity, inertias))
    description = (
        "KUKA KR 16 R1610 supporting structure as built: the paper's Table I.\n"
        "Link frames: z along the link's joint axis, x along the link (Table I's\n"
        "axes), so each <inertia> is Table I's (Ix, Iy, Iz) about the centre of mass\n"
        "at lc along the link. At q = 0 links 2 and 3 are horizontal along world x.\n"
        "Gravity-loaded and coupled: at q = 0 motors 2 and 3 hold "
        f"{gravity[1]:.4g} and {gravity[2]:.4g} N m.\n"
        f"Effort limits (N m) {', '.join(f'{e:g}' for e in efforts)}: 1.5 x (gravity torque "
        "at q = 0\n+ the joint's inertia at q = 0 x the bang-bang peak acceleration "
        "2 pi rad/s^2),\nrounded up to 10 N m.\n"
        + _limits_note())
    visuals = _link_visuals(table, relocated=False)
    links = (Link("world", None, "The base; motor 1 (drawn only).", _base_visuals()),) + tuple(
        Link(f"link_{i + 1}", table.link_body(i), f"Table I, link {i + 1}; drawn as the "
             "solid cylinder with its inertia" + _MOTORS_DRAWN[i], visuals[i])
        for i in range(3))
    return SerialArm(ORIGINAL_NAME, description, links, _joints(table, efforts))


_MOTORS_DRAWN = ("; motor 2 drawn only.", ".", "; motor 3 drawn only.")


def _redesign_actuator_map() -> ActuatorMap:
    matrix = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 1.0, 1.0]])
    joints = tuple(f"joint_{i + 1}" for i in range(3))
    return ActuatorMap(("motor_1", "motor_2", "motor_3"), joints, matrix)


def _pair_comment(pair: CounterweightPair) -> str:
    return (f"two steel spheres of {pair.mass:.4g} kg (radius {pair.radius:.3g} m) at "
            f"x = -{pair.setback:.4g} m,\n    y = +/-{pair.lateral_offset:.4g} m")


def decoupled_arm(design: Kr16Redesign | None = None) -> SerialArm:
    """The redesigned KR 16 as a URDF description (see :func:`redesign`)."""
    design = design or redesign()
    motor_efforts = design.effort_limits()
    # Joint 2 carries motor 2's torque and, by τ_q = Tᵀ τ_φ, motor 3's too.
    efforts = (motor_efforts[0], motor_efforts[1] + motor_efforts[2], motor_efforts[2])
    inertias = design.actuator_inertias
    paper_values = paper_formula_inertias(design.table)
    description = (
        "KUKA KR 16 R1610 supporting structure redesigned for dynamic decoupling\n"
        "(paper, Sec. 2.2), made physically valid; computed from Table I by\n"
        "decoupled.models.kr16.redesign(). Frames as in kr16_original.urdf.\n"
        "- Motor 3 sits on joint 2's axis and drives link 3's absolute angle\n"
        "  (phi3 = q2 + q3, see <decoupled:actuator_map>); its transmission is massless.\n"
        "- Gravity balancing: link 3's centre of mass on joint 3, links 2+3 on joint 2.\n"
        "- Eq. (12) Ix2 = Iy2 + m3 l2^2 + m2 r2^2 and eq. (13) Ix3 = Iy3 hold.\n"
        "Counterweights (each pair in its link's plane of motion, beside the link):\n"
        f"- link 2: {_pair_comment(design.counterweight_2)}\n"
        f"- link 3: {_pair_comment(design.counterweight_3)}\n"
        f"Link masses {', '.join(f'{m:.4g}' for m in design.masses)} kg "
        f"(Table I: {', '.join(f'{m:g}' for m in design.table.m)} kg).\n"
        f"Actuator inertias (eqs. 15-17) {', '.join(f'{i:.4g}' for i in inertias)} kg m^2;\n"
        f"the paper's formulas on Table I give {', '.join(f'{i:.4g}' for i in paper_values)}.\n"
        "The spheres sweep the links' plane of motion: this is a dynamic model, not\n"
        "a collision-free layout.\n"
        f"Motor effort limits (N m) {', '.join(f'{e:g}' for e in motor_efforts)}: 1.5 x "
        "the actuator inertia\nx the bang-bang peak acceleration 2 pi rad/s^2, rounded "
        "up to 10 N m; joint 2's\nlimit is motors 2 + 3 (joint torques are T^T times "
        "motor torques).\n"
        + _limits_note())
    link_comments = (
        "Table I, link 1 (centre of mass on the vertical axis already); motors 2 and 3 "
        "drawn only.",
        "Table I link 2 plus its counterweight pair; centre of mass r2 behind joint 2. "
        "Struts and belt drawn only.",
        "Table I link 3 plus its counterweight pair; centre of mass on joint 3. "
        "Struts and pulley drawn only.")
    visuals = list(_link_visuals(design.table, relocated=True))
    visuals[1] += design.counterweight_2.visuals("counterweight_2", _STRUT_RADIUS)
    visuals[2] += design.counterweight_3.visuals("counterweight_3", _STRUT_RADIUS)
    links = (Link("world", None, "The base; motor 1 (drawn only).", _base_visuals()),) + tuple(
        Link(f"link_{i + 1}", body, link_comments[i], visuals[i])
        for i, body in enumerate(design.links))
    return SerialArm(DECOUPLED_NAME, description, links, _joints(design.table, efforts),
                     _redesign_actuator_map())


def paper_printed_arm() -> SerialArm:
    """The paper's printed redesign as a URDF description. Not physical:
    strict parsing rejects it (Drake alone would warn and substitute)."""
    bodies = paper_printed_redesign()
    links = (Link("world", None),) + tuple(
        Link(f"link_{i + 1}", body) for i, body in enumerate(bodies))
    original = original_arm()
    return SerialArm("kr16_paper_printed",
                     "The paper's printed KR 16 redesign: link 2 violates the triangle "
                     "inequality.", links, original.joints, _redesign_actuator_map())
