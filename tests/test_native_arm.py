"""decoupled.compiled.native_arm: an arm's loop with its plant's dynamics in C.

Oracles: the MultibodyPlant's own ``CalcTimeDerivatives`` at random states
(the compiled forward dynamics: bodies on weld, revolute and prismatic
joints, a branching tree, damping, rotor inertia), and the compiled engine (the plant itself in
Drake's Simulator) — the same steps and the same numbers to rounding on every
controller of the registry; the twisting controller, whose law switches,
well within either engine's integration error.
"""

import re
import sys

import numpy as np
import pytest

from decoupled.compiled import c_build
from decoupled.compiled.native_arm import NativeArmLoop, NativeArmUnsupported, plant_parameters
from decoupled.controllers import CONTROLLERS
from decoupled.engines import run_arm_loop
from decoupled.errors import InputError
from decoupled.models.loading import resolve_path
from decoupled.scenarios import arm
from decoupled.simulation import default_simulator_config
from decoupled.validation import ValidationOptions, build_decoupled_loop, simulate_arm, validate

pytestmark = pytest.mark.skipif(not c_build.compiler_available(),
                                reason="no C compiler (cc or $CC) for the native engine")

SHORT = 0.3  # s: a quick motion (the bang-bang's tf), switches at 0.15 s
URDF = resolve_path("2r_decoupled")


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
    # The switching law turns the plant's rounding (Drake's articulated-body
    # algorithm vs Newton-Euler, composite bodies and Cholesky) into differences
    # of up to 2.4e-5 (max torque) and 2.3e-7 (Joule); at this accuracy the
    # engines are 4e-4 and 1e-6 from the converged run (16x and 4x the difference).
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
        assert engines < integration / 3, metric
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


def _urdf_with(tmp_path, joint_extra="", actuator_extra="", source=URDF):
    text = source.read_text().replace("<robot ", '<robot xmlns:drake="http://drake.mit.edu" ',
                                      1)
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
        plant_parameters(plant)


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
    from decoupled.validation.report import summary

    assert re.search(r"lqr on the redesigned arm \S+ s \(\d+ steps, native engine\)", summary(v))
    compiled = validate("2r_decoupled", options=ValidationOptions(
        controller="lqr", tf=SHORT, computed_torque=False, engine="compiled"))
    assert compiled.redesigned.run.parameters["engine"] == "compiled"
    for a, b in zip(v.redesigned.run.joints, compiled.redesigned.run.joints, strict=True):
        assert a.joule == pytest.approx(b.joule, rel=1e-8)
    with pytest.raises(InputError, match=r"^unknown engine 'fast'; choose auto, native, "
                       r"compiled, diagram"):
        ValidationOptions(engine="fast")


def _compiled_plant(plant):
    """v̇(q, v, b) of ``plant`` by native_plant.c alone (b: generalized forces)."""
    import ctypes

    from pydrake.symbolic import Variable

    from decoupled.compiled.c_build import library
    from decoupled.compiled.c_code import equations_source

    nv = plant.num_velocities()
    state = [Variable(f"s{i}") for i in range(2 * nv)]
    forces = [Variable(f"b{i}") for i in range(nv)]   # the forces as states: ḃ = 0
    tree, bodies = plant_parameters(plant)
    source, constants = equations_source(
        Variable("t"), [*state, *forces], [*state[nv:], *forces, *([0.0] * nv)], [],
        plant=(bodies, nv))
    lib = library(source)
    parameters = np.concatenate([constants, tree])
    pointer = ctypes.POINTER(ctypes.c_double)

    def vdot(q, v, b):
        x = np.concatenate([q, v, b])
        xdot, y = np.empty(len(x)), np.empty(1)
        lib.evaluate(parameters.ctypes.data_as(pointer), 0.0, x.ctypes.data_as(pointer),
                     xdot.ctypes.data_as(pointer), y.ctypes.data_as(pointer))
        return xdot[nv:2 * nv]

    return vdot


