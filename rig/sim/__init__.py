"""The virtual rig: boards simulated behind real pseudo-terminals.

* :class:`VirtualController` (``controller.py``): the port, the clock, faults; each
  dialect's board by name (:data:`BOARDS`, :func:`register_board`);
* :class:`SimClock` (``clock.py``): simulated time that waits for the host;
* :class:`GrblBoard` (``grbl.py``): GRBL 1.1 as a sender meets it;
* :class:`MarlinBoard` (``marlin.py``): a printer's Marlin, as far as a rig needs;
* :class:`VirtualSensor` and :class:`SensorModel` (``sensor.py``): the sensor
  sketch's stream with the strips' physics.
"""

from .clock import SimClock
from .controller import BOARDS, Faults, VirtualController, register_board
from .grbl import GrblBoard
from .marlin import MarlinBoard
from .sensor import SensorModel, VirtualSensor

__all__ = [
    "BOARDS",
    "Faults",
    "GrblBoard",
    "MarlinBoard",
    "SensorModel",
    "SimClock",
    "VirtualController",
    "VirtualSensor",
    "register_board",
]
