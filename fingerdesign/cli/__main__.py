"""``python -m fingerdesign.cli``: the command line (as ``python -m fingerdesign``)."""

from . import run

if __name__ == "__main__":  # not when a spawned worker imports this module
    run()
