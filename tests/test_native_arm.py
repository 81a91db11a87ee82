"""decoupled.compiled.native_arm: an arm's loop with its plant's equations of motion in C.

Oracles: the MultibodyPlant's own ``CalcTimeDerivatives`` at random states
(the compiled forward dynamics), and the compiled engine (the plant itself in
Drake's Simulator) — the same steps and the same numbers to rounding on every
controller of the registry; the twisting controller, whose law switches,
well within either engine's integration error.
"""

import re

import numpy as np
import pytest

from decoupled.compiled import c_build
from decoupled.compiled.native_arm import NativeArmLoop, NativeArmUnsupported, plant_equations
from decoupled.controllers import CONTROLLERS
from decoupled.engines import run_arm_loop
from decoupled.errors import InputError
from decoupled.scenarios import arm
from decoupled.simulation import default_simulator_config
from decoupled.validation import ValidationOptions, build_decoupled_loop, simulate_arm, validate

pytestmark = pytest.mark.skipif(not c_build.compiler_available(),
                                reason="no C compiler (cc or $CC) for the native engine")

SHORT = 0.3  # s: a quick motion (the bang-bang's tf), switches at 0.15 s
URDF = pytest.importorskip("decoupled.models.loading").resolve_path("2r_decoupled")


def loop_of(model, controller="lqr", friction=None, gains="2r", duration=SHORT, **kwargs):
    return build_decoupled_loop(model, controller, gains=gains, duration=duration,
                                friction=friction, **kwargs)


def assert_close(native, compiled, rel):
    for a, b in zip(compiled.joints, native.joints, strict=True):
        for metric in ("ise", "joule", "max_torque"):
            assert getattr(b, metric) == pytest.approx(getattr(a, metric), rel=rel), \
                (a.joint, metric)
        # the final error is ~1e-10 rad: compared with the motion (π/2)
        assert b.final_error == pytest.approx(a.final_error, rel=rel, abs=rel * np.pi / 2)


@pytest.mark.parametrize("controller", [c for c in CONTROLLERS if c != "twisting"])
@pytest.mark.parametrize("friction", [None, arm("2r").friction], ids=["frictionless", "friction"])
def test_native_arm_takes_the_compiled_engines_steps_and_gives_its_numbers(controller, friction):
    native = simulate_arm(loop=loop_of("2r_decoupled", controller, friction), engine="native")
    compiled = simulate_arm(loop=loop_of("2r_decoupled", controller, friction),
                            engine="compiled")
    assert native.parameters["engine"] == "native"
    assert compiled.parameters["engine"] == "compiled"
    assert native.steps == compiled.steps
    assert_close(native, compiled, rel=1e-8)
    for field in ("time", "q", "v", "control", "actuation", "phi_desired"):
        x, y = getattr(compiled.trace, field), getattr(native.trace, field)
        assert x.shape == y.shape
        assert np.allclose(y, x, rtol=0, atol=1e-8 * max(np.max(np.abs(x)), 1.0)), field
    assert native.warnings == compiled.warnings


def test_the_kr16_loops_agree_too():
    for controller in ("lqr", "lead", "mrac"):
        runs = [simulate_arm(loop=loop_of("kr16_decoupled", controller, gains="3r",
                                          duration=1.0), engine=engine)
                for engine in ("native", "compiled")]
        assert runs[0].steps == runs[1].steps
        assert_close(*runs, rel=1e-8)


def test_twisting_agrees_far_within_the_integration_error():
    # The switching law turns the plant's rounding (articulated-body algorithm vs
    # a Cholesky solve) into differences of up to 2e-5 (max torque); at this
    # accuracy both engines are 4e-4 from the converged run (8-20x the difference).
    loop = loop_of("kr16_decoupled", "twisting", gains="3r", duration=1.0)
    config = default_simulator_config()
    native, compiled = (run_arm_loop(loop, engine=e, horizon=1.0, config=config,
                                     max_steps=100_000, what="kr16") for e in
                        ("native", "compiled"))
    config.accuracy = 1e-9
    converged = run_arm_loop(loop, engine="compiled", horizon=1.0, config=config,
                             max_steps=1_000_000, what="kr16")
    for metric in ("joule", "max_torque"):
        a, b, c = (getattr(r, metric) for r in (native, compiled, converged))
        engines = np.max(np.abs(a - b) / np.abs(c))
        integration = np.max(np.abs(b - c) / np.abs(c))
        assert engines < integration / 5, metric
    assert abs(native.steps - compiled.steps) <= 0.01 * compiled.steps


def test_the_compiled_forward_dynamics_are_the_plants():
    loop = loop_of("kr16_decoupled", "lqr", gains="3r")
    native = NativeArmLoop(loop)
    plant = loop.plant
    context = plant.CreateDefaultContext()
    derivatives = plant.AllocateTimeDerivatives()
    rng = np.random.default_rng(3)
    x = native.initial_state()
    n = plant.num_multibody_states()
    for _ in range(20):
        x[:n] = rng.uniform(-3, 3, n)
        xdot, y = native.evaluate(float(rng.uniform(0, 1)), x)
        plant.SetPositionsAndVelocities(context, x[:n])
        u = y[native._rows["actuation"]]
        plant.get_actuation_input_port().FixValue(context, u)
        plant.CalcTimeDerivatives(context, derivatives)
        expected = derivatives.CopyToVector()
        assert np.allclose(xdot[:n], expected, rtol=1e-12, atol=1e-12 * np.max(np.abs(expected)))


