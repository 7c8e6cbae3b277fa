"""The run directory: resolved config, CSV + TensorBoard metrics, checkpoints (the I/O edge).

Every CSV row is flushed when written and checkpoints are replaced atomically, so a crash
loses at most the steps since the last checkpoint and never leaves a torn file.
"""
import csv
import io
import json
import math
import os
from pathlib import Path

import torch
import yaml

from .checkpoints import checkpoint_state


class WriteFailed(OSError):
    """A run file could not be written (a full disk, a lost mount): one line saying which file
    and why. Nothing half-written is left behind: temp files are removed, a CSV row that did
    not fit is cut off again."""


def write_atomically(path, write):
    """write(tmp) then rename over `path`; on failure the temp file goes and WriteFailed
    says why (torch.save reports a full disk as a RuntimeError)."""
    path = Path(path)
    tmp = path.with_name(path.name + '.tmp')
    try:
        write(tmp)
        os.replace(tmp, path)
    except (OSError, RuntimeError) as e:
        tmp.unlink(missing_ok=True)
        reason = getattr(e, 'strerror', None) or str(e).splitlines()[0]
        raise WriteFailed(f'cannot write {path}: {reason}') from e


class CsvLog:
    """Append rows to a CSV; the header is the first row's keys, later new keys are refused.
    append=True continues an existing file (a resumed run) under its own header.

    Each row goes to the file in one write and is on disk when write() returns; a row that
    does not fit (a full disk) is cut off again, so the file never ends in a torn row."""

    def __init__(self, path, append=False):
        self.path = Path(path)
        self.fields = None
        self.file = None
        self.append = append
        self.extras = 'raise'

    def _line(self, row):
        buf = io.StringIO()
        csv.DictWriter(buf, self.fields, extrasaction=self.extras).writerow(row)
        return buf.getvalue()

    def _put(self, text):
        fd = self.file.fileno()
        start = os.lseek(fd, 0, os.SEEK_END)
        data = text.encode()
        try:
            while data:
                data = data[os.write(fd, data):]
        except OSError as e:
            os.ftruncate(fd, start)
            raise WriteFailed(f'cannot write {self.path}: {e.strerror or e}') from e

    def write(self, row):
        if self.file is None:
            if self.append and self.path.is_file() and self.path.stat().st_size:
                with open(self.path, newline='') as f:
                    self.fields = next(csv.reader(f))
                self.extras = 'ignore'
                self.file = open(self.path, 'ab', buffering=0)
            else:
                self.fields = list(row)
                self.file = open(self.path, 'wb', buffering=0)
                buf = io.StringIO()
                csv.writer(buf).writerow(self.fields)
                self._put(buf.getvalue())
        self._put(self._line(row))

    def close(self):
        if self.file is not None:
            self.file.close()


def record_host(path, resume=False):
    """host.json: the CPU this run ran on, written by the run itself when it starts (one entry
    per start; a resumed run adds its host), so a result never carries a CPU added later."""
    from datetime import datetime, timezone
    from .host import cpu_description
    path = Path(path) / 'host.json'
    starts = []
    if resume and path.is_file():
        try:
            starts = list(json.loads(path.read_text()).get('starts', []))
        except (ValueError, AttributeError):
            starts = []             # unreadable: start the record again rather than fail
    starts.append({'cpu': cpu_description(),
                   'started': datetime.now(timezone.utc).isoformat(timespec='seconds')})
    tmp = path.with_suffix('.json.tmp')
    tmp.write_text(json.dumps({'starts': starts}, indent=1))
    os.replace(tmp, path)


def recorded_cpu(path):
    """The CPU(s) a run recorded in host.json ('A then B' after a resume elsewhere), or ''."""
    try:
        starts = json.loads((Path(path) / 'host.json').read_text())['starts']
        cpus = list(dict.fromkeys(str(s['cpu']) for s in starts))
    except (OSError, ValueError, KeyError, TypeError):
        return ''
    return ' then '.join(cpus)


