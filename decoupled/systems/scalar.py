"""Symbolic forms of the nonsmooth pieces of the joint's laws.

The LeafSystems (friction, MRAC, twisting) are Drake ``TemplateSystem``\\ s
instantiated for ``float`` and ``symbolic.Expression`` (:data:`SCALARS`).
With floats they run their plain-``math`` hot path, unchanged; with
expressions they give the same law in closed form, so that
``System.ToSymbolic()`` works and a whole loop can be compiled into one C++
system (:mod:`decoupled.compiled`). Branches become ``if_then_else``, whose
evaluation takes only the branch selected (no ``pow`` of a negative base).
"""

from __future__ import annotations

import inspect
import math
import sys
import threading

from pydrake.common import cpp_template
from pydrake.symbolic import Expression, if_then_else
from pydrake.symbolic import max as symbolic_max
from pydrake.symbolic import pow as symbolic_pow

#: The scalar types of the project's LeafSystem templates.
SCALARS = (float, Expression)


_INSTANTIATING = threading.RLock()


def _module_of_frame(frame=2):
    return inspect.getmodule(sys._getframe(frame))


def default_instantiation(template):
    """``template[None]``, the float system, as pydrake makes it, less its cost.

    On adding an instantiation, pydrake's ``TemplateSystem`` makes two
    ``TemplateMethod``\\ s without a scope, and each looks the scope up with
    ``inspect.stack()``: it reads the source line of every frame of the call
    stack, 60 frames deep at import, 20 ms per template. This finds the same
    module (that of the frame two up) from the frame alone."""
    with _INSTANTIATING:   # one swap at a time, so that each restores pydrake's
        original = cpp_template._get_module_from_stack
        cpp_template._get_module_from_stack = _module_of_frame
        try:
            return template[None]
        finally:
            cpp_template._get_module_from_stack = original


def with_sign_of(x: Expression, magnitude) -> Expression:
    """``magnitude`` · sign(x), with sign(0) = 0."""
    return if_then_else(x > 0, magnitude, if_then_else(x < 0, -magnitude, Expression(0.0)))


def signed_power(x: Expression, p: float) -> Expression:
    """|x|^p sign(x), 0 at x = 0 for every p (including p = 0)."""
    return if_then_else(x > 0, symbolic_pow(x, p),
                        if_then_else(x < 0, -symbolic_pow(-x, p), Expression(0.0)))


def held(x: Expression) -> Expression:
    """x, kept as one node: ``max(x, -inf)``, which evaluates to x exactly (NaN too).

    Drake flattens sums and products into bags of terms and evaluates them in
    its own order, which can round differently from the left-to-right float
    code by an ulp. A held sum is evaluated as a unit, so a law written
    ``held(held(a + b) + c)`` rounds exactly as ``a + b + c`` on floats.
    """
    return symbolic_max(x, Expression(-math.inf))
