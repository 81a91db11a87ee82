"""Manipulator models: the paper's arms as URDFs, and loading any URDF into a
continuous ``MultibodyPlant`` with its actuator map and joint limits.

Importing this package does not import pydrake; :func:`load_model` does.
"""

from decoupled.models.actuator_map import ActuatorMap
from decoupled.models.bundled import BUNDLED_MODELS
from decoupled.models.loading import JointLimits, LoadedModel, load_model

__all__ = ["BUNDLED_MODELS", "ActuatorMap", "JointLimits", "LoadedModel", "load_model"]
