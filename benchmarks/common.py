"""What the benchmark scripts share: the loops they run, the scipy reference, timing.

Each case is the keyword arguments of :func:`decoupled.simulation.simulate`;
:func:`reference_case` turns them into a case of the independent scipy
reference (``tests/reference.py``, DOP853 at rtol 1e-11 with exact switches
and stick–slip events), which the errors are measured against.
"""

from __future__ import annotations

import dataclasses
import math
import os
import pathlib
import platform
import statistics
import sys
import time

import numpy as np

_TESTS = pathlib.Path(__file__).resolve().parent.parent / "tests"
if str(_TESTS) not in sys.path:
    sys.path.insert(0, str(_TESTS))

import reference  # noqa: E402  (tests/reference.py)

from decoupled.controllers import LeadParameters, PidParameters, controller_name  # noqa: E402
from decoupled.controllers.pid import SPEC as PID_SPEC  # noqa: E402
from decoupled.controllers.pid import pid_gains  # noqa: E402
from decoupled.scenarios import arm  # noqa: E402
from decoupled.systems.bang_bang import BangBangProfile  # noqa: E402
from decoupled.systems.friction import StribeckParameters  # noqa: E402
from decoupled.systems.lqr import LqrWeights  # noqa: E402
from decoupled.systems.mrac import MracParameters  # noqa: E402
from decoupled.systems.twisting import TwistingParameters  # noqa: E402

METRICS = ("ise", "joule", "max_torque")
HERE = pathlib.Path(__file__).resolve().parent


def gains_of(params, design_inertia: float) -> tuple[str, dict]:
    """(controller name, the reference's gains) of ``params`` designed for
    ``design_inertia`` (kg·m²)."""
    name = controller_name(params)
    if name == "lead":
        g = dict(phase_lead_deg=params.phase_lead_deg, crossover=params.crossover,
                 rule=params.rule)
        if params.rule == "paper":
            g["gain"] = params.gain
        return name, g
    if name == "lqr":
        return name, dict(q1=params.q_position, q2=params.q_velocity, r=params.r)
    if name == "mrac":
        return name, dict(gamma=params.gamma, lam=params.lam)
    if name == "pid":  # the package's design rule; the loop itself is the reference's
        kp, ki, kd = pid_gains(params, design_inertia)
        return name, dict(kp=kp, ki=ki, kd=kd)
    return name, dict(mu=params.mu, nu=params.nu, epsilon=params.epsilon)


def friction_tuple(p):
    return None if p is None else (p.coulomb, p.static, p.viscous, p.stribeck_velocity,
                                   p.exponent)


def reference_case(kwargs: dict) -> reference.Case:
    """The scipy reference's Case for ``simulate(**kwargs)``."""
    design_inertia = kwargs.get("design_inertia") or kwargs["plant_inertia"]
    name, gains = gains_of(kwargs["controller"], design_inertia)
    profile = kwargs.get("profile") or BangBangProfile()
    return reference.Case(controller=name, gains=gains, plant_inertia=kwargs["plant_inertia"],
                          design_inertia=design_inertia,
                          theta_0=profile.theta_0, theta_f=profile.theta_f, t_f=profile.t_f,
                          friction=friction_tuple(kwargs.get("friction")))


def paper_rows() -> dict[str, dict]:
    """The issue's rows, on both arms: lead (Tables II/III), LQR and MRAC with
    inertia error (Table IV), LQR, MRAC and twisting with friction (Table V)."""
    rows = {}
    for name in ("2r", "3r"):
        a = arm(name)
        unc = dict(plant_inertia=a.uncertain_inertia, design_inertia=a.design_inertia)
        R = name.upper()
        rows[f"lead 70° {R}"] = dict(controller=a.lead, plant_inertia=a.design_inertia)
        rows[f"MRAC {R}, I = {a.uncertain_inertia:g}"] = dict(controller=a.mrac, **unc)
        rows[f"LQR {R}, I = {a.uncertain_inertia:g}, friction"] = dict(
            controller=a.lqr, friction=a.friction, **unc)
        rows[f"twisting {R}, I = {a.uncertain_inertia:g}, friction"] = dict(
            controller=a.twisting, friction=a.friction, **unc)
    return rows


