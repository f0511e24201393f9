"""The one exception hierarchy of tplfd.

Every error names the offending value and, where there is one, the remedy. Errors about bad input
are also ``ValueError`` so that callers who only know the standard library can catch them.
"""


class TplfdError(Exception):
    """Base of every error tplfd raises on purpose."""


class InputError(TplfdError, ValueError):
    """Bad input data: wrong shape, NaN, unequal lengths, unreadable file, malformed message."""


class UnknownModelError(InputError):
    """A request that names a model by its digest to a service that does not hold it (it restarted,
    or dropped it): the model is to be sent again in full."""


class FrameNotFoundError(TplfdError):
    """A relevant frame of a model could not be localised in a new scene."""


class UnreachableError(TplfdError):
    """A path point the robot cannot reach (out of reach, joint limit, singular)."""


class TrajectoryError(TplfdError):
    """A trajectory that breaks the robot's limits or cannot be time-parametrised."""


class ModelCheckError(TplfdError):
    """A taught model that does not reproduce its own (held-out) demonstrations at the parts."""


class BusError(TplfdError):
    """A failure of the message bus: no router, a query without answer, a closed session."""
