"""python -m dexr_ros.render: an mp4 of the evaluated policy (and DEXR's phases), headless."""
import imageio.v2 as imageio
import numpy as np

from dexr_ros.video.render import EXT_COLOUR, INT_COLOUR, load_actors, render
from dexr_ros.core.truncation import PhaseSelector, TruncationSchedule
from dexr_ros.train import main as train_main


def test_render_writes_an_mp4_of_the_requested_frames_and_size(tmp_path):
    run = tmp_path / 'run'
    assert train_main(['--task', 'Hopper', '--algorithm', 'dexr', '--steps', '200',
                       '--start-steps', '100', '--eval-every', '200', '--eval-episodes', '1',
                       '--hidden', '8', '8', '--intrinsic-hidden', '8', '8', '--threads', '1',
                       # p = 0.5 for the whole run: the collection episode switches early
                       '--truncation-p', '0.5', '--truncation-p-final', '0.5',
                       '--no-progress', '--out', str(run)]) == 0
    path, written, returns = render(run, tmp_path / 'p.mp4', episodes=2, size=(64, 48),
                                    max_steps=15, strip=tmp_path / 'strip.png', progress=False)
    frames = [f for f in imageio.get_reader(str(path)).iter_data()]   # (its len() is inf)
    # 2 evaluated episodes and DEXR's collection episode, 15 frames at most each
    assert len(frames) == written and 3 <= written <= 45
    assert all(f.shape == (48, 64, 3) for f in frames)
    assert len(returns) == 2 and np.isfinite(returns).all()
    # The collection episode's band says who acts, frame by frame: ext's colour until the
    # switch, int's after it; the phases drawn again from the selector the render uses.
    bands = [f[1:3, 32:60].reshape(-1, 3).mean(0) for f in frames]
    collection = [b for b in bands if np.abs(b - (60, 60, 60)).max() >= 40]
    cfg, ckpt, _ = load_actors(run)
    schedule = TruncationSchedule(cfg.truncation)
    schedule.advance(int(ckpt['env_steps']))
    selector = PhaseSelector('dexr', schedule, seed=cfg.seed)
    selector.begin_episode()
    switched, expected = False, []
    for _ in collection:
        switched = switched or bool(selector.next_phase())
        expected.append(INT_COLOUR if switched else EXT_COLOUR)
    assert collection and EXT_COLOUR in expected and INT_COLOUR in expected   # both shown
    for band, colour in zip(collection, expected):
        assert np.abs(band - colour).max() < 40, (band, colour)
    assert imageio.imread(tmp_path / 'strip.png').shape[0] == 48
