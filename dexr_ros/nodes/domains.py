"""ROS_DOMAIN_IDs for private graphs (tests, benchmarks, grid cells), none shared on a host.

Domain 0 is where a user's own graph lives. Fast DDS maps domain d to UDP ports from
7400 + 250 d, so ids stay at or below 232. A private graph claims an id from 1-232 by taking
an exclusive lock on its file in a host-wide folder: two test suites, a developer's run beside
CI, a grid and a benchmark never get the same id while they hold it. The lock goes when the
claim is released or its process exits (the kernel drops an flock with its last descriptor),
so a crashed holder leaves nothing stale. A graph that does not claim (a user's, on an id of
their choosing) is not seen: keep your own graphs on domain 0 or above 232's reach.
"""
import fcntl
import os
import tempfile
from pathlib import Path

FIRST, LAST = 1, 232
# Override for hosts whose temp folder is not shared by the processes that must not meet.
LOCK_DIR_ENV = 'DEXR_ROS_DOMAIN_LOCKS'


def lock_dir():
    return Path(os.environ.get(LOCK_DIR_ENV) or tempfile.gettempdir()) / 'dexr_ros-domains'


class DomainClaim:
    """A domain id held by this process until release() (or its exit)."""

    def __init__(self, domain_id, fd):
        self.domain_id, self._fd = domain_id, fd

    def release(self):
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.release()


def claim_domain(start=None):
    """The first id in 1-232 that no other claimant on this host holds, searching from a
    point picked by `start` (default this process id) so that claimants spread out."""
    folder = lock_dir()
    folder.mkdir(parents=True, exist_ok=True)
    n = LAST - FIRST + 1
    first = (os.getpid() if start is None else int(start)) % n
    for i in range(n):
        domain_id = FIRST + (first + i) % n
        # Read-only suffices for flock, and opens a lock file another user created.
        fd = os.open(folder / f'{domain_id}.lock', os.O_CREAT | os.O_RDONLY, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            continue
        return DomainClaim(domain_id, fd)
    raise RuntimeError(f'every ROS domain id {FIRST}-{LAST} is claimed by another dexr_ros '
                       f'process on this host (locks in {folder})')


_held = []


def process_domain():
    """A domain id claimed for the rest of this process (a benchmark's graphs)."""
    if not _held:
        _held.append(claim_domain())
    return _held[0].domain_id
