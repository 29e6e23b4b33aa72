"""babble from Python: talk to babbled (``Client``) and be its robot
(``RobotSide``), over babbled's own iceoryx2 services.

Manual: docs/python.md in the babble repository.
"""

from . import messages, services
from .client import Branch, Client, Curve, GoalInfo, Kinematics, Loop, Status, Verdict
from .errors import BabbleError, Busy, NoDaemon, Rejected, Timeout, Unavailable
from .robot import Command, RobotSide

__version__ = "0.1.0"

__all__ = [
    "Client",
    "RobotSide",
    "Command",
    "Status",
    "Loop",
    "Kinematics",
    "Verdict",
    "GoalInfo",
    "Branch",
    "Curve",
    "BabbleError",
    "Rejected",
    "Unavailable",
    "Busy",
    "NoDaemon",
    "Timeout",
    "messages",
    "services",
]
