"""One root for every error the project raises on purpose; each also inherits the matching builtin.
And the program's exit codes, in one place."""

from __future__ import annotations

import errno

EXIT_OK, EXIT_FAILED, EXIT_CONFIG, EXIT_SIGINT, EXIT_SIGTERM = 0, 1, 2, 130, 143


class AvantSatieError(Exception):
    """Root of the project's errors."""


class ConfigError(AvantSatieError, ValueError):
    """A config or score file is invalid; `problems` has one `FILE: location: what (expected …)` line each."""

    def __init__(self, problems: list[str]) -> None:
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))


class DeviceError(AvantSatieError, OSError):
    """A device (piano, camera, servo bus, screen) failed; `device` names it, `reason` says why."""

    def __init__(self, device: str, reason: str) -> None:
        self.device = device
        self.reason = reason
        super().__init__(f"{device}: {reason}")


class ProtocolError(AvantSatieError, ValueError):
    """A Dynamixel packet (or another wire format) is malformed."""


class DiskFull(AvantSatieError, OSError):
    """A write failed because `folder`'s disk is full (ENOSPC, or the quota: EDQUOT)."""

    def __init__(self, folder: object) -> None:
        super().__init__(errno.ENOSPC, f"{folder} is full (no space left on device)")
        self.folder = folder

    def __str__(self) -> str:
        return str(self.strerror)


def is_disk_full(error: BaseException) -> bool:
    """Whether `error` is a full disk (or quota), whoever raised it."""
    return isinstance(error, OSError) and error.errno in (errno.ENOSPC, errno.EDQUOT)
