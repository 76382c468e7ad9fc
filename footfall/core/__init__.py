"""The pure core: geometry, energy, IK, Bezier swing, footstep search and gait generation.

Nothing here opens a socket, reads a file or imports zmq/msgpack (``tests/core/test_layering.py``
asserts it).  Arrays are float64 numpy, metres, seconds, radians, J/kg; shapes in docstrings.
"""