class RunDirectory:
    def __init__(self, path, config_dict, tensorboard=True, resume=False):
        self.path = Path(path)
        self.path.mkdir(parents=True, exist_ok=True)
        self.resume = resume
        if not resume:      # a fresh run: no earlier run's runtime changes (records/runtime.py)
            (self.path / 'runtime.jsonl').unlink(missing_ok=True)
        with open(self.path / 'config.yaml', 'w') as f:
            yaml.safe_dump(config_dict, f, sort_keys=False)
        record_host(self.path, resume)
        self.logs = {}
        self.tb = None
        if tensorboard:
            from torch.utils.tensorboard import SummaryWriter
            self.tb = SummaryWriter(str(self.path / 'tb'))

    def log(self, name, row, step):
        """Write `row` to <name>.csv and each numeric field to TensorBoard as name/field."""
        if name not in self.logs:
            self.logs[name] = CsvLog(self.path / f'{name}.csv', append=self.resume)
        self.logs[name].write(row)
        if self.tb is not None:
            scalars = [(f'{name}/{key}', float(value)) for key, value in row.items()
                       if isinstance(value, (int, float, bool)) and key != 'env_steps'
                       and math.isfinite(float(value))]
            self._tensorboard(lambda: [self.tb.add_scalar(k, v, step) for k, v in scalars])

    def _tensorboard(self, call):
        """TensorBoard's writer thread reports a full disk on the next call, as a plain
        OSError: WriteFailed, as from every other run file (its event file stops there)."""
        try:
            call()
        except OSError as e:
            self.tb = None
            raise WriteFailed(f'cannot write {self.path / "tb"}: {e.strerror or e}') from e

    def save_checkpoint(self, trainer, **fields):
        """Every checkpoint of every trainer goes through here, in the one schema
        (records/checkpoints.py)."""
        state = checkpoint_state(trainer, **fields)
        write_atomically(self.path / 'checkpoint.pt', lambda tmp: torch.save(state, tmp))

    def flush(self):
        for log in self.logs.values():
            if log.file is not None:
                log.file.flush()

    def csv_sizes(self):
        """Bytes of each CSV now: a resumed run cuts them back to this (no row twice)."""
        return {p.stem: p.stat().st_size for p in self.path.glob('*.csv')}

    def truncate_csvs(self, sizes):
        for name, size in sizes.items():
            path = self.path / f'{name}.csv'
            if path.is_file() and path.stat().st_size > size:
                with open(path, 'r+b') as f:
                    f.truncate(size)

    def save_arrays(self, name, arrays):
        """Arrays as one uncompressed .npz, replaced atomically: a 1M-transition replay buffer
        writes at disk speed and loads memory-mapped-fast, with no pickling."""
        import numpy as np

        def write(tmp):
            with open(tmp, 'wb') as f:      # a file object: savez adds no .npz to its name
                np.savez(f, **arrays)
        write_atomically(self.path / name, write)

    def save_visits(self, obs, phase):
        """Where a PointMaze run's collected data went (Figure 4a): x, y of every stored
        transition and who acted, in collection order (figures.coverage_of reads it)."""
        import numpy as np

        def write(tmp):
            with open(tmp, 'wb') as f:
                np.savez_compressed(f, xy=obs[:, :2], phase=phase)
        write_atomically(self.path / 'visits.npz', write)

    def close(self):
        for log in self.logs.values():
            log.close()
        if self.tb is not None:
            self._tensorboard(self.tb.close)


def load_arrays(path):
    """What save_arrays wrote (allow_pickle=False: plain arrays only)."""
    import numpy as np
    with np.load(path, allow_pickle=False) as data:
        return {k: data[k] for k in data.files}


def progress_of(run_dir):
    """(env steps logged, steps/s of the last log window) from a run's train.csv; (0, None)
    before its first log row."""
    path = Path(run_dir) / 'train.csv'
    if not path.is_file():
        return 0, None
    with open(path, newline='') as f:
        rows = list(csv.DictReader(f))
    if not rows:
        return 0, None
    try:
        return int(float(rows[-1]['env_steps'])), float(rows[-1]['steps_per_second'])
    except (KeyError, TypeError, ValueError):      # a row cut short by a crash
        return 0, None


def time_left(steps_left, rate):
    """'~1h37m left' at `rate` steps/s, or '' where there is nothing to tell."""
    if not rate or rate <= 0 or steps_left <= 0:
        return ''
    seconds = steps_left / rate
    return f'~{seconds // 3600:.0f}h{seconds % 3600 // 60:02.0f}m left'
