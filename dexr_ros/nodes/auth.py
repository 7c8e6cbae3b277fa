"""Per-run message authentication: HMAC-SHA256 over every message on the run's topics.

The PyPI build of Fast DDS carries no DDS-Security plugins (no SROS2), so the graph signs its
own traffic. The bringup makes a random 32-byte key per run and writes it to <run dir>/auth.key
with mode 0600 (only the user can read it; never on a topic, never in a params file); each
node reads it from its `key_file` parameter. The tag is the HMAC of a canonical encoding of
every field but auth_tag (declared order, each value at its declared width, stamp included):
not of the CDR bytes, whose alignment padding rclpy's serializer leaves uninitialised, so two
serialisations of one message can differ. A message without a valid tag is refused and
counted by the receiver. A node started without a key file neither signs nor checks (and
says so once, at start).
"""
import hashlib
import hmac
import os
import secrets
import stat
from array import array
from pathlib import Path

import struct
import sys

KEY_BYTES = 32


class AuthError(Exception):
    pass


def create_key_file(path):
    """A fresh random key at `path`, readable by the owner only (created 0600, never wider)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    try:
        os.fchmod(fd, 0o600)
        os.write(fd, secrets.token_bytes(KEY_BYTES).hex().encode())
    finally:
        os.close(fd)
    return path


def load_key(path):
    """The key in `path`; refused if others can read or write the file."""
    path = Path(path)
    try:
        mode = path.stat().st_mode
        text = path.read_text().strip()
    except OSError as e:
        raise AuthError(f'cannot read key file {path}: {e}') from None
    if mode & (stat.S_IRWXG | stat.S_IRWXO):
        raise AuthError(f'key file {path} is readable by others (mode {oct(mode & 0o777)}); '
                        'chmod 600 it')
    try:
        key = bytes.fromhex(text)
    except ValueError:
        raise AuthError(f'key file {path} does not hold a hex key') from None
    if len(key) < 16:
        raise AuthError(f'key file {path}: the key is too short ({len(key)} bytes)')
    return key


_SCALARS = {'float': '<f', 'double': '<d', 'boolean': '<?', 'octet': '<B', 'char': '<B',
            'uint8': '<B', 'int8': '<b', 'uint16': '<H', 'int16': '<h', 'uint32': '<I',
            'int32': '<i', 'uint64': '<Q', 'int64': '<q', 'byte': '<B'}


def _encode(value, kind, out):
    if kind.startswith('sequence<') or kind.endswith(']'):
        inner = kind[len('sequence<'):-1] if kind.startswith('sequence<') else \
            kind[:kind.index('[')]
        inner = inner.split(',')[0]
        out.append(struct.pack('<Q', len(value)))
        if inner in _SCALARS:   # numbers: one packed block at the element width
            code = _SCALARS[inner][1]
            if isinstance(value, array) and value.itemsize == struct.calcsize(code):
                if sys.byteorder != 'little':
                    value = array(value.typecode, value)
                    value.byteswap()
                out.append(value.tobytes())        # 135k floats of weights: ~0.1 ms
            else:
                out.append(struct.pack(f'<{len(value)}{code}', *value))
        else:
            for v in value:
                _encode(v, inner, out)
    elif kind in _SCALARS:
        out.append(struct.pack(_SCALARS[kind], value))
    elif kind == 'string' or kind.startswith('string<'):
        b = value.encode()
        out.append(struct.pack('<Q', len(b)) + b)
    else:                       # a nested message
        _encode_message(value, out)


def _encode_message(msg, out):
    for name, kind in msg.get_fields_and_field_types().items():
        if name != 'auth_tag':
            _encode(getattr(msg, name), kind, out)


def canonical_bytes(msg):
    """Every field but auth_tag, each at its declared width (what both ends agree on)."""
    out = [type(msg).__name__.encode()]
    _encode_message(msg, out)
    return b''.join(out)


class Signer:
    """sign(msg) before publishing; check(msg) on receipt (raises AuthError). No key: both
    pass messages through unchanged."""

    def __init__(self, key=None):
        self.key = key

    @property
    def enabled(self):
        return self.key is not None

    def _tag(self, msg):
        return hmac.new(self.key, canonical_bytes(msg), hashlib.sha256).digest()

    def sign(self, msg):
        if self.key is not None:
            msg.auth_tag = array('B', self._tag(msg))
        return msg

    def check(self, msg):
        if self.key is None:
            return
        tag = bytes(msg.auth_tag)
        if not tag:
            raise AuthError('no authentication tag')
        if not hmac.compare_digest(tag, self._tag(msg)):
            raise AuthError('authentication tag does not match (forged, or another run\'s key)')


def node_signer(node):
    """The Signer of a node from its `key_file` parameter ('' = unauthenticated)."""
    from .params import str_param
    path = str_param(node, 'key_file', '', "this run's HMAC key file (mode 0600); empty: no "
                     'authentication')
    if not path:
        node.get_logger().warning('no key_file: messages are neither signed nor checked, so '
                                  'anyone on this ROS domain can inject them')
        return Signer(None)
    try:
        return Signer(load_key(path))
    except AuthError as e:
        raise ValueError(str(e)) from None


class SignedPublisher:
    """A publisher whose every message is signed first."""

    def __init__(self, publisher, signer):
        self.publisher, self.signer = publisher, signer

    def publish(self, msg):
        self.publisher.publish(self.signer.sign(msg))

    def get_subscription_count(self):
        return self.publisher.get_subscription_count()


def checked(signer, reject, what, callback):
    """A subscription callback that refuses (and counts) messages without a valid tag."""
    def on_message(msg):
        try:
            signer.check(msg)
        except AuthError as e:
            return reject(what, str(e))
        return callback(msg)
    return on_message
