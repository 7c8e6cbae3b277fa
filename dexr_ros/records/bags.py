"""rosbag2 bags of a run, the ROS way: a directory with metadata.yaml and one .mcap file (cdr
messages, each channel's ros2msg schema embedded so tools without our package decode them, and
its offered_qos_profiles). The recorder node writes them; `train --replay-from BAG` reads the
transitions back. No rclpy here.

Written with the `mcap` library (chunked: a bag cut short by a crash is readable up to its
last complete chunk) and read with `rosbags`, so every bag is checked by a second library.
metadata.yaml is written at the start and refreshed while recording, so a killed recorder
still leaves a bag directory that rosbag2 tools open.
"""
import os
import sys
import time
from pathlib import Path

import numpy as np
import yaml

from .runio import WriteFailed, write_atomically

SEPARATOR = '=' * 80
METADATA_VERSION = 9          # rosbag2 in Jazzy
_FOREVER = {'sec': 9223372036, 'nsec': 854775807}
PRIMITIVES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
              'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'}


class BagError(ValueError):
    pass


def _share_dirs():
    prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    return [Path(p) / 'share' for p in prefixes + [sys.prefix]]


def msg_definition(type_name):
    """The .msg text of 'pkg/msg/Name' as installed (a ROS workspace or this venv)."""
    pkg, _, name = type_name.split('/')
    for share in _share_dirs():
        path = share / pkg / 'msg' / f'{name}.msg'
        if path.is_file():
            return path.read_text()
    raise BagError(f'cannot find the definition of {type_name} (share/{pkg}/msg/{name}.msg)')


def _field_types(text, pkg):
    for line in text.splitlines():
        line = line.split('#', 1)[0].strip()
        if not line or '=' in line.split()[0] or (len(line.split()) > 2 and '=' in line):
            continue                        # a comment or a constant
        base = line.split()[0].split('[')[0].split('<=')[0]
        if base in PRIMITIVES or base.startswith(('string<', 'wstring<')):
            continue
        yield base if '/' in base else f'{pkg}/{base}'


def schema_text(type_name):
    """The ros2msg schema rosbag2 embeds: the type's text, then each type it uses
    ('=' x 80, 'MSG: pkg/Name', its text), depth first, each once."""
    main = msg_definition(type_name)
    parts, seen = [main], set()

    def visit(text, pkg):
        for dep in _field_types(text, pkg):
            short = dep.replace('/msg/', '/')
            if short in seen:
                continue
            seen.add(short)
            p, n = short.split('/')
            dep_text = msg_definition(f'{p}/msg/{n}')
            parts.append(f'{SEPARATOR}\nMSG: {short}\n{dep_text}')
            visit(dep_text, p)
    visit(main, type_name.split('/')[0])
    return '\n'.join(parts)


def qos_profile(reliable=True, transient_local=False, depth=10):
    return {'history': 'keep_last', 'depth': depth,
            'reliability': 'reliable' if reliable else 'best_effort',
            'durability': 'transient_local' if transient_local else 'volatile',
            'deadline': _FOREVER, 'lifespan': _FOREVER, 'liveliness': 'automatic',
            'liveliness_lease_duration': _FOREVER, 'avoid_ros_namespace_conventions': False}


