"""Who may say what on a run's topics: signatures an actor host cannot forge, and replays dropped.

The PyPI build of Fast DDS carries no DDS-Security plugins (no SROS2), so the graph signs its
own traffic (docs/protocol.md, "Keys", says who holds which file and what each receiver checks):
- The learner alone says PolicyWeights, LearnerStatus and EvaluationResult: it signs them with
  an Ed25519 key only the learner host holds (keys/learner.key); every other node has only the
  public half (keys/learner.pub), so no actor host can forge them. What is signed is the
  SHA-256 of the canonical bytes: one pass over a weights message, where Ed25519 over the
  bytes themselves makes two (SHA-512 for the nonce and for the challenge).
- Actor i's sim and policy sign its Observation, Action, Transition and EpisodeSummary with
  HMAC-SHA256 under actor i's own key (keys/actor-<i>.key), derived from the run's actor secret
  (keys/actors.key, learner host only) as HMAC(secret, 'dexr_ros actor <i>'). The learner
  derives any actor's key; an actor host holds only its own actors' keys, so it cannot speak
  for another actor. HMAC, not Ed25519, for these: they are the per-step messages, and a tag
  costs microseconds where a signature costs tens of them.
- A signed message whose stamp is not newer than the last one accepted from its sender (per
  message type and actor, or the learner) is a replay: dropped and counted.
Secret files are created 0600 and refused if others can read them; learner.pub is refused if
others can write it. The signed bytes are a canonical encoding of every field but auth_tag
(declared order, each value at its declared width, stamp included): not the CDR bytes, whose
alignment padding rclpy's serializer leaves uninitialised. A node started without a key
directory neither signs nor checks (and says so once, at start).
"""
import hashlib
import hmac
import os
import re
import secrets
import stat
import struct
import sys
from array import array
from collections import OrderedDict
from pathlib import Path

from cryptography.exceptions import InvalidSignature
from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PrivateKey, Ed25519PublicKey

KEY_BYTES = 32
TAG_BYTES, SIGNATURE_BYTES = 32, 64      # HMAC-SHA256, Ed25519
LEARNER_TYPES = frozenset({'PolicyWeights', 'LearnerStatus', 'EvaluationResult'})
ACTOR_TYPES = frozenset({'Observation', 'Action', 'Transition', 'EpisodeSummary'})
LEARNER_KEY, LEARNER_PUB, ACTORS_KEY = 'learner.key', 'learner.pub', 'actors.key'


class AuthError(Exception):
    pass


def actor_key_name(actor_id):
    return f'actor-{int(actor_id)}.key'


def _write_hex(path, data, mode):
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, mode)
    try:
        os.fchmod(fd, mode)
        os.write(fd, data.hex().encode())
    finally:
        os.close(fd)
    return Path(path)