def test_the_tree_algorithms_match_drake_on_every_joint_type_and_a_branching_tree():
    from pydrake.math import RigidTransform, RollPitchYaw
    from pydrake.multibody.plant import MultibodyPlant
    from pydrake.multibody.tree import (
        PrismaticJoint,
        RevoluteJoint,
        SpatialInertia,
        UnitInertia,
        WeldJoint,
    )

    plant = MultibodyPlant(0.0)
    rng = np.random.default_rng(7)

    def body(name):
        mass = rng.uniform(0.5, 3.0)
        com = rng.uniform(-0.2, 0.2, 3)
        inertia = UnitInertia.SolidBox(*rng.uniform(0.1, 0.5, 3)).ShiftFromCenterOfMass(-com)
        return plant.AddRigidBody(name, SpatialInertia(mass, com, inertia))

    def pose():
        return RigidTransform(RollPitchYaw(rng.uniform(-1, 1, 3)), rng.uniform(-0.5, 0.5, 3))

    world = plant.world_frame()
    a, b, c, d, e = (body(n) for n in "abcde")
    joint = plant.AddJoint(RevoluteJoint("ja", world, a.body_frame(), [0, 0, 1], damping=0.3))
    plant.AddJoint(PrismaticJoint("jb", plant.AddFrame(
        _offset(a, pose())), b.body_frame(), [0.6, 0, 0.8]))
    plant.AddJoint(WeldJoint("jc", b.body_frame(), c.body_frame(), pose()))
    plant.AddJoint(RevoluteJoint("jd", plant.AddFrame(_offset(c, pose())),
                                 plant.AddFrame(_offset(d, pose())), [0, 1, 0]))
    plant.AddJoint(RevoluteJoint("je", plant.AddFrame(_offset(a, pose())), e.body_frame(),
                                 [1, 0, 0]))   # a second branch from a
    plant.AddJointActuator("motor", joint).set_default_rotor_inertia(0.01)
    plant.get_mutable_joint_actuator(plant.GetJointActuatorIndices()[0]) \
        .set_default_gear_ratio(5.0)
    plant.Finalize()
    vdot = _compiled_plant(plant)
    context = plant.CreateDefaultContext()
    derivatives = plant.AllocateTimeDerivatives()
    nv = plant.num_velocities()
    for _ in range(10):
        q, v, force = rng.uniform(-2, 2, nv), rng.uniform(-2, 2, nv), rng.uniform(-5, 5, nv)
        plant.SetPositionsAndVelocities(context, np.concatenate([q, v]))
        plant.get_actuation_input_port().FixValue(context, [0.0])
        plant.get_applied_generalized_force_input_port().FixValue(context, force)
        plant.CalcTimeDerivatives(context, derivatives)
        expected = derivatives.CopyToVector()[nv:]
        # damping is the loop's (an applied force), so it is added here
        damped = force - np.array([0.3 * v[0], 0, 0, 0])
        assert vdot(q, v, damped) == pytest.approx(expected, rel=1e-11, abs=1e-11)


_FRAMES = iter(range(10**9))


def _offset(body, pose):
    from pydrake.multibody.tree import FixedOffsetFrame

    # named by a counter: id(pose) repeats once a pose is freed (a flaky name clash)
    return FixedOffsetFrame(f"{body.name()}_{next(_FRAMES)}", body.body_frame(), pose)


def test_a_six_joint_arm_builds_and_agrees(tmp_path):
    from arms import turntable_arm

    from decoupled.models.urdf_writer import to_urdf

    path = tmp_path / "six.urdf"
    path.write_text(to_urdf(turntable_arm([10.0] * 6, [0.5] * 6, name="six"), generator="test"))
    runs = [simulate_arm(loop=loop_of(str(path), "lqr", allow_coupled=True), engine=e)
            for e in ("native", "compiled")]
    assert runs[0].steps == runs[1].steps
    assert_close(*runs, rel=1e-8)