def _urdf_with(tmp_path, joint_extra="", actuator_extra=""):
    text = URDF.read_text().replace("<robot ", '<robot xmlns:drake="http://drake.mit.edu" ', 1)
    text = re.sub(r"(<limit [^>]*/>)", r"\1" + joint_extra, text)
    text = text.replace("<mechanicalReduction>1</mechanicalReduction>",
                        "<mechanicalReduction>1</mechanicalReduction>" + actuator_extra)
    path = tmp_path / "2r_variant.urdf"
    path.write_text(text)
    return str(path)


def test_joint_damping_and_rotor_inertia_are_modelled(tmp_path):
    urdf = _urdf_with(tmp_path, joint_extra='<dynamics damping="0.05"/>',
                      actuator_extra='<drake:rotor_inertia value="0.002"/>'
                                     '<drake:gear_ratio value="3"/>')
    loop = loop_of(urdf, "lqr")
    assert loop.plant.get_joint_actuator(loop.plant.GetJointActuatorIndices()[0]) \
        .default_rotor_inertia() == 0.002
    joint = loop.plant.GetJointByName("joint_1")
    assert joint.default_damping() == 0.05
    native = simulate_arm(loop=loop, engine="native")
    compiled = simulate_arm(loop=loop_of(urdf, "lqr"), engine="compiled")
    assert native.steps == compiled.steps
    assert_close(native, compiled, rel=1e-8)


def test_effort_limits_are_clamped_as_drake_clamps_them():
    kwargs = dict(gains="3r", duration=1.0, allow_coupled=True, enforce_effort_limits=True)
    runs = [simulate_arm(loop=loop_of("kr16_original", "lqr", **kwargs), engine=engine)
            for engine in ("native", "compiled")]
    assert any("Drake clamped the actuation" in w for w in runs[0].warnings)
    assert runs[0].warnings == runs[1].warnings
    assert_close(*runs, rel=1e-7)


def test_a_plant_the_equations_do_not_model_is_refused_by_the_check():
    native = NativeArmLoop(loop_of("2r_decoupled"))
    # Judged against another arm's plant (a payload the equations do not have):
    from decoupled.sweep.arm import load_with_payload

    other = loop_of(load_with_payload("2r_decoupled", mass=1.0, position=(0.1, 0, 0)),
                    allow_coupled=True)
    with pytest.raises(NativeArmUnsupported, match=r"^the native engine's equations of "
                       r"'2r_decoupled' differ from the MultibodyPlant's by \S+ \(relative\) "
                       r"at a check state: the plant has something they do not model; use "
                       r"the compiled engine"):
        native.check_plant(other.plant)


def test_a_discrete_plant_is_refused():
    from pydrake.multibody.plant import MultibodyPlant

    plant = MultibodyPlant(time_step=0.01)
    plant.Finalize()
    with pytest.raises(NativeArmUnsupported, match=r"^the native engine runs continuous-time "
                       r"plants; this MultibodyPlant is discrete \(time_step > 0\)"):
        plant_equations(plant, [])


def test_auto_runs_compiled_where_the_native_engine_cannot(monkeypatch):
    import decoupled.compiled.native_arm as native_arm

    def unsupported(self, loop):
        raise NativeArmUnsupported("not this plant (simulated)")

    monkeypatch.setattr(native_arm.NativeArmLoop, "__init__", unsupported)
    result = simulate_arm(loop=loop_of("2r_decoupled"))
    assert result.parameters["engine"] == "compiled"
    with pytest.raises(InputError, match=r"^not this plant \(simulated\)$"):
        simulate_arm(loop=loop_of("2r_decoupled"), engine="native")


def test_without_a_compiler_auto_runs_compiled(monkeypatch):
    monkeypatch.setenv("CC", "/nonexistent/cc")
    assert simulate_arm(loop=loop_of("2r_decoupled")).parameters["engine"] == "compiled"
    with pytest.raises(InputError, match=r"^the native engine needs a C compiler"):
        simulate_arm(loop=loop_of("2r_decoupled"), engine="native")


def test_validate_runs_the_engine_asked_for_and_says_which():
    v = validate("2r_decoupled", options=ValidationOptions(controller="lqr", tf=SHORT,
                                                           computed_torque=False))
    assert v.redesigned.run.parameters["engine"] == "native"
    assert v.redesigned.prediction[0].parameters["engine"] == "native"
    assert v.to_dict()["options"]["engine"] == "auto"
    compiled = validate("2r_decoupled", options=ValidationOptions(
        controller="lqr", tf=SHORT, computed_torque=False, engine="compiled"))
    assert compiled.redesigned.run.parameters["engine"] == "compiled"
    for a, b in zip(v.redesigned.run.joints, compiled.redesigned.run.joints, strict=True):
        assert a.joule == pytest.approx(b.joule, rel=1e-8)
    with pytest.raises(InputError, match=r"^unknown engine 'fast'; choose auto, native, "
                       r"compiled, diagram"):
        ValidationOptions(engine="fast")
