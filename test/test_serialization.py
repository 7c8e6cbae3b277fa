"""Weights travel as flat float32 + manifest: exact round trip, and refusal of anything off."""
import dataclasses

import numpy as np
import pytest
import torch

from dexr_ros.core.networks import Actor
from dexr_ros.core.serialization import (WeightsError, compute_checksum, from_manifest, pack,
                                         unpack_into)


def actors(seed, hidden=(8, 8)):
    torch.manual_seed(seed)
    return {'ext': Actor(3, 2, hidden, np.ones(2, np.float32)),
            'int': Actor(3, 2, hidden, np.ones(2, np.float32))}


def flat(modules):
    return torch.cat([t.reshape(-1) for k in sorted(modules)
                      for t in modules[k].state_dict().values()])


def test_round_trip_is_exact_through_message_fields():
    src, dst = actors(0), actors(1)
    packet = pack(src, version=5)
    # What the message carries: names, ranks, dims, raw float32 bytes, checksum.
    received = from_manifest(packet.version, packet.names, packet.ranks, packet.dims,
                             packet.data.tobytes(), packet.checksum)
    unpack_into(received, dst)
    assert torch.equal(flat(src), flat(dst))
    assert packet.names[0].startswith('ext/') and packet.names[-1].startswith('int/')


def _refused(packet, modules, match):
    before = flat(modules).clone()
    with pytest.raises(WeightsError, match=match):
        unpack_into(packet, modules)
    assert torch.equal(flat(modules), before), 'a refused packet must change nothing'


def test_refuses_bad_checksum():
    packet = pack(actors(0), version=1)
    data = packet.data.copy()
    data[3] += 1.0
    _refused(dataclasses.replace(packet, data=data), actors(1), 'checksum')


def test_refuses_wrong_shapes_even_with_a_matching_checksum():
    packet = pack(actors(0, hidden=(8, 9)), version=1)
    _refused(packet, actors(1, hidden=(8, 8)), 'shape')


def test_refuses_wrong_names():
    packet = pack({'ext': actors(0)['ext']}, version=1)
    _refused(packet, actors(1), 'names')


def test_refuses_nan_even_when_checksummed():
    packet = pack(actors(0), version=1)
    data = packet.data.copy()
    data[0] = np.nan
    forged = dataclasses.replace(packet, data=data, checksum=compute_checksum(
        packet.version, packet.names, packet.shapes, data))
    _refused(forged, actors(1), 'NaN')


def test_refuses_truncated_data_and_inconsistent_manifest():
    packet = pack(actors(0), version=1)
    short = dataclasses.replace(packet, data=packet.data[:-1])
    _refused(short, actors(1), 'floats')
    with pytest.raises(WeightsError, match='ranks'):
        from_manifest(1, packet.names, packet.ranks[:-1], packet.dims, packet.data,
                      packet.checksum)


def test_checksum_covers_the_version():
    packet = pack(actors(0), version=1)
    _refused(dataclasses.replace(packet, version=2), actors(1), 'checksum')