def study_cases() -> dict[str, dict[str, dict]]:
    """Per controller, the loops the convergence study holds to the reference:
    the paper's rows (2R, 3R; with and without friction; for the lead
    compensator also Tables II/III's 6°, 10° and 20° designs), parameters other
    than the paper's (60° in 0.8 s, 1.3 kg·m² designed for 1.1, twice the
    paper's friction, other gains), and the 2R arm's second actuator
    (I = 0.2022 kg·m², the joint whose LQR max torque the issue measured;
    MRAC designed for 0.8 I there, as in Section 4, since with the true
    inertia its ISE is zero to rounding and has no relative error)."""
    other_profile = BangBangProfile(0.0, math.radians(60.0), 0.8)
    other_friction = StribeckParameters().scaled(2.0)
    other = {"lead": LeadParameters(45.0, 120.0, 5.0e3, "paper"),
             "lqr": LqrWeights(2.0e5, 5.0e3, 0.1),
             "mrac": MracParameters(gamma=5.0, lam=30.0),
             "twisting": TwistingParameters(mu=2000.0, nu=3500.0, epsilon=0.7),
             "pid": PidParameters(bandwidth=600.0)}
    joint2 = 0.2022
    cases = {}
    for controller in ("lead", "lqr", "mrac", "twisting", "pid"):
        c = {}
        for name in ("2r", "3r"):
            a = arm(name)
            p = (a.controller(controller) if controller != "pid" else
                 PID_SPEC.default_parameters(a.design_inertia, a.controller))
            if controller == "lead":
                c[f"{name} table"] = dict(controller=p, plant_inertia=a.design_inertia)
                c[f"{name} friction"] = dict(controller=p, plant_inertia=a.design_inertia,
                                             friction=a.friction)
                # Tables II/III's lightly damped designs (small phase lead) too.
                for phi in (6.0, 10.0, 20.0):
                    c[f"{name} table, {phi:g}°"] = dict(
                        controller=dataclasses.replace(p, phase_lead_deg=phi),
                        plant_inertia=a.design_inertia)
            else:
                unc = dict(controller=p, plant_inertia=a.uncertain_inertia,
                           design_inertia=a.design_inertia)
                if controller != "twisting":  # the paper runs twisting with friction only
                    c[f"{name} inertia error"] = unc
                c[f"{name} inertia error, friction"] = dict(unc, friction=a.friction)
        c["other"] = dict(controller=other[controller], plant_inertia=1.3, design_inertia=1.1,
                          profile=other_profile, friction=other_friction)
        at_joint2 = (PID_SPEC.default_parameters(joint2, arm("2r").controller)
                     if controller == "pid" else
                     _scaled(arm("2r").controller(controller), joint2 / 0.4))
        c["2r joint 2"] = dict(controller=at_joint2, plant_inertia=joint2)
        if controller == "mrac":  # designed for the true inertia its ISE is ~0: use Sec. 4's error
            c["2r joint 2"]["design_inertia"] = 0.8 * joint2
            # Near its design with friction, the ISE is 1000 times below the others' (the
            # friction is the only error left): a sweep's run that the 5e-4 defaults of
            # the first study missed by 5e-3 (benchmarks/accuracy_sweep.py).
            c["2r near design, friction"] = dict(
                controller=arm("2r").mrac, plant_inertia=0.4014,
                design_inertia=0.4, profile=BangBangProfile(0.0, math.pi / 2, 0.62),
                friction=StribeckParameters().scaled(1.2))
        if controller == "pid":
            # A slow motion with friction and inertia error: a sweep's run that the 5e-4
            # defaults of the first study missed by 1e-3 on max torque (accuracy_sweep.py).
            c["2r slow, friction"] = dict(
                controller=PID_SPEC.default_parameters(arm("2r").design_inertia,
                                                       arm("2r").controller),
                plant_inertia=0.6606, design_inertia=0.4,
                profile=BangBangProfile(0.0, math.pi / 2, 1.344),
                friction=StribeckParameters().scaled(1.184))
        cases[controller] = c
    return cases


def _scaled(p, ratio: float):
    """The paper's 2R design carried to another inertia as ``decoupled validate``
    does: lead K0, MRAC γ, twisting μ and ν times I / I_ref; LQR re-solved."""
    name = controller_name(p)
    if name == "lead":
        return dataclasses.replace(p, gain=p.gain * ratio)
    if name == "mrac":
        return dataclasses.replace(p, gamma=p.gamma * ratio)
    if name == "twisting":
        return dataclasses.replace(p, mu=p.mu * ratio, nu=p.nu * ratio)
    return p


def relative_errors(result, ref) -> dict:
    return {m: (getattr(result, m) - getattr(ref, m)) / abs(getattr(ref, m)) for m in METRICS}


def cpu_time(fn):
    """(CPU seconds of this process, result) of one call."""
    start = time.process_time()
    out = fn()
    return time.process_time() - start, out


BATCH_SECONDS = 0.05
"""A sample of :func:`interleaved_medians` is as many back-to-back calls of one
function as take this long (at least one), as ``timeit``'s autorange does."""


def interleaved_medians(functions: dict, repeats: int) -> dict:
    """{name: (median wall s, median CPU s per call, last result)}: a warm-up
    call of each and a second one that sizes its batch, then ``repeats`` rounds
    taking one sample of every function per round.

    A sample is a batch of back-to-back calls (:data:`BATCH_SECONDS`), timed
    as a whole: a single call of a few milliseconds right after another
    function's would mostly measure caches that function left cold (up to
    0.8 ms on a 0.5 ms run here), not the call. Interleaving the samples keeps
    the comparison fair when the machine's speed drifts."""
    calls = {}
    for name, fn in functions.items():
        fn()   # the warm-up: it may build what the function keeps (simulate's loop)
        start = time.perf_counter()
        fn()
        calls[name] = max(1, min(100, math.ceil(BATCH_SECONDS
                                                / max(time.perf_counter() - start, 1e-9))))
    wall = {k: [] for k in functions}
    cpu = {k: [] for k in functions}
    out = {}
    for _ in range(repeats):
        for name, fn in functions.items():
            w0, c0 = time.perf_counter(), time.process_time()
            for _ in range(calls[name]):
                out[name] = fn()
            cpu[name].append((time.process_time() - c0) / calls[name])
            wall[name].append((time.perf_counter() - w0) / calls[name])
    return {k: (statistics.median(wall[k]), statistics.median(cpu[k]), out[k])
            for k in functions}


def conditions() -> dict:
    """CPU, load and versions at the time of a run."""
    try:
        load = os.getloadavg()
    except OSError:
        load = None
    from importlib.metadata import version
    return {"python": sys.version.split()[0], "drake": version("drake"),
            "numpy": np.__version__, "scipy": version("scipy"),
            "matplotlib": version("matplotlib"),
            "machine": platform.machine(), "processor": _cpu_model(),
            "cpus": os.cpu_count(), "load_average_1_5_15_min": load,
            "date": time.strftime("%Y-%m-%d %H:%M")}


def _cpu_model() -> str:
    try:
        for line in pathlib.Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()
