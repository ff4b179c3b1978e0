"""The ``fingerdesign`` command's first step: a Ctrl-C while it loads is one line too.

The console script imports this module, which loads nothing of the project's, and only
then the command line (:mod:`fingerdesign.cli`: its packages take a few tenths of a
second to import). A Ctrl-C in that time, or before the command's own handling begins,
ends the program as the command does for a Ctrl-C: one line on stderr, status 130 (an
interrupted import would otherwise print its traceback).

Python runs a signal's handler in whatever code runs next, and a KeyboardInterrupt
raised inside a weak reference's callback or a finaliser (the import system has both) is
not raised at all: Python prints "Exception ignored" and goes on, and the command ran to
its end; one inside an extension module's own import comes out as an ImportError (numpy's,
seen under load). So while the command line loads, a Ctrl-C is also noted: an interrupt
that Python ignored ends the program once the import is done, and an import that failed
after one is that Ctrl-C.
"""

import signal
import sys

_noted = []  #: a Ctrl-C came while the command line loaded


def _interrupted(signum, frame):
    _noted.append(signum)
    raise KeyboardInterrupt


def _unraisable(hook):
    def unraisable(info) -> None:
        if issubclass(info.exc_type, KeyboardInterrupt):
            _noted.append(signal.SIGINT)  # Python ignored it: noted, said once below
        else:
            hook(info)

    return unraisable


def run() -> None:
    """Import the command line and run it (:func:`fingerdesign.cli.run`)."""
    try:
        command = _load()
        command()
    except KeyboardInterrupt:
        print("fingerdesign: stopped (Ctrl-C)", file=sys.stderr)
        sys.exit(130)


def _load():
    # (a shell that started the command in the background ignores SIGINT: left so)
    watch = signal.getsignal(signal.SIGINT) is signal.default_int_handler
    hook = sys.unraisablehook
    if watch:
        signal.signal(signal.SIGINT, _interrupted)
        sys.unraisablehook = _unraisable(hook)
    try:
        from fingerdesign.cli import run as command
    except Exception:
        if _noted:  # the Ctrl-C, turned into another error by the module it stopped
            raise KeyboardInterrupt from None
        raise
    finally:
        if watch:
            signal.signal(signal.SIGINT, signal.default_int_handler)
            sys.unraisablehook = hook
    if _noted:
        raise KeyboardInterrupt
    return command