class BagWriter:
    """Serialized (cdr) messages into <dir>/<name>_0.mcap, with <dir>/metadata.yaml."""

    def __init__(self, directory, topics, chunk_size=1 << 20, metadata_every=2.0):
        """topics: {topic: (type name 'pkg/msg/Name', qos dict)}."""
        from mcap.writer import CompressionType, Writer
        self.dir = Path(directory)
        if (self.dir / 'metadata.yaml').exists():
            raise BagError(f'{self.dir} already holds a bag; record into a new directory')
        self.dir.mkdir(parents=True, exist_ok=True)
        self.file = f'{self.dir.name}_0.mcap'
        self.stream = open(self.dir / self.file, 'wb')
        self.writer = Writer(self.stream, chunk_size=chunk_size,
                             compression=CompressionType.NONE)
        self.writer.start(profile='ros2', library='dexr_ros')
        self.topics, self.channels, self.counts = dict(topics), {}, {}
        for topic, (type_name, qos) in self.topics.items():
            schema = self.writer.register_schema(type_name, 'ros2msg',
                                                 schema_text(type_name).encode())
            self.channels[topic] = self.writer.register_channel(
                topic, 'cdr', schema, {'offered_qos_profiles': yaml.safe_dump([qos])})
            self.counts[topic] = 0
        try:          # the file's magic and header on disk now (its schemas and channels go
            self.stream.flush()       # into the first chunk): a bag cut short is an MCAP
        except OSError as e:
            raise WriteFailed(f'cannot write {self.dir / self.file}: {e.strerror or e}') from e
        self.start_ns = self.end_ns = None
        self.failed = False           # a write the disk refused: the bag ends where it broke
        self.metadata_every, self.last_metadata = metadata_every, 0.0
        self.write_metadata()

    def write(self, topic, data, log_time_ns):
        """One message; WriteFailed (one line) where the disk refuses it. What is on disk stays
        readable up to its last complete chunk (read_messages salvages a bag without its end)."""
        if self.failed:
            raise WriteFailed(f'{self.dir / self.file} ended at a write the disk refused')
        try:
            self.writer.add_message(self.channels[topic], log_time_ns, bytes(data), log_time_ns)
        except OSError as e:
            self.failed = True
            raise WriteFailed(f'cannot write {self.dir / self.file}: {e.strerror or e}') from e
        self.counts[topic] += 1
        self.start_ns = log_time_ns if self.start_ns is None else min(self.start_ns, log_time_ns)
        self.end_ns = log_time_ns if self.end_ns is None else max(self.end_ns, log_time_ns)
        if time.monotonic() - self.last_metadata > self.metadata_every:
            self.write_metadata()

    def write_metadata(self):
        start = self.start_ns or 0
        duration = (self.end_ns - start) if self.end_ns is not None else 0
        total = sum(self.counts.values())
        info = {
            'version': METADATA_VERSION, 'storage_identifier': 'mcap',
            'duration': {'nanoseconds': duration},
            'starting_time': {'nanoseconds_since_epoch': start},
            'message_count': total,
            'topics_with_message_count': [
                {'topic_metadata': {'name': t, 'type': type_name, 'serialization_format': 'cdr',
                                    'offered_qos_profiles': [qos], 'type_description_hash': ''},
                 'message_count': self.counts[t]}
                for t, (type_name, qos) in self.topics.items()],
            'compression_format': '', 'compression_mode': '',
            'relative_file_paths': [self.file],
            'files': [{'path': self.file, 'starting_time': {'nanoseconds_since_epoch': start},
                       'duration': {'nanoseconds': duration}, 'message_count': total}],
            'custom_data': {'recorded_by': 'dexr_ros'}, 'ros_distro': 'jazzy'}
        text = yaml.safe_dump({'rosbag2_bagfile_information': info}, sort_keys=False)
        write_atomically(self.dir / 'metadata.yaml', lambda tmp: tmp.write_text(text))
        self.last_metadata = time.monotonic()

    def close(self):
        """The bag's summary and footer, then its final metadata. After a refused write only
        the file is closed (its last complete chunk is where a reader stops)."""
        error = None
        try:
            if not self.failed:
                self.writer.finish()
        except OSError as e:
            error = e
        try:
            self.stream.close()
        except OSError as e:
            error = error or e
        if self.failed:
            return
        if error is not None:
            self.failed = True
            raise WriteFailed(f'cannot finish {self.dir / self.file}: '
                              f'{error.strerror or error}') from error
        self.write_metadata()


