"""The paper's experiments: each arm's joint, controller gains and conditions,
and the bundled robots they belong to.

Printed values come from the paper's text; the three it leaves out were
recovered by fitting its tables (docs/REPRODUCTION.md): the 3R lead gain K0, the
3R LQR weights, and friction's sign. Every study of one joint takes its
controller parameters from an ``Arm`` here; a controller the paper did not
study (e.g. the PID) gets its spec's default for the arm's joint.

Robots (:data:`ROBOTS`) are the names every command takes: ``2r`` and
``kr16`` (the paper calls the KR 16 its "3R" arm; ``3r`` is accepted too).
"""

from __future__ import annotations

import dataclasses

from decoupled import controllers, paper
from decoupled.controllers import LeadParameters, LqrWeights, MracParameters, TwistingParameters
from decoupled.errors import InputError
from decoupled.systems.friction import StribeckParameters

#: Eq. (18) with θ0 = 0, θf = 90°, tf = 1 s (Sections 3 and 4).
PAPER_PROFILE = paper.trajectory()

#: The sampling step h by which the paper's "ISE" column divides ∫e²dt:
#: its ISE is Σe² over samples h apart (docs/REPRODUCTION.md): its fixed
#: integration step 1e-5 s, and 1e-4 s for the MRAC rows.
PAPER_ISE_STEP = {"lead": 1e-5, "lqr": 1e-5, "twisting": 1e-5, "mrac": 1e-4}


def paper_ise_step(controller: str) -> float:
    """h of the paper's ISE convention for ``controller`` (s); 1e-5 s, its
    integration step, for a controller it did not study."""
    return PAPER_ISE_STEP.get(controllers.spec(controller).name, 1e-5)

#: The phase lead angles of Tables II and III (deg).
PAPER_PHASE_LEADS = (6, 10, 20, 30, 40, 50, 60, 70, 80)


@dataclasses.dataclass(frozen=True)
class Arm:
    """One arm's first joint as the paper studies it.

    Attributes:
        name: "2r" or "3r".
        design_inertia: the decoupled inertia the controllers are designed for (kg·m²).
        uncertain_inertia: Section 4's true inertia under parameter error (kg·m²).
        friction_scale: Section 4's friction as a multiple of the 2R coefficients.
        lead, lqr, mrac, twisting: the paper's controller parameters.
    """

    name: str
    design_inertia: float
    uncertain_inertia: float
    friction_scale: float
    lead: LeadParameters
    lqr: LqrWeights
    mrac: MracParameters
    twisting: TwistingParameters

    def controller(self, name: str):
        """The paper's parameters for controller ``name`` on this joint, or,
        for a controller the paper did not study, its spec's default for
        this joint (InputError for an unknown name)."""
        spec = controllers.spec(name)
        if spec.name in PAPER_CONTROLLERS:
            return getattr(self, spec.name)
        return spec.default_parameters(self.design_inertia, self.controller)

    @property
    def friction(self) -> StribeckParameters:
        """Section 4's joint friction for this arm."""
        return StribeckParameters().scaled(self.friction_scale)


#: The controllers the paper studies (the fields of :class:`Arm`).
PAPER_CONTROLLERS = ("lead", "lqr", "mrac", "twisting")

ARMS = {
    "2r": Arm(
        name="2r",
        design_inertia=0.4,          # Section 3.2: first link of the 2R arm.
        uncertain_inertia=0.5,       # Section 4.1: the real inertia.
        friction_scale=1.0,          # Section 4: ref. [36]'s coefficients.
        # ωc = 89.44 rad/s and K0 = ωc²/I = 2×10⁴ N·m/rad (docs/REPRODUCTION.md).
        lead=LeadParameters(phase_lead_deg=70.0, crossover=89.44, gain=2.0e4),
        lqr=LqrWeights(q_position=6.0e5, q_velocity=2.0e4, r=0.05),  # eq. (28)
        mrac=MracParameters(gamma=2.0, lam=50.0),
        twisting=TwistingParameters(mu=1000.0, nu=1500.0, epsilon=0.8),
    ),
    "3r": Arm(
        name="3r",
        design_inertia=57.6,         # Section 3.2: "first link" of the KR 16.
        uncertain_inertia=72.0,      # Section 4.1.
        friction_scale=30.0,         # Section 4.2: 30 × the 2R friction.
        # K0 is not printed; 2×10⁶ N·m/rad reproduces Table III.
        lead=LeadParameters(phase_lead_deg=70.0, crossover=89.44, gain=2.0e6),
        # Q is not printed; these weights give the printed K = [109540, 40160].
        lqr=LqrWeights(q_position=6.0e8, q_velocity=8.0e7, r=0.05),
        mrac=MracParameters(gamma=200.0, lam=50.0),
        twisting=TwistingParameters(mu=140000.0, nu=230000.0, epsilon=0.8),
    ),
}


def arm(name) -> Arm:
    """The paper's "2r" or "3r" arm (an ``Arm`` is returned as is; a robot
    name, e.g. "kr16", gives that robot's arm)."""
    if isinstance(name, Arm):
        return name
    key = str(name).lower()
    if key in ARMS:
        return ARMS[key]
    if key in ROBOTS:
        return ARMS[ROBOTS[key].arm]
    raise InputError(f"unknown arm {name!r}; choose one of {', '.join(ARMS)}")


@dataclasses.dataclass(frozen=True)
class Robot:
    """A bundled robot: its redesigned model, its original, and whose paper
    gains (which ``Arm``) its controllers start from.

    Attributes:
        name: "2r" or "kr16".
        decoupled: the redesigned (dynamically decoupled) bundled model.
        original: the bundled model before the redesign.
        arm: the paper arm whose joint gains are carried over to each actuator.
    """

    name: str
    decoupled: str
    original: str
    arm: str

    @property
    def gains(self) -> Arm:
        return ARMS[self.arm]

    def model(self, original: bool = False) -> str:
        return self.original if original else self.decoupled


ROBOTS = {
    "2r": Robot("2r", decoupled="2r_decoupled", original="2r_coupled", arm="2r"),
    "kr16": Robot("kr16", decoupled="kr16_decoupled", original="kr16_original", arm="3r"),
}

#: Other names accepted for a robot.
ROBOT_ALIASES = {"3r": "kr16"}


def robot(name) -> Robot:
    """The bundled robot "2r" or "kr16" ("3r", the paper's name, for "kr16")."""
    key = str(name).lower()
    key = ROBOT_ALIASES.get(key, key)
    try:
        return ROBOTS[key]
    except KeyError:
        raise InputError(f"unknown robot {name!r}; choose one of {', '.join(ROBOTS)}") from None
