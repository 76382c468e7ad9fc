"""footfall's nodes: thin shells over ``footfall.core`` on the bus, importable as ``footfall.nodes``.

Each module defines one node class; ``footfall run NODE`` and launch files' ``node: NAME`` find
them by module name.
"""
