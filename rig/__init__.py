"""rig: the 3-axis test rig (G-code motion, sensor stream, virtual rig, scans).

Nothing is exported from here yet: the driver, the virtual rig and the processing
are later pieces of work (see the README's roadmap). The package exists so the
distribution's layout is the one the design describes.
"""

__all__: list[str] = []
