"""Actor weights as flat float32 plus a manifest, and back: the only way weights cross a wire.

Nothing is pickled. The receiver checks the manifest (names, shapes) against its own network,
the total size, the checksum and that every value is finite before copying anything in, so a
refused packet leaves the network exactly as it was.
"""
import hashlib
from dataclasses import dataclass
from typing import Tuple

import numpy as np
import torch


class WeightsError(ValueError):
    """Weights refused: the message says why."""


@dataclass(frozen=True)
class WeightsPacket:
    version: int
    names: Tuple[str, ...]
    shapes: Tuple[Tuple[int, ...], ...]
    data: np.ndarray          # float32, 1-D, all tensors in order, C-flattened
    checksum: str

    @property
    def ranks(self):
        return [len(s) for s in self.shapes]

    @property
    def dims(self):
        return [d for s in self.shapes for d in s]


def compute_checksum(version, names, shapes, data):
    """sha256 over the version, the manifest and the raw float32 bytes."""
    h = hashlib.sha256()
    h.update(str(int(version)).encode())
    for name, shape in zip(names, shapes):
        h.update(b'\0' + name.encode() + b':' + ','.join(map(str, shape)).encode())
    h.update(b'\0')
    h.update(np.ascontiguousarray(data, dtype=np.float32).tobytes())
    return h.hexdigest()


def named_tensors(modules):
    """(name, tensor) of every parameter and buffer, named by module key: 'ext/net.0.weight'."""
    out = []
    for key in sorted(modules):
        for name, t in modules[key].state_dict().items():
            out.append((f'{key}/{name}', t))
    return out


def pack(modules, version):
    """Flatten a {name: nn.Module} dict (e.g. {'ext': actor, 'int': actor}) into one packet."""
    tensors = named_tensors(modules)
    names = tuple(n for n, _ in tensors)
    shapes = tuple(tuple(t.shape) for _, t in tensors)
    # numpy's concatenate, not torch.cat: torch.cat of ~100 small tensors runs its intra-op
    # thread pool and took 5 ms of a learner sharing 2 cores with the actors (0.04 ms here).
    data = (np.concatenate([t.detach().cpu().numpy().astype(np.float32, copy=False).reshape(-1)
                            for _, t in tensors]) if tensors else np.zeros(0, np.float32))
    return WeightsPacket(int(version), names, shapes, data,
                         compute_checksum(version, names, shapes, data))


def from_manifest(version, names, ranks, dims, data, checksum):
    """Rebuild a packet from message fields, refusing a manifest that does not add up."""
    names, ranks, dims = list(names), [int(r) for r in ranks], [int(d) for d in dims]
    if len(ranks) != len(names):
        raise WeightsError(f'{len(names)} names but {len(ranks)} ranks')
    if sum(ranks) != len(dims):
        raise WeightsError(f'ranks add up to {sum(ranks)} dims but {len(dims)} were sent')
    shapes, i = [], 0
    for r in ranks:
        shapes.append(tuple(dims[i:i + r]))
        i += r
    data = np.frombuffer(data, dtype=np.float32) if isinstance(data, (bytes, memoryview)) \
        else np.asarray(data, dtype=np.float32)
    return WeightsPacket(int(version), tuple(names), tuple(shapes), data, str(checksum))


def check(packet, modules):
    """Raise WeightsError unless `packet` fits `modules` exactly and is intact."""
    expected = named_tensors(modules)
    exp_names = tuple(n for n, _ in expected)
    if packet.names != exp_names:
        missing = sorted(set(exp_names) - set(packet.names))
        extra = sorted(set(packet.names) - set(exp_names))
        raise WeightsError(f'tensor names differ (missing {missing[:3]}, unexpected {extra[:3]})')
    for (name, t), shape in zip(expected, packet.shapes):
        if tuple(t.shape) != tuple(shape):
            raise WeightsError(f'{name}: shape {tuple(shape)} does not match {tuple(t.shape)}')
    total = sum(int(np.prod(s)) for s in packet.shapes)
    if packet.data.size != total:
        raise WeightsError(f'manifest describes {total} floats but {packet.data.size} were sent')
    if compute_checksum(packet.version, packet.names, packet.shapes, packet.data) \
            != packet.checksum:
        raise WeightsError('checksum mismatch: the data or manifest was altered')
    if not np.isfinite(packet.data).all():
        raise WeightsError('weights contain NaN or inf')


def unpack_into(packet, modules):
    """Check `packet`, then copy it into `modules` in place. Nothing changes if it is refused."""
    check(packet, modules)
    flat = torch.from_numpy(np.array(packet.data, dtype=np.float32, copy=True))
    offset = 0
    with torch.no_grad():
        for name, t in named_tensors(modules):
            n = t.numel()
            t.copy_(flat[offset:offset + n].view(t.shape).to(t.dtype))
            offset += n
