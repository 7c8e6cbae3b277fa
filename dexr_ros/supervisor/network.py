"""The host's network links, as a DDS participant sees them when it starts.

A Fast DDS participant takes the interfaces it finds at its start and keeps them: one started
while a link has no carrier (a cable out, a peer down, a partition) never sends on that link,
even after it comes back (seen in test/test_multihost.py: a learner respawned during a
partition stayed deaf to the other host for good). So the bringup restarts a node only once
the links it started with carry again."""
from pathlib import Path

SYS_NET = Path('/sys/class/net')


def links_down(links, root=SYS_NET):
    """Those of `links` that exist and have no carrier now (one that is gone for good, a
    container's veth, an unplugged USB adapter, holds nothing: there is nothing to wait for)."""
    present = {dev.name for dev in root.iterdir()} if root.is_dir() else set()
    return (set(links) & present) - links_with_carrier(root)


def links_with_carrier(root=SYS_NET):
    """Names of the interfaces other than loopback whose link is up now (carrier 1)."""
    if not root.is_dir():
        return set()
    up = set()
    for dev in root.iterdir():
        if dev.name == 'lo':
            continue
        try:
            if (dev / 'carrier').read_text().strip() == '1':
                up.add(dev.name)
        except OSError:          # an interface set down: the kernel refuses to read carrier
            pass
    return up