def create_key_file(path):
    """A fresh random secret at `path`, readable by the owner only (created 0600, never wider)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    return _write_hex(path, secrets.token_bytes(KEY_BYTES), 0o600)


def load_key(path, public=False):
    """The bytes in a key file. A secret is refused if others can read or write the file; a
    public key if others can write it (whoever could would choose whom the node believes)."""
    path = Path(path)
    try:
        mode = path.stat().st_mode
        text = path.read_text().strip()
    except OSError as e:
        raise AuthError(f'cannot read key file {path}: {e}') from None
    if public and mode & (stat.S_IWGRP | stat.S_IWOTH):
        raise AuthError(f'public key file {path} is writable by others (mode '
                        f'{oct(mode & 0o777)}); chmod 644 it')
    if not public and mode & (stat.S_IRWXG | stat.S_IRWXO):
        raise AuthError(f'key file {path} is readable by others (mode {oct(mode & 0o777)}); '
                        'chmod 600 it')
    try:
        key = bytes.fromhex(text)
    except ValueError:
        raise AuthError(f'key file {path} does not hold a hex key') from None
    if len(key) != KEY_BYTES:
        raise AuthError(f'key file {path}: expected a {KEY_BYTES}-byte key, found {len(key)}')
    return key


def derive_actor_key(actors_secret, actor_id):
    return hmac.new(actors_secret, f'dexr_ros actor {int(actor_id)}'.encode(),
                    hashlib.sha256).digest()


def create_run_keys(key_dir):
    """The run's learner key pair and actor secret in `key_dir` (kept if they exist: a resumed
    run keeps the keys its actor hosts were given)."""
    key_dir = Path(key_dir)
    key_dir.mkdir(parents=True, exist_ok=True)
    os.chmod(key_dir, 0o700)
    if not (key_dir / LEARNER_KEY).is_file():
        private = Ed25519PrivateKey.generate()
        _write_hex(key_dir / LEARNER_KEY, private.private_bytes_raw(), 0o600)
        _write_hex(key_dir / LEARNER_PUB, private.public_key().public_bytes_raw(), 0o644)
    if not (key_dir / ACTORS_KEY).is_file():
        create_key_file(key_dir / ACTORS_KEY)
    return key_dir


def write_actor_keys(key_dir, actor_ids):
    """actor-<i>.key for each id, derived from the run's actor secret: the files an actor host
    gets (with learner.pub) for the actors it runs."""
    key_dir = Path(key_dir)
    secret = load_key(key_dir / ACTORS_KEY)
    for i in actor_ids:
        _write_hex(key_dir / actor_key_name(i), derive_actor_key(secret, i), 0o600)
    return key_dir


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


def _stamp_ns(msg):
    return msg.stamp.sec * 1_000_000_000 + msg.stamp.nanosec


def _sender(msg):
    kind = type(msg).__name__
    return (kind, None) if kind in LEARNER_TYPES else (kind, int(msg.actor_id))


def _who(sender):
    return 'the learner' if sender[1] is None else f'actor {sender[1]}'


class ReplayGuard:
    """Drops a message whose stamp is not newer than the last one accepted from its sender.
    Senders stamp from their clock at every publish (a re-send included), so a genuine stream
    only moves forward; what is kept is one stamp per (type, actor), at most MAX_SENDERS."""
    MAX_SENDERS = 1024

    def __init__(self):
        self.last = OrderedDict()

    def check(self, msg):
        sender, t = _sender(msg), _stamp_ns(msg)
        last = self.last.get(sender)
        if last is not None and t <= last:
            raise AuthError(f'replayed: its stamp is not newer than the last one accepted from '
                            f'{_who(sender)} ({t} <= {last} ns)')
        self.last[sender] = t
        self.last.move_to_end(sender)
        if len(self.last) > self.MAX_SENDERS:
            self.last.popitem(last=False)


class Keyring:
    """What one node may sign and can check. sign(msg) before publishing; check(msg) on receipt
    (raises AuthError: a missing or wrong tag, a message type this node has no key for, a
    replay). Without any key both pass messages through unchanged."""

    def __init__(self, learner_private=None, learner_public=None, actors_secret=None,
                 actor_keys=None):
        self.private = (Ed25519PrivateKey.from_private_bytes(learner_private)
                        if learner_private is not None else None)
        if self.private is not None and learner_public is None:
            learner_public = self.private.public_key().public_bytes_raw()
        self.public = (Ed25519PublicKey.from_public_bytes(learner_public)
                       if learner_public is not None else None)
        if self.private is not None and \
                self.private.public_key().public_bytes_raw() != learner_public:
            raise AuthError('learner.key and learner.pub are not one key pair')
        self.actors_secret = actors_secret
        self.actor_keys = dict(actor_keys or {})
        self.enabled = self.public is not None or actors_secret is not None or bool(actor_keys)
        self.guard = ReplayGuard()

    @classmethod
    def from_dir(cls, key_dir, role, actor_ids=()):
        """role 'learner': learner.key and actors.key; 'actor': learner.pub and the actors'
        actor-<i>.key; 'monitor' (the bringup): learner.pub, and actors.key where the host has
        it, else its actors' keys."""
        key_dir = Path(key_dir)
        if role == 'learner':
            private = load_key(key_dir / LEARNER_KEY)
            public = load_key(key_dir / LEARNER_PUB, public=True) \
                if (key_dir / LEARNER_PUB).is_file() else None
            return cls(private, public, actors_secret=load_key(key_dir / ACTORS_KEY))
        public = load_key(key_dir / LEARNER_PUB, public=True)
        if role == 'monitor' and (key_dir / ACTORS_KEY).is_file():
            return cls(learner_public=public, actors_secret=load_key(key_dir / ACTORS_KEY))
        return cls(learner_public=public, actor_keys={
            int(i): load_key(key_dir / actor_key_name(i)) for i in actor_ids})

    def _actor_key(self, actor_id):
        if self.actors_secret is not None:
            return derive_actor_key(self.actors_secret, actor_id)
        try:
            return self.actor_keys[int(actor_id)]
        except KeyError:
            raise AuthError(f'no key for actor {actor_id} here') from None

    def sign(self, msg):
        if not self.enabled:
            return msg
        data = canonical_bytes(msg)
        if type(msg).__name__ in LEARNER_TYPES:
            if self.private is None:
                raise AuthError(f'only the learner signs {type(msg).__name__}')
            tag = self.private.sign(hashlib.sha256(data).digest())
        else:
            tag = hmac.new(self._actor_key(msg.actor_id), data, hashlib.sha256).digest()
        msg.auth_tag = array('B', tag)
        return msg

    def verify(self, msg):
        """The tag only (a bag's rows, where stamps need not be fresh)."""
        if not self.enabled:
            return
        tag = bytes(msg.auth_tag)
        if not tag:
            raise AuthError('no authentication tag')
        learner = type(msg).__name__ in LEARNER_TYPES
        if len(tag) != (SIGNATURE_BYTES if learner else TAG_BYTES):
            # Refused before the canonical bytes are built: a flood's cheapest refusal.
            raise AuthError(f'a {len(tag)}-byte tag where ' + (
                f"the learner's key signs {SIGNATURE_BYTES} bytes" if learner
                else f"an actor's key tags {TAG_BYTES} bytes"))
        data = canonical_bytes(msg)
        if learner:
            if self.public is None:
                raise AuthError('no learner public key here')
            try:
                self.public.verify(tag, hashlib.sha256(data).digest())
            except InvalidSignature:
                raise AuthError("signature does not match the learner's key (forged, or "
                                "another run's)") from None
        elif not hmac.compare_digest(tag, hmac.new(self._actor_key(msg.actor_id), data,
                                                   hashlib.sha256).digest()):
            raise AuthError(f"authentication tag does not match actor {msg.actor_id}'s key "
                            "(forged, another actor's key, or another run's)")

    def check(self, msg):
        if self.enabled:
            self.verify(msg)
            self.guard.check(msg)


