"""Tracking error blocks shared by the linear controllers.

A controller diagram exports ``estimated_state`` [θ, θ̇] and ``desired_state``
[θd, θ̇d]; these helpers stack them and apply a constant matrix, so that the
error is computed in C++ (``Multiplexer`` + ``MatrixGain``) on every
derivative evaluation.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import MatrixGain, Multiplexer

# Rows applied to [θ, θ̇, θd, θ̇d].
STATE_ERROR = np.array([[1.0, 0.0, -1.0, 0.0], [0.0, 1.0, 0.0, -1.0]])  # x − xd
POSITION_LAG = np.array([[-1.0, 0.0, 1.0, 0.0]])  # θd − θ


def export_tracking_error(builder: DiagramBuilder, rows: np.ndarray):
    """Adds ``rows · [estimated_state; desired_state]`` to ``builder``.

    Exports the input ports ``estimated_state`` and ``desired_state`` and
    returns the output port carrying the error.
    """
    stack = builder.AddNamedSystem("stack_states", Multiplexer([2, 2]))
    error = builder.AddNamedSystem("tracking_error", MatrixGain(rows))
    builder.ExportInput(stack.get_input_port(0), "estimated_state")
    builder.ExportInput(stack.get_input_port(1), "desired_state")
    builder.Connect(stack.get_output_port(), error.get_input_port())
    return error.get_output_port()
