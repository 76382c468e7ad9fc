"""footfall: real-time humanoid footstep planning and lower-body walking on uneven terrain.

Layers, imports one way: ``nodes`` -> (``core``, ``msg``, ``bus``).  ``footfall.core`` is pure
geometry and search on numpy: no sockets, no msgpack, no files.
"""

from footfall import numba_cache as _numba_cache

__version__ = "0.1.0"

# before anything imports numba: its cache keyed by the kernels' sources (numba_cache.py)
_numba_cache.configure()
