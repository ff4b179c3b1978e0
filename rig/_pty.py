"""A pseudo-terminal for a simulated device, and how the device sees its port opened."""

from __future__ import annotations

import os
import termios
import tty

__all__ = ["Pty"]


class Pty:
    """The device side (``master``) of a new pseudo-terminal; clients open ``port``.

    A real board resets when its port is opened; here an open shows up as the client
    configuring the terminal (pyserial sets the speed, a terminal program its mode),
    so :meth:`opened` reports a change of the terminal's settings.
    """

    def __init__(self) -> None:
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)  # at once, or early bytes are echoed and a banner lost
        self.port = os.ttyname(self.slave)
        self._attrs = termios.tcgetattr(self.slave)
        self.closed = False

    def opened(self) -> bool:
        """True once per open (a change of settings).

        Raises OSError when the terminal is gone. Once one is seen the line speed is set to
        an odd mark (50 baud, which no client asks for), so that the next client's open
        changes it again: a port opened a second time is seen too, as a board's DTR reset
        would be.
        """
        try:
            attrs = termios.tcgetattr(self.slave)
        except termios.error as err:
            raise OSError(str(err)) from err
        if attrs == self._attrs:
            return False
        marked = list(attrs)
        marked[4] = marked[5] = termios.B50
        try:
            termios.tcsetattr(self.slave, termios.TCSANOW, marked)
            self._attrs = termios.tcgetattr(self.slave)
        except termios.error:
            self._attrs = attrs
        return True

    def close(self) -> None:
        """Close both ends, once (a second close could hit a reused descriptor)."""
        if self.closed:
            return
        self.closed = True
        for fd in (self.master, self.slave):
            try:
                os.close(fd)
            except OSError:
                pass
