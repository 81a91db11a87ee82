"""What every closed loop around a whole arm shares.

Both the per-actuator loop (:class:`~decoupled.validation.arm_loop.ArmLoop`)
and the computed-torque baseline
(:class:`~decoupled.validation.computed_torque.ComputedTorqueLoop`) are a
``MultibodyPlant`` wired by :func:`~decoupled.validation.wiring.wire_arm` to
a reference, friction and metrics; :class:`ArmDiagram` holds that wiring and
answers the questions asked of either after a run.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder

from decoupled.errors import InputError
from decoupled.models.loading import LoadedModel, load_model
from decoupled.validation.reference import ArmReference
from decoupled.validation.wiring import initial_plant_state


def as_model(model) -> LoadedModel:
    """``model`` itself, or the model loaded from a bundled name or a path."""
    return model if isinstance(model, LoadedModel) else load_model(model)


def check_matching_actuators(model: LoadedModel, original: LoadedModel) -> None:
    """InputError unless ``original`` has as many actuators as ``model``: the
    two arms run the same reference and controllers actuator by actuator."""
    n, m = len(model.actuator_map.names), len(original.actuator_map.names)
    if n != m:
        raise InputError(f"--original {original.name} has {m} actuator{'s' * (m != 1)}, "
                         f"the model {model.name} {n}: they must match (both arms run "
                         "the same motion and controllers, actuator by actuator)")


class ArmDiagram(Diagram):
    """A closed loop around a whole arm; subclasses build it, then call :meth:`_finish`."""

    def _finish(self, builder: DiagramBuilder, model: LoadedModel, reference: ArmReference,
                wiring) -> None:
        """``builder.BuildInto(self)`` (with a clear error if the plant is already
        part of another diagram) and keeps what the accessors need."""
        try:
            builder.BuildInto(self)
        except RuntimeError as e:
            if "already been built into" in str(e):
                raise InputError(f"the plant of model '{model.name}' is already part of "
                                 "another closed loop; load the model again for each loop"
                                 ) from None
            raise
        self._model = model
        self._reference = reference
        self._wiring = wiring
        self._friction = wiring.friction.parameters if wiring.friction is not None else None
        self._initial_state = initial_plant_state(wiring, reference)

    @property
    def model(self) -> LoadedModel:
        return self._model

    @property
    def plant(self):
        return self._model.plant

    @property
    def reference(self) -> ArmReference:
        return self._reference

    @property
    def C(self) -> np.ndarray:
        """φ = C q and φ̇ = C v."""
        return self._wiring.C

    @property
    def B(self) -> np.ndarray:
        """Plant actuation u = B τφ."""
        return self._wiring.B

    @property
    def friction(self):
        """Each actuator's StribeckParameters, or None."""
        return self._friction

    def _common_description(self) -> dict:
        return {"enforce_effort_limits": self._wiring.enforce_effort_limits,
                "friction": None if self._friction is None else
                [dataclasses.asdict(f) for f in self._friction]}

    def max_torque(self, root_context) -> np.ndarray:
        """max |τφ| (N·m) per actuator over the steps simulated so far, from
        the context of this loop or of any diagram that contains it."""
        metrics = self._wiring.metrics
        return metrics.max_torque(metrics.GetMyContextFromRoot(root_context))

    def torque_samples(self, root_context) -> tuple[np.ndarray, np.ndarray]:
        """(times (s, N), τφ (N·m, n × N)) at every step simulated so far, as
        the metrics recorded them, from the context of this loop or of any
        diagram that contains it."""
        metrics = self._wiring.metrics
        return metrics.torque_samples(metrics.GetMyContextFromRoot(root_context))

    def set_initial_state(self, root_context) -> None:
        """Puts the plant at rest at q0 = T⁻¹ φ0, in the context of this loop
        or of any diagram that contains it."""
        plant_context = self.plant.GetMyMutableContextFromRoot(root_context)
        self.plant.SetPositionsAndVelocities(plant_context, self._initial_state)
