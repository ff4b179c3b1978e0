"""export: print-ready files (STL, 3MF, STEP) and predicted-response reports.

Nothing is exported from here yet: the writers and the HTML report are the next
pieces of work (see the README's roadmap). The package exists so the distribution's
layout is the one the design describes.
"""

__all__: list[str] = []
