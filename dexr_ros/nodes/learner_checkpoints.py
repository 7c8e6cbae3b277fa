"""The learner node's checkpoints: what it saves (weights, optimizers, replay, counters, run
id) and how it continues from a checkpoint, its own or another trainer's (records/checkpoints
reads every format); a checkpoint of another run's shape is refused before any run file is
touched."""
import time

from ..core.config import RunConfig, from_dict, to_dict
from ..core.options import get_path
from ..records.checkpoints import load_checkpoint
from ..records.runio import load_arrays

# Weights versions after a restart start this far above the checkpoint's: past every version
# published after it, so the actors take the restarted learner's weights as newer at once.
RESTART_VERSION_GAP = 2 ** 20


class LearnerCheckpoints:
    """LearnerNode's checkpoint methods (nodes/learner.py trains)."""

    def save_checkpoint(self):
        # The replay first: a checkpoint never names more data than is on disk.
        if self.buffer is not None:
            self.run.save_arrays('replay.npz', self.buffer.state_dict())
        self.run.save_checkpoint('graph', config=to_dict(self.cfg),
                                 learner=self.learner.state_dict(), env_steps=self.received,
                                 episodes=self.episodes, counters=self.counters(),
                                 run_id=self.run_id)

    def counters(self):
        return {'received': self.received, 'lost': self.lost, 'episodes': self.episodes,
                'duplicates': self.duplicates, 'version': self.version,
                'actor_ids': list(self.processed),
                'actor_steps': list(self.processed.values())}

    def resumable_checkpoint(self, run_dir):
        """The run's checkpoint (the learner node's own, or an in-process run's: one reader for
        every format), its learner state and replay loaded here, before any run file is
        touched; one line (ValueError: no respawn) if it is not this run's or cannot be read."""
        path = run_dir / 'checkpoint.pt'
        ckpt = load_checkpoint(path)
        trained, ours = from_dict(RunConfig, ckpt['config']), self.cfg
        for what in ('task', 'agent.algorithm', 'agent.intrinsic.model', 'agent.actor'):
            if get_path(trained, what) != get_path(ours, what):
                raise ValueError(f'{path} trained {what} {get_path(trained, what)!r}, this '
                                 f'learner is given {get_path(ours, what)!r}: resume a run '
                                 'with its own configuration (bringup --resume takes it)')
        try:
            self.learner.load_state_dict(ckpt['learner'])
        except (RuntimeError, KeyError, ValueError) as e:
            raise ValueError(f'{path} holds networks of another shape than this learner\'s '
                             f'({str(e).splitlines()[0][:200]}): resume a run with its own '
                             'configuration (bringup --resume takes it)') from None
        replay = run_dir / 'replay.npz'
        if self.buffer is not None and replay.is_file():
            try:
                self.buffer.load_state_dict(load_arrays(replay))
            except Exception as e:  # noqa: BLE001 - numpy's, zipfile's: the file is unusable
                raise ValueError(f'{replay} cannot be read back ({type(e).__name__}: '
                                 f'{str(e)[:200]}): the run cannot continue from it') from None
        return ckpt

    def restore(self, run_dir, ckpt):
        """Continue a run from its checkpoint, its learner state already loaded (a restart
        after a crash, or a run another trainer started)."""
        c = ckpt['counters']
        self.received, self.lost, self.duplicates = c['received'], c['lost'], c['duplicates']
        self.episodes = c.get('episodes', 0)
        # Versions keep rising, past every one published after this checkpoint (far fewer
        # than the gap): the actors take the restarted learner's weights as newer at once.
        self.version = c['version'] + RESTART_VERSION_GAP
        self.run_id = ckpt.get('run_id', self.run_id)
        self.processed = dict(zip(c['actor_ids'], c['actor_steps']))
        # The actors went on while this learner was down: their next step is a known gap.
        self.unchecked_gap = set(self.processed)
        self.rate_mark = (time.monotonic(), self.learner.updates)
        self.restore_extra(c)
        held = f', {len(self.buffer)} in replay' if self.buffer is not None else ''
        self.get_logger().info(f'resumed run {self.run_id} at {self.received} transitions, '
                               f'{self.learner.updates} updates{held}')

    def restore_extra(self, counters):
        pass
