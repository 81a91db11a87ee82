"""Manipulator models: the paper's arms as URDFs, and loading any URDF into a
continuous ``MultibodyPlant`` with its actuator map and joint limits.

Importing this package does not import pydrake; :func:`load_model` does.
"""

from decoupled.models.actuator_map import ActuatorMap
from decoupled.models.bundled import BUNDLED_MODELS


def load_model(name_or_path):
    """See :func:`decoupled.models.loading.load_model`."""
    from decoupled.models.loading import load_model as _load_model
    return _load_model(name_or_path)


__all__ = ["ActuatorMap", "BUNDLED_MODELS", "load_model"]
