"""Which ROS_DOMAIN_IDs each kind of private graph uses, so none meets another or a user's.

Domain 0 is where a user's own graph lives. Fast DDS maps domain d to UDP ports from
7400 + 250 d, so ids stay at or below 232. Each range is spread by process id, so parallel
processes of one kind are unlikely to share an id.
"""
import os

RANGES = {
    'tests': (1, 100),          # test/conftest.py: one per test
    'benchmarks': (101, 150),   # benchmarks.graph's graphs
    'grid': (151, 232),         # a grid cell trained through the graph (analysis.grid)
}


def private_domain(kind, salt=None):
    """A domain id of `kind`'s range, picked by `salt` (default: this process id)."""
    low, high = RANGES[kind]
    return low + (os.getpid() if salt is None else int(salt)) % (high - low + 1)
