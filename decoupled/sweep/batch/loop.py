"""N one-joint closed loops as one Drake system, in normalised time.

    reference ──θd, θ̇d, θ̈d──▶ controller law ──u──▶ plant I θ̈ = u − τf(θ̇)
        │                            ▲                        │
        │                            └──────── θ, θ̇ ──────────┤
        └─────────▶ e = θ − θd ──▶ ∫e², ∫u², max |u| ◀── u ───┘

The loop of :class:`decoupled.loop.JointLoop` — the bang-bang reference
(:class:`~decoupled.sweep.batch.reference.BangBangBatch`), a controller's
batched law (``ControllerSpec.batched``), the plant with Stribeck friction
(:class:`~decoupled.sweep.batch.plant.BatchedStribeck`) and the metrics —
for N runs, every vector holding one entry per run, in one ``LeafSystem``:
a ``Diagram`` of one system per block computes the same numbers but its
continuous state costs about 40 ns per entry and derivative evaluation, 2–3×
the whole step of this leaf at N = 500 (measured).

**Time.** The system's time is τ = t / tf,i for every run i: all runs switch
at τ = 1/2 and end at τ = 1 whatever their tf, so a fixed step in τ lands on
every run's switches. Each state's derivative is tf,i × its rate in seconds.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem

from decoupled.controllers.batched import BatchedLaw, as_batch
from decoupled.errors import InputError
from decoupled.stepping import divergence_limits
from decoupled.sweep.batch import metrics as peak_sampler
from decoupled.sweep.batch.plant import BatchedStribeck
from decoupled.sweep.batch.reference import SWITCH_TIMES, BangBangBatch


class BatchedJointLoop(LeafSystem):
    """N joint loops: reference, controller law, plant (with friction), metrics.

    Output ports (N entries each, physical units):
        state: [θ (rad); θ̇ (rad/s)]; state only.
        desired_state: [θd (rad); θ̇d (rad/s)].
        control: u (N·m).
        tracking_error: e = θ − θd (rad).
    Continuous state: [θ; θ̇; z (the law's states, k × N); ∫e²dt; ∫u²dt],
    derivatives with respect to τ. The joints start at rest at θ0.
    Discrete state: the reference's segment (0 accelerating, 1 decelerating,
    2 at rest) and the peak-torque sampler. At each switching instant a
    timed unrestricted update samples u with the segment that ends there
    (the one-sided value before the switch) and moves to the next segment;
    the per-step discrete update then samples every step boundary with the
    segment in force, so that a step ending at τ = 1/2 integrates the
    acceleration phase and the next the deceleration: one-sided values,
    exactly. After a simulation to τ = 1, :meth:`metrics` gives ISE, Joule
    and max |u| per run.

    Args:
        law: the controller's batched law for the N runs.
        plant_inertias: I (kg·m²) per run, > 0.
        theta_0, theta_f: rad per run; t_f: s per run.
        friction: a BatchedStribeck, or None for frictionless joints.
    """

    def __init__(self, law: BatchedLaw, *, plant_inertias, theta_0, theta_f, t_f,
                 friction: BatchedStribeck | None = None):
        super().__init__()
        reference = BangBangBatch(theta_0, theta_f, t_f)
        n = reference.size
        if law.size != n:
            raise InputError(f"the controller law has {law.size} runs, the loop {n}")
        inertias = as_batch(plant_inertias, n, "plant inertias")
        if not (np.all(np.isfinite(inertias)) and np.all(inertias > 0)):
            raise InputError("plant inertias must be positive and finite")
        self._n, self._k = n, law.num_states
        self._law, self._reference, self._friction = law, reference, friction
        self._scales = reference.t_f
        self._scaled_inverse = reference.t_f / inertias
        initial = np.concatenate([reference.theta_0, np.zeros(n),
                                  np.asarray(law.initial_state, dtype=float).reshape(-1),
                                  np.zeros(2 * n)])
        self.DeclareContinuousState(BasicVector(initial), n, n, (self._k + 2) * n)
        sampler = peak_sampler.initial_samples(n)
        self._sampler = slice(1, 1 + sampler.size)
        self._excursion = slice(1 + sampler.size, 1 + sampler.size + n)
        # simulate()'s divergence limits (checked between its chunks; here at every step).
        self._position_bound, self._speed_bound = divergence_limits(
            reference.theta_f - reference.theta_0, reference.t_f)
        self._discrete = self.DeclareDiscreteState(BasicVector(
            np.concatenate([[0.0], sampler, np.zeros(n)])))
        self.DeclarePerStepDiscreteUpdateEvent(self._sample_step)
        self.DeclarePeriodicUnrestrictedUpdateEvent(SWITCH_TIMES[0], SWITCH_TIMES[0],
                                                    self._switch)
        self.state_port = self.DeclareVectorOutputPort(
            "state", 2 * n, self._calc_state, prerequisites_of_calc={self.xc_ticket()})
        self.desired_state_port = self.DeclareVectorOutputPort(
            "desired_state", 2 * n, self._calc_desired_state,
            prerequisites_of_calc={self.time_ticket(), self.xd_ticket()})
        self.control_port = self.DeclareVectorOutputPort(
            "control", n, self._calc_control,
            prerequisites_of_calc={self.time_ticket(), self.xc_ticket(), self.xd_ticket()})
        self.tracking_error_port = self.DeclareVectorOutputPort(
            "tracking_error", n, self._calc_tracking_error,
            prerequisites_of_calc={self.time_ticket(), self.xc_ticket(), self.xd_ticket()})

    @property
    def size(self) -> int:
        return self._n

    # -- the loop's signals --------------------------------------------------------

    def segment(self, context) -> int:
        return int(context.get_discrete_state(self._discrete).GetAtIndex(0))

    def _signals(self, tau: float, x: np.ndarray, segment: int):
        """(e, ė, θ̈d, z, u) at normalised time ``tau`` and state ``x``."""
        n, k = self._n, self._k
        theta_d, speed_d = self._reference.desired(tau, segment)
        acceleration = self._reference.acceleration(segment)
        e, e_dot = x[:n] - theta_d, x[n:2 * n] - speed_d
        z = x[2 * n:(2 + k) * n].reshape(k, n)
        return e, e_dot, acceleration, z, self._law.control(e, e_dot, acceleration, z)

    def _state(self, context) -> np.ndarray:
        return context.get_continuous_state_vector().value()

    def DoCalcTimeDerivatives(self, context, derivatives):
        n, k = self._n, self._k
        x = self._state(context)
        e, e_dot, acceleration, z, u = self._signals(context.get_time(), x,
                                                     self.segment(context))
        speed = x[n:2 * n]
        net = u if self._friction is None else u - self._friction.torque(speed)
        out = derivatives.get_mutable_vector().get_mutable_value()
        scales = self._scales
        out[:n] = scales * speed
        out[n:2 * n] = self._scaled_inverse * net
        if k:
            out[2 * n:(2 + k) * n] = (self._law.rates(e, e_dot, acceleration, z)
                                      * scales).reshape(-1)
        out[(2 + k) * n:(3 + k) * n] = scales * (e * e)
        out[(3 + k) * n:] = scales * (u * u)

    def _calc_state(self, context, output):
        output.set_value(self._state(context)[:2 * self._n])

    def _calc_desired_state(self, context, output):
        theta_d, speed_d = self._reference.desired(context.get_time(), self.segment(context))
        output.set_value(np.concatenate([theta_d, speed_d]))

    def _calc_control(self, context, output):
        output.set_value(self._signals(context.get_time(), self._state(context),
                                       self.segment(context))[4])

    def _calc_tracking_error(self, context, output):
        output.set_value(self._signals(context.get_time(), self._state(context),
                                       self.segment(context))[0])

    # -- events: segments and the peak-torque samples --------------------------------

    def _sample(self, context, values: np.ndarray, segment: int):
        tau = context.get_time()
        e, e_dot, _, _, u = self._signals(tau, self._state(context), segment)
        peak_sampler.fold(values[self._sampler], tau, segment, np.abs(u))
        excursion = values[self._excursion]
        np.maximum(excursion, np.abs(e) / self._position_bound, out=excursion)
        np.maximum(excursion, np.abs(e_dot) / self._speed_bound, out=excursion)

    def _sample_step(self, context, discrete_state):
        values = discrete_state.get_mutable_vector(self._discrete).get_mutable_value()
        values[:] = context.get_discrete_state(self._discrete).value()
        self._sample(context, values, int(values[0]))
        return EventStatus.Succeeded()

    def _switch(self, context, state):
        values = state.get_mutable_discrete_state(self._discrete).get_mutable_value()
        segment = int(values[0])
        self._sample(context, values, segment)  # the one-sided value before the switch
        values[0] = min(segment + 1, 2)
        return EventStatus.Succeeded()

    def metrics(self, context) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(ISE (rad²·s), Joule (N²·m²·s), max |u| (N·m)) per run over the
        motion simulated in ``context``, the present value (the end of the
        last step, before a switch there) folded into the peak."""
        n, k = self._n, self._k
        x = self._state(context)
        values = context.get_discrete_state(self._discrete).value().copy()
        self._sample(context, values, int(values[0]))
        return (x[(2 + k) * n:(3 + k) * n].copy(), x[(3 + k) * n:].copy(),
                peak_sampler.peak(values[self._sampler], n))

    def excursion(self, context) -> np.ndarray:
        """Per run, the largest position or speed error so far as a fraction of
        its divergence bound (:class:`decoupled.stepping.DivergenceBound`):
        above 1, the run diverged."""
        return context.get_discrete_state(self._discrete).value()[self._excursion].copy()

    def final_error(self, context) -> np.ndarray:
        """θ − θd per run (rad) in ``context``."""
        return self.tracking_error_port.Eval(context).copy()