def test_a_nan_from_the_compiled_plant_fails_the_check(monkeypatch):
    native = NativeArmLoop(loop_of("2r_decoupled"))
    real = NativeArmLoop.evaluate

    def broken(self, time, state):
        xdot, y = real(self, time, state)
        xdot[2] = np.nan
        return xdot, y

    monkeypatch.setattr(NativeArmLoop, "evaluate", broken)
    with pytest.raises(NativeArmUnsupported, match=r"differ from the MultibodyPlant's by inf"):
        native.check_plant()


def test_a_plant_with_constraints_is_refused():
    from pydrake.multibody.plant import MultibodyPlant
    from pydrake.multibody.tree import RevoluteJoint, SpatialInertia

    plant = MultibodyPlant(0.0)
    inertia = SpatialInertia.SolidSphereWithMass(1.0, 0.1)
    a, b = plant.AddRigidBody("a", inertia), plant.AddRigidBody("b", inertia)
    ja = plant.AddJoint(RevoluteJoint("ja", plant.world_frame(), a.body_frame(), [0, 0, 1]))
    jb = plant.AddJoint(RevoluteJoint("jb", a.body_frame(), b.body_frame(), [0, 0, 1]))
    plant.AddCouplerConstraint(ja, jb, 1.0)   # what a URDF <mimic> makes
    plant.Finalize()
    with pytest.raises(NativeArmUnsupported, match=r"^the native engine models trees of joints "
                       r"without constraints; this plant has 1 \(e\.g\. a URDF <mimic>\)"):
        plant_parameters(plant)


def test_the_translation_cache_is_safe_across_threads():
    import threading

    from pydrake.symbolic import Variable

    from decoupled.compiled import c_code

    t, x = Variable("t"), [Variable(f"s_x{i}") for i in range(2)]
    failures = []

    def structure(n):   # 200 structures: the cache (64) evicts while others look up
        e = x[0]
        for _ in range(n % 50 + 1):
            e = e * x[1] + 1.5
        return [e, x[1]] if n < 100 else [x[1], e]

    def work(k):
        for i in range(400):
            try:
                c_code.equations_source(t, x, structure((k * 1000 + i) % 200), [x[0]])
            except Exception as e:  # any failure is the finding
                failures.append(e)

    interval = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)   # threads switch often: races show
    try:
        threads = [threading.Thread(target=work, args=(k,)) for k in range(8)]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()
    finally:
        sys.setswitchinterval(interval)
    assert not failures, failures[:3]


def _door_catch(plant, instance):
    # A force only within 0.05 rad of q1 = 0: random check states would miss it.
    from pydrake.multibody.tree import DoorHinge, DoorHingeConfig

    config = DoorHingeConfig()
    config.spring_constant = config.dynamic_friction_torque = 0.0
    config.static_friction_torque = config.viscous_friction = 0.0
    config.catch_width, config.catch_torque = 0.05, 2.0
    plant.AddForceElement(DoorHinge(plant.GetJointByName("joint_1", instance), config))


def _gravity_off(plant, instance):
    plant.set_gravity_enabled(instance, False)


@pytest.mark.parametrize("hook, message", [
    (_door_catch, r"the native engine models gravity, joint damping and the actuators; this "
                  r"plant also has DoorHinge"),
    (_gravity_off, r"the native engine applies gravity to every body; it is disabled for "
                   r"'2r_decoupled'")], ids=["force element", "gravity disabled"])
def test_plant_features_the_engine_lacks_are_refused_by_name(hook, message):
    from decoupled.models.loading import load_model

    def loop():
        return loop_of(load_model("2r_decoupled", before_finalize=hook), allow_coupled=True)

    with pytest.raises(NativeArmUnsupported, match="^" + message):
        NativeArmLoop(loop())
    result = simulate_arm(loop=loop())
    assert result.parameters["engine"] == "compiled"
    assert re.match(message, result.parameters["engine_note"])


