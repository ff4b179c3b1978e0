"""The virtual rig: boards simulated behind real pseudo-terminals.

* :class:`VirtualController` (``controller.py``): the port, the clock, faults;
* :class:`SimClock` (``clock.py``): simulated time that waits for the host;
* :class:`GrblBoard` (``grbl.py``): GRBL 1.1 as a sender meets it;
* :class:`MarlinBoard` (``marlin.py``): a printer's Marlin, as far as a rig needs;
* :class:`VirtualSensor` and :class:`SensorModel` (``sensor.py``): the sensor
  sketch's stream with the strips' physics.
"""

from .clock import SimClock
from .controller import Faults, VirtualController
from .grbl import GrblBoard
from .marlin import MarlinBoard
from .sensor import SensorModel, VirtualSensor

__all__ = [
    "Faults",
    "GrblBoard",
    "MarlinBoard",
    "SensorModel",
    "SimClock",
    "VirtualController",
    "VirtualSensor",
]
