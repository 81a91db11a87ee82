"""Errors that the command line reports as a one-line message.

Bad input (:class:`InputError`, :class:`ModelError`) exits with status 2; a
run that failed or diverged (:class:`SimulationError`) with status 1.

Library code raises these (never a bare ``RuntimeError`` from deep inside Drake)
so that a user sees what is wrong with their input, not a traceback.
"""


class DecoupledError(Exception):
    """Base class: bad input or a result that cannot be trusted."""


class InputError(DecoupledError, ValueError):
    """A parameter, file or model that the toolkit cannot accept."""


class ModelError(InputError):
    """A URDF or plant that is missing, malformed or not physically valid."""


class SimulationError(DecoupledError, RuntimeError):
    """A simulation that failed or diverged."""
