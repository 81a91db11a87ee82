"""decoupled.systems.tracking_error: the error blocks of the linear controllers."""

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder

from decoupled.systems.tracking_error import POSITION_LAG, STATE_ERROR, export_tracking_error


def build(rows):
    builder = DiagramBuilder()
    error = export_tracking_error(builder, rows)
    builder.ExportOutput(error, "error")
    return builder.Build()


@pytest.mark.parametrize("x, xd", [([0.0, 0.0], [0.0, 0.0]), ([0.3, -1.0], [0.25, 2.0]),
                                   ([-1.0, 4.0], [1.0, 4.0])])
def test_state_error_and_position_lag(x, xd):
    for rows, expected in ((STATE_ERROR, [x[0] - xd[0], x[1] - xd[1]]),
                           (POSITION_LAG, [xd[0] - x[0]])):
        d = build(rows)
        assert d.GetInputPort("estimated_state").size() == 2
        assert d.GetInputPort("desired_state").size() == 2
        context = d.CreateDefaultContext()
        d.GetInputPort("estimated_state").FixValue(context, x)
        d.GetInputPort("desired_state").FixValue(context, xd)
        out = d.GetOutputPort("error")
        assert out.size() == len(expected)
        np.testing.assert_allclose(out.Eval(context), expected, rtol=0, atol=1e-15)
        assert d.HasDirectFeedthrough(0, 0) and d.HasDirectFeedthrough(1, 0)


def test_rows():
    np.testing.assert_array_equal(STATE_ERROR, [[1, 0, -1, 0], [0, 1, 0, -1]])
    np.testing.assert_array_equal(POSITION_LAG, [[-1, 0, 1, 0]])