def test_sweep_rows_say_which_engine_simulated_them():
    from decoupled.sweep import arm as arm_sweep

    row = {"run": 0, "controller": "lqr", "point": 0, "sample": 0, "payload_mass": 1.0}
    (record,) = arm_sweep.run_rows([row], robot="2r")
    assert record["status"] == "ok"
    assert (record["engine"], record["simulation_engine"]) == ("arm", "native")


def test_computed_torque_with_joint_damping_runs_natively(tmp_path):
    # Drake's InverseDynamicsController adds its model's damping D v (review finding).
    urdf = _urdf_with(tmp_path, joint_extra='<dynamics damping="0.05"/>',
                      source=URDF.with_name("2r_coupled.urdf"))
    native = simulate_arm(loop=_computed_torque_loop(urdf, "2r"))
    diagram = simulate_arm(loop=_computed_torque_loop(urdf, "2r"), engine="diagram")
    assert native.parameters["engine"] == "native" and "engine_note" not in native.parameters
    assert native.steps == diagram.steps
    for a, b in zip(diagram.joints, native.joints, strict=True):
        assert b.joule == pytest.approx(a.joule, rel=1e-9)


def _computed_torque_loop(model, gains):
    from decoupled.decoupling import check_decoupling
    from decoupled.models.loading import load_model
    from decoupled.validation.computed_torque import ComputedTorqueLoop, default_gains
    from decoupled.validation.reference import arm_reference

    loaded = load_model(model)
    reference = arm_reference(loaded.actuator_map, loaded.joint_limits, duration=1.0)
    inertias = check_decoupling(loaded.plant, loaded.actuator_map).actuator_inertias
    kp, kd = default_gains(arm(gains), inertias)
    return ComputedTorqueLoop(loaded, load_model(model), reference, kp=kp, kd=kd,
                              torque_scales=reference.torque_scales(inertias))


@pytest.mark.parametrize("model, gains", [("2r_coupled", "2r"), ("kr16_original", "3r")])
def test_computed_torque_runs_natively_with_the_diagrams_numbers(model, gains):
    native = simulate_arm(loop=_computed_torque_loop(model, gains))
    diagram = simulate_arm(loop=_computed_torque_loop(model, gains), engine="diagram")
    assert native.parameters["engine"] == "native"
    assert native.steps == diagram.steps
    for a, b in zip(diagram.joints, native.joints, strict=True):
        assert b.joule == pytest.approx(a.joule, rel=1e-9)
        assert b.max_torque == pytest.approx(a.max_torque, rel=1e-9)
        assert b.ise == pytest.approx(a.ise, rel=1e-6, abs=1e-18)   # ~1e-14 rad²·s


def test_a_wrong_computed_torque_law_fails_the_check(monkeypatch):
    import decoupled.compiled.native_arm as native_arm

    real = native_arm._commanded_accelerations

    def without_damping(loop, controller, flat, plant_state):
        n = len(plant_state) // 2
        accelerations = real(loop, controller, flat, plant_state)
        return [a - loop.kd[i] * (-plant_state[n + i]) for i, a in enumerate(accelerations)]

    monkeypatch.setattr(native_arm, "_commanded_accelerations", without_damping)
    with pytest.raises(NativeArmUnsupported, match=r"^the native engine's computed-torque "
                       r"controller on '2r_coupled' commands an actuation that differs from "
                       r"the Diagram's by \S+ \(relative\) at a check state"):
        NativeArmLoop(_computed_torque_loop("2r_coupled", "2r"))


def test_without_a_compiler_computed_torque_runs_on_its_diagram(monkeypatch):
    monkeypatch.setenv("CC", "/nonexistent/cc")
    result = simulate_arm(loop=_computed_torque_loop("2r_coupled", "2r"))
    assert result.parameters["engine"] == "diagram"
    assert result.parameters["engine_note"] == ("no C compiler for the native engine (install "
                                                "gcc or set CC)")
