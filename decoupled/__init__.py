"""decoupled: design for control on Drake.

Redesign a manipulator's mass distribution (and actuator placement) so that its
dynamics become linear and decoupled, check that claim on a ``MultibodyPlant``,
and control each joint with simple controllers built as Drake systems.
"""

__version__ = "0.1.0"
