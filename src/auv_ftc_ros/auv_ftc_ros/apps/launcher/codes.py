"""What ``auv-ftc sil`` exits with, and the error that carries it."""

from __future__ import annotations

EXIT_OK, EXIT_CONFIG, EXIT_NODE_DIED, EXIT_NO_GRAPH, EXIT_INTERNAL = 0, 2, 3, 4, 5
EXIT_BAD_RECORD = 6  # it ran to the end, but the record is not what the controller did
EXIT_INTERRUPTED = 130


class LaunchError(RuntimeError):
    """The graph could not be brought up or run; the message says why."""

    def __init__(self, message: str, code: int) -> None:
        super().__init__(message)
        self.code = code
