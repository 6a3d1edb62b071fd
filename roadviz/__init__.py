"""roadviz: road damage from the dynamic wheel forces of heavy vehicles.

Implements, and extends, D. Cebon, *Road damaging effects of dynamic axle loads*.
The core (``import roadviz``) needs numpy, scipy, polars and taichi only; the visual
edges (Rerun, viser) live in :mod:`roadviz.viz` and are never imported from here.
"""

from roadviz.errors import InputError

__all__ = ["InputError", "__version__"]
__version__ = "0.1.0"
