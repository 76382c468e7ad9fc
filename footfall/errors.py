"""The one small exception hierarchy of footfall.

Every error a user can cause (a bad file, a bad message, a bad argument) is a ``FootfallError``
with a one-line message that names the file and line, or the topic and field.  The CLI turns
them into ``footfall: error: ...`` and exit code 2; nodes log, count and drop them.
"""


class FootfallError(Exception):
    """Base of every error footfall raises on purpose."""


class ConfigError(FootfallError):
    """A config, terrain, humanoid or launch file is missing or wrong (names file and line)."""


class MessageError(FootfallError):
    """A message on the bus failed to decode or validate (names topic and field)."""


class InfeasibleError(FootfallError):
    """No legal plan or motion exists for the request (carries the reason)."""


class LaunchError(FootfallError):
    """A launch failed: a node did not become ready, a required node died."""
