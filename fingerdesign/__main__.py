"""``python -m fingerdesign``: the command line."""

from .cli import run

if __name__ == "__main__":  # not when a spawned worker imports this module
    run()
