"""The exception hierarchy of the swarm runtime.

Every error raised on purpose by the library derives from :class:`SwarmError`, so a
command-line shell can catch it, print its message and exit without a traceback.
Messages say what was expected, what was found, and where (file and field).
"""

from __future__ import annotations

__all__ = [
    "ConfigError",
    "GraphError",
    "MessageError",
    "ScenarioError",
    "SwarmError",
]


class SwarmError(Exception):
    """Base class of every error the swarm runtime raises on purpose."""


class ConfigError(SwarmError, ValueError):
    """A configuration value (command line, Zenoh config, controller gains) is invalid."""


class ScenarioError(ConfigError):
    """A scenario file is invalid.

    Parameters
    ----------
    where : str
        The file and the dotted field path, e.g. ``paper_sim.yaml.links[2].parent``.
    problem : str
        What is wrong, with what was expected and what was found.
    """

    def __init__(self, where: str, problem: str) -> None:
        self.where = where
        self.problem = problem
        super().__init__(f"{where}: {problem}")

    def __reduce__(self) -> tuple[type[ScenarioError], tuple[str, str]]:
        """Pickle with both arguments, so an error raised in a worker process (e.g. a
        benchmark's ProcessPoolExecutor) reaches the parent as itself."""
        return (type(self), (self.where, self.problem))


class GraphError(ConfigError):
    """The formation graph is not a rooted spanning tree, or a gain violates its bound."""


class MessageError(SwarmError, ValueError):
    """A wire message failed validation; receivers count it and drop it."""