_NUMBER = re.compile(r'(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?')


def refusal_kind(what, reason):
    """What was refused and why, its numbers taken out and cut at 80 characters ('tag: no
    key for actor N'): the kinds a count is kept of stay few, whatever a message carries."""
    return f'{what}: {_NUMBER.sub("N", str(reason))[:80]}'


def bag_tag_check(key_dir, kind_of=refusal_kind, signer=None):
    """check(cdr bytes) for records/bags.transitions: a recorded Transition's tag against its
    actor's key, derived from the recording run's actors.key in key_dir (or `signer`'s, a
    learner's own keyring). Raises ValueError with kind_of('tag', reason): the caller keeps
    the reasons few, so a crafted bag cannot grow its refusal counts without bound."""
    from dexr_msgs.msg import Transition
    from rclpy.serialization import deserialize_message
    if signer is None:
        try:
            signer = Keyring(actors_secret=load_key(Path(key_dir) / ACTORS_KEY))
        except AuthError as e:
            raise ValueError(f'{key_dir}: {e}') from None

    def check(cdr):
        try:
            msg = deserialize_message(cdr, Transition)
        except Exception as e:       # rclpy's own error types for malformed CDR
            raise ValueError(kind_of('tag', f'undecodable ({type(e).__name__})')) from None
        try:
            signer.verify(msg)
        except AuthError as e:
            raise ValueError(kind_of('tag', e)) from None
    return check
