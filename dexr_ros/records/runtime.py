"""A run's runtime changes (`ros2 param set` of beta, of DEXR's schedule): one JSON line each,
written at once, with the run's env step, in <run dir>/runtime.jsonl beside config.yaml.

config.yaml says what a run started with; this log says what it trained with from which step
on, and a node that restarts (a respawn, `--resume`) takes its values from here, so that a
change survives whenever it happened and the declared parameters tell the value in use.
"""
import json
import os
import time
from pathlib import Path

from .runio import WriteFailed

RUNTIME_LOG = 'runtime.jsonl'


class RuntimeLog:
    def __init__(self, run_dir, node):
        self.path = Path(run_dir) / RUNTIME_LOG
        self.node = node

    def clear(self):
        """A fresh run: no earlier run's changes."""
        self.path.unlink(missing_ok=True)

    def record(self, values, env_step):
        """Append {param: value} as set at the run's env step, flushed to disk before the
        change is acknowledged (a kill -9 right after loses nothing)."""
        line = json.dumps({'node': self.node, 'env_step': int(env_step), 'time': time.time(),
                           'values': values}) + '\n'
        try:
            fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
            try:
                os.write(fd, line.encode())
                os.fsync(fd)
            finally:
                os.close(fd)
        except OSError as e:
            raise WriteFailed(f'cannot write {self.path}: {e.strerror or e}') from e

    def changes(self):
        """Every change this node recorded, oldest first: [(env_step, {param: value})]. A torn
        last line (a crash mid-write) is skipped."""
        try:
            lines = self.path.read_text().splitlines()
        except FileNotFoundError:
            return []
        out = []
        for line in lines:
            try:
                entry = json.loads(line)
            except ValueError:
                continue
            if isinstance(entry, dict) and entry.get('node') == self.node and \
                    isinstance(entry.get('values'), dict):
                out.append((int(entry.get('env_step', 0)), entry['values']))
        return out

    def latest(self):
        """{param: its last recorded value}."""
        values = {}
        for _, change in self.changes():
            values.update(change)
        return values
