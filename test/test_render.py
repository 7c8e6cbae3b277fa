"""python -m dexr_ros.render: an mp4 of the evaluated policy (and DEXR's phases), headless."""
import imageio.v2 as imageio
import numpy as np

from dexr_ros.analysis.render import EXT_COLOUR, INT_COLOUR, render
from dexr_ros.train import main as train_main


def test_render_writes_an_mp4_of_the_requested_frames_and_size(tmp_path):
    run = tmp_path / 'run'
    assert train_main(['--task', 'Hopper', '--algorithm', 'dexr', '--steps', '200',
                       '--start-steps', '100', '--eval-every', '200', '--eval-episodes', '1',
                       '--hidden', '8', '8', '--intrinsic-hidden', '8', '8', '--threads', '1',
                       '--no-progress', '--out', str(run)]) == 0
    path, written, returns = render(run, tmp_path / 'p.mp4', episodes=2, size=(64, 48),
                                    max_steps=15, strip=tmp_path / 'strip.png', progress=False)
    frames = [f for f in imageio.get_reader(str(path)).iter_data()]   # (its len() is inf)
    # 2 evaluated episodes and DEXR's collection episode, 15 frames at most each
    assert len(frames) == written and 3 <= written <= 45
    assert all(f.shape == (48, 64, 3) for f in frames)
    assert len(returns) == 2 and np.isfinite(returns).all()
    # The collection episode's band says who acts: ext's colour, or int's after the switch.
    band = frames[-1][1:3, 32:60].reshape(-1, 3).mean(0)
    assert min(np.abs(band - EXT_COLOUR).max(), np.abs(band - INT_COLOUR).max()) < 40
    assert imageio.imread(tmp_path / 'strip.png').shape[0] == 48
