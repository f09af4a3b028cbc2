"""ROS domain ids claimed per process, so two holefill graphs or tests on one host never share one.

Two graphs in one domain talk to each other: a test's cloud publisher would feed a running demo's
detector. A claim is an exclusive ``flock`` on one lock file per domain in the temp folder; the
kernel drops it when the process ends, so a crashed run leaves no stale claim. Claims nest within
a process (a test claims its domain, the graph it starts claims it again).
"""

from __future__ import annotations

import fcntl
import os
import tempfile
from pathlib import Path
from types import TracebackType
from typing import IO

from holefill.errors import DomainInUseError

__all__ = ["DomainClaim", "claim_free_domain", "lock_path"]

#: Domain ids a Linux host can use without port clashes (0-101; 215-232 are left to the user).
MAX_DOMAIN_ID = 101

#: This process's claims: domain id -> (locked file, nesting depth).
_held: dict[int, tuple[IO[str], int]] = {}


def lock_path(domain_id: int) -> Path:
    """The lock file of ``domain_id`` (it also names the pid that holds it)."""
    return Path(tempfile.gettempdir()) / f"holefill-ros-domain-{domain_id}.lock"


class DomainClaim:
    """Exclusive use of one ROS domain by this process while the context is open."""

    def __init__(self, domain_id: int) -> None:
        if not 0 <= domain_id <= 232:
            raise DomainInUseError(f"ROS domain id must be in 0..232, got {domain_id}")
        self.domain_id = domain_id
        self.active = False

    def __enter__(self) -> DomainClaim:
        self.acquire()
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.release()

    def acquire(self) -> None:
        """Take the domain (once per claim), or raise :class:`DomainInUseError` naming its holder."""
        if self.active:
            return
        if self.domain_id in _held:
            handle, depth = _held[self.domain_id]
            _held[self.domain_id] = (handle, depth + 1)
            self.active = True
            return
        path = lock_path(self.domain_id)
        handle = path.open("a+")
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.seek(0)
            holder = handle.read().strip() or "unknown"
            handle.close()
            raise DomainInUseError(
                f"ROS domain {self.domain_id} is in use by another holefill process (pid {holder}); "
                "choose another domain id"
            ) from None
        handle.seek(0)
        handle.truncate()
        handle.write(str(os.getpid()))
        handle.flush()
        _held[self.domain_id] = (handle, 1)
        self.active = True

    def release(self) -> None:
        """Give the domain back (the outermost release of a nested claim unlocks it)."""
        if not self.active:
            return
        self.active = False
        handle, depth = _held[self.domain_id]
        if depth > 1:
            _held[self.domain_id] = (handle, depth - 1)
            return
        del _held[self.domain_id]
        fcntl.flock(handle, fcntl.LOCK_UN)
        handle.close()


def claim_free_domain(start: int | None = None) -> DomainClaim:
    """The first free domain in 1..101 from ``start`` (default: spread by pid), wrapping, already claimed."""
    first = (os.getpid() * 7) % MAX_DOMAIN_ID if start is None else start - 1
    for step in range(MAX_DOMAIN_ID):
        domain_id = 1 + (first + step) % MAX_DOMAIN_ID
        if domain_id in _held:
            continue
        claim = DomainClaim(domain_id)
        try:
            claim.acquire()
        except DomainInUseError:
            continue
        return claim
    raise DomainInUseError(f"all ROS domains 1..{MAX_DOMAIN_ID} are in use by holefill processes")
