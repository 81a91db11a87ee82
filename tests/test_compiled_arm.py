"""decoupled.compiled.arm_loop: an arm's loop compiled around its MultibodyPlant.

Every controller of the registry, with and without friction, on the
redesigned 2R arm and on a coupled arm, gives the Diagram's numbers: the same
steps, ISE, Joule and max torque to 1e-9, and the same traces.
"""

import numpy as np
import pytest

from decoupled.controllers import CONTROLLERS
from decoupled.models.loading import load_model
from decoupled.scenarios import arm
from decoupled.validation import build_decoupled_loop, simulate_arm
from decoupled.validation.computed_torque import ComputedTorqueLoop
from decoupled.validation.reference import arm_reference

SHORT = 0.3  # s: a quick motion (the bang-bang's tf), switches at 0.15 s


def run(model, controller, engine, friction=None, allow_coupled=False):
    loop = build_decoupled_loop(model, controller, gains="2r", duration=SHORT,
                                friction=friction, allow_coupled=allow_coupled)
    return simulate_arm(loop=loop, engine=engine)


@pytest.mark.parametrize("controller", CONTROLLERS)
@pytest.mark.parametrize("friction", [None, arm("2r").friction], ids=["frictionless", "friction"])
def test_compiled_arm_matches_the_diagram(controller, friction):
    diagram = run("2r_decoupled", controller, "diagram", friction)
    compiled = run("2r_decoupled", controller, "compiled", friction)
    assert compiled.steps == diagram.steps
    # The final error is ~1e-10 rad: compared to the motion (1e-9 of π/2), as the
    # PID's ulp-level rounding difference (see test_compiled) shows there.
    for a, b in zip(diagram.joints, compiled.joints, strict=False):
        for metric in ("ise", "joule", "max_torque"):
            assert getattr(b, metric) == pytest.approx(getattr(a, metric), rel=1e-9,
                                                       abs=1e-300), (a.joint, metric)
        assert b.final_error == pytest.approx(a.final_error, rel=1e-9, abs=1.6e-9), a.joint
    for field in ("time", "q", "v", "control", "actuation", "phi_desired", "phi_dot_desired"):
        x, y = getattr(diagram.trace, field), getattr(compiled.trace, field)
        assert x.shape == y.shape
        assert np.allclose(y, x, rtol=0, atol=1e-9 * max(np.max(np.abs(x)), 1.0)), field
    assert compiled.warnings == diagram.warnings


def test_coupled_arm_compiles_too():
    # The original 2R arm: gravity and coupling act through the plant, which stays.
    diagram = run("2r_coupled", "lqr", "diagram", allow_coupled=True)
    compiled = run("2r_coupled", "lqr", "compiled", allow_coupled=True)
    assert compiled.steps == diagram.steps
    assert [j.joule for j in compiled.joints] == pytest.approx([j.joule for j in diagram.joints],
                                                               rel=1e-9)


def test_computed_torque_compiles_but_is_not_run_compiled_by_default():
    def loop():
        model, control_model = load_model("2r_coupled"), load_model("2r_coupled")
        reference = arm_reference(model.actuator_map, model.joint_limits, duration=SHORT)
        return ComputedTorqueLoop(model, control_model, reference, kp=400.0, kd=40.0)

    # Even Drake's InverseDynamicsController flattens (its MultibodyPlant<Expression>
    # gives the inverse dynamics in closed form) and gives the same numbers ...
    diagram = simulate_arm(loop=loop(), engine="diagram")
    compiled = simulate_arm(loop=loop(), engine="compiled")
    assert compiled.steps == diagram.steps
    assert [j.joule for j in compiled.joints] == pytest.approx([j.joule for j in diagram.joints],
                                                               rel=1e-9)
    # ... but those expressions are large: by default such a loop runs native (its
    # controller's inverse dynamics in C, tests/test_native_arm.py), else on its Diagram.
    default = simulate_arm(loop=loop())
    assert default.steps == diagram.steps
    assert default.parameters["engine"] in ("native", "diagram")
