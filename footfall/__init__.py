"""footfall: real-time humanoid footstep planning and lower-body walking on uneven terrain.

Layers, imports one way: ``nodes`` -> (``core``, ``msg``, ``bus``).  ``footfall.core`` is pure
geometry and search on numpy: no sockets, no msgpack, no files.
"""

__version__ = "0.1.0"