def read_messages(bag_dir, topics=None, cdr=False):
    """(topic, type name, message, log time ns) of a bag, decoded from its embedded schemas by
    rosbags (no rclpy, nothing unpickled); cdr: each with its serialized bytes last (what a
    tag check needs). A bag cut short (no summary, the last chunk unfinished) is read record
    by record up to its last complete chunk."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore
    bag_dir = Path(bag_dir)
    if not (bag_dir / 'metadata.yaml').is_file():
        raise BagError(f'{bag_dir} is not a rosbag2 bag (no metadata.yaml)')
    try:
        reader = AnyReader([bag_dir], default_typestore=get_typestore(Stores.ROS2_JAZZY))
        reader.open()
    except Exception as e:        # rosbags' own errors: a bag without its end
        files = sorted(bag_dir.glob('*.mcap'))
        if files and all(p.stat().st_size == 0 for p in files):
            return                # its writer stopped before anything reached the disk
        if not files or 'end magic' not in str(e):
            raise BagError(f'{bag_dir}: {type(e).__name__}: {e}') from None
        for path in files:
            yield from _salvage(path, topics, cdr)
        return
    try:
        conns = [c for c in reader.connections if topics is None or c.topic in topics]
        for conn, t, raw in reader.messages(connections=conns):
            yield (conn.topic, conn.msgtype, reader.deserialize(raw, conn.msgtype), t) \
                + ((raw,) if cdr else ())
    finally:
        reader.close()


def _salvage(path, topics, cdr):
    import struct

    from mcap.exceptions import EndOfFile, McapError
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    schemas, channels = {}, {}
    with open(path, 'rb') as f:
        try:
            for rec in StreamReader(f).records:
                if isinstance(rec, Schema):
                    schemas[rec.id] = rec.name
                    store.register(get_types_from_msg(rec.data.decode(), rec.name))
                elif isinstance(rec, Channel):
                    channels[rec.id] = (rec.topic, schemas[rec.schema_id])
                elif isinstance(rec, Message) and rec.channel_id in channels:
                    topic, name = channels[rec.channel_id]
                    if topics is None or topic in topics:
                        yield (topic, name, store.deserialize_cdr(rec.data, name),
                               rec.log_time) + ((rec.data,) if cdr else ())
        except (struct.error, McapError, EndOfFile, EOFError):
            return          # the unfinished end: everything before it was whole


def transitions(bag_dir, obs_dim, act_dim, check_tag=None, bounds=None):
    """The bag's dexr_msgs/Transition messages as checked rows (obs, action, reward,
    next_obs, terminated, phase), and {reason: count} of the rows refused: a bag is untrusted
    input (wrong sizes, NaN or inf, unknown phase; a transition its sim re-sent, once).
    check_tag(cdr bytes): raises ValueError (the reason, counted as given: the caller keeps its
    kinds few) where a row's authentication tag is not its actor's under the recording run's
    keys (the learner node's check). bounds (core.tasks.ValueBounds): rows outside the task's
    values are refused too."""
    rows, refused, seen = [], {}, set()

    def refuse(reason):
        refused[reason] = refused.get(reason, 0) + 1
    for _, msgtype, msg, _, cdr in read_messages(bag_dir, cdr=True):
        if msgtype != 'dexr_msgs/msg/Transition':
            continue
        if check_tag is not None:
            try:
                check_tag(cdr)
            except ValueError as e:
                refuse(str(e))
                continue
        obs = np.asarray(msg.observation, np.float32)
        nxt = np.asarray(msg.next_observation, np.float32)
        act = np.asarray(msg.action, np.float32)
        if obs.shape != (obs_dim,) or nxt.shape != (obs_dim,) or act.shape != (act_dim,):
            refuse('wrong size')
        elif not (np.isfinite(obs).all() and np.isfinite(nxt).all() and np.isfinite(act).all()
                  and np.isfinite(msg.reward)):
            refuse('NaN or inf')
        elif msg.phase not in (0, 1):
            refuse('unknown phase')
        elif bounds is not None and bounds.problem(obs, act, float(msg.reward), nxt):
            refuse('outside the task\'s values')
        elif (msg.actor_id, msg.actor_steps) in seen:
            refuse('duplicate')     # re-sent by its sim; the learner counted it so too
        else:
            seen.add((msg.actor_id, msg.actor_steps))
            rows.append((obs, act, float(msg.reward), nxt, bool(msg.terminated),
                         int(msg.phase)))
    return rows, refused
