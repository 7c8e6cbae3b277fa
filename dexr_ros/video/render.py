"""python -m dexr_ros.render RUN_DIR [--eval-episodes N] [--out FILE.mp4]: what a run learned, on video.

Headless MuJoCo rendering (gymnasium's renderer on mujoco.Renderer): set MUJOCO_GL=egl (the
default here; Mesa's EGL needs no display) or MUJOCO_GL=osmesa (software, slower, where EGL is
missing). It rolls out the run's evaluated, deterministic actor for --episodes episodes (the
run's evaluation seeds) and, for DEXR, one collection episode with the acting phase drawn on
every frame (ext, then int from the step of the switch; p is the run's schedule at its
checkpoint, and the actions are the actors' deterministic ones, without collection noise).
PointMaze shows its goal (hidden from the agent, drawn in the scene). The mp4 is written by
imageio's ffmpeg; --strip also writes a still strip of the first evaluated episode (PNG).
"""
import argparse
import os
import sys
from pathlib import Path

import numpy as np

os.environ.setdefault('MUJOCO_GL', 'egl')      # before mujoco is imported anywhere

EXT_COLOUR, INT_COLOUR = (31, 119, 180), (214, 39, 40)     # matplotlib's tab:blue, tab:red


def load_actors(run_dir):
    """(cfg, checkpoint, {'evaluated': act(obs), 'ext': ..., 'int': ...}) of a run."""
    import torch

    from ..core.config import ON_POLICY
    from ..core.tasks import task_spaces
    from ..records.checkpoints import load_trained
    cfg, ckpt, lrn = load_trained(run_dir, 'render')
    if cfg.agent.algorithm in ON_POLICY:
        from ..core.eipo import to_bounds
        high = task_spaces(cfg.task)[2]
        return cfg, ckpt, {'evaluated': lambda o: to_bounds(lrn.mean_action(o[None])[0], high)}

    def acting(actor):
        def act(obs):
            with torch.no_grad():
                return actor(torch.as_tensor(obs, dtype=torch.float32)[None])[0].numpy()
        return act
    actors = {name: acting(a) for name, a in lrn.actors().items()}
    actors['evaluated'] = actors[lrn.spec.evaluated]
    return cfg, ckpt, actors


def label(frame, text, colour):
    """A band across the top of the frame in the phase's colour, with its text."""
    from PIL import Image, ImageDraw
    img = Image.fromarray(frame)
    draw = ImageDraw.Draw(img)
    band = max(10, frame.shape[0] // 12)
    draw.rectangle([0, 0, frame.shape[1], band], fill=colour)
    draw.text((3, max(0, band // 2 - 6)), text, fill=(255, 255, 255))
    return np.asarray(img)


def episode_frames(env, act, seed, max_steps, phases=None):
    """Frames of one episode (reset with `seed`); with `phases` (a PhaseSelector and the ext
    and int actors), who acts is drawn on each frame."""
    obs, _ = env.reset(seed=seed)
    frames, total, switch = [], 0.0, None
    if phases is not None:
        selector, ext, intr = phases
        selector.begin_episode()
    for t in range(max_steps):
        frame = env.render()
        if phases is None:
            action = act(obs)
        else:
            phase = selector.next_phase()
            if phase and switch is None:
                switch = t
            action = (intr if phase else ext)(obs)
            frame = label(frame, 'ext acts' if switch is None else f'int (switched at step '
                          f'{switch})', EXT_COLOUR if switch is None else INT_COLOUR)
        frames.append(frame)
        obs, reward, term, trunc, _ = env.step(action)
        total += float(reward)
        if term or trunc:
            break
    return frames, total


def render(run_dir, out=None, episodes=1, size=(320, 240), max_steps=1000, strip=None,
           progress=True):
    """Write the video; returns (path, frames written, returns of the evaluated episodes)."""
    import imageio.v2 as imageio

    from ..core.evaluation import eval_seed
    from ..core.tasks import make_task
    from ..core.truncation import PhaseSelector, TruncationSchedule
    cfg, ckpt, actors = load_actors(run_dir)
    env = make_task(cfg.task, render_size=size)
    out = Path(out or Path(run_dir) / 'policy.mp4')
    u = env.unwrapped
    dt = getattr(u, 'dt', None) or getattr(getattr(u, 'point_env', None), 'dt', 0.02)
    fps = max(1, round(1.0 / float(dt)))         # the task's control period, in real time
    writer = imageio.get_writer(str(out), fps=fps, codec='libx264', quality=7,
                                macro_block_size=1, ffmpeg_log_level='error')
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=episodes + (cfg.agent.algorithm == 'dexr'), unit='episode',
                   file=sys.stderr)
    written, returns = 0, []
    try:
        for i in range(episodes):
            frames, ret = episode_frames(env, actors['evaluated'], eval_seed(cfg.seed) + i,
                                         max_steps)
            returns.append(ret)
            if i == 0 and strip:
                save_strip(frames, strip)
            for f in frames:
                writer.append_data(label(f, f'evaluated, episode {i + 1}', (60, 60, 60)))
            written += len(frames)
            bar and bar.update(1)
        if cfg.agent.algorithm == 'dexr':
            schedule = TruncationSchedule(cfg.truncation)
            schedule.advance(int(ckpt['env_steps']))
            selector = PhaseSelector('dexr', schedule, seed=cfg.seed)
            frames, _ = episode_frames(env, None, cfg.seed, max_steps,
                                       (selector, actors['ext'], actors['int']))
            for f in frames:
                writer.append_data(f)
            written += len(frames)
            bar and bar.update(1)
    finally:
        writer.close()
        env.close()
        bar and bar.close()
    return out, written, returns


def save_strip(frames, path, n=6):
    """n frames of an episode side by side, evenly spaced."""
    from PIL import Image
    picks = [frames[int(i)] for i in np.linspace(0, len(frames) - 1, min(n, len(frames)))]
    Image.fromarray(np.concatenate(picks, axis=1)).save(path)


def main(argv=None):
    ap = argparse.ArgumentParser(prog='python -m dexr_ros.render', description=__doc__.split(
        '\n\n')[0])
    ap.add_argument('run_dir')
    ap.add_argument('--eval-episodes', '--episodes', dest='episodes', type=int, default=1,
                    help='evaluated episodes (default 1; the name train uses)')
    ap.add_argument('--out', help='the mp4 (default RUN_DIR/policy.mp4)')
    ap.add_argument('--size', type=int, nargs=2, default=[320, 240], metavar=('W', 'H'))
    ap.add_argument('--max-steps', type=int, default=1000, help='frames per episode, at most')
    ap.add_argument('--strip', help='also a PNG strip of the first evaluated episode')
    ap.add_argument('--no-progress', action='store_true')
    args = ap.parse_args(argv)
    if args.episodes < 0 or min(args.size) < 16 or args.max_steps < 1:
        print('error: --episodes >= 0, --size of at least 16 x 16, --max-steps >= 1',
              file=sys.stderr)
        return 2
    try:
        path, n, returns = render(args.run_dir, args.out, args.episodes, tuple(args.size),
                                  args.max_steps, args.strip, not args.no_progress)
    except (ValueError, OSError) as e:
        print(f'error: {e}', file=sys.stderr)
        return 2
    said = ', '.join(f'{r:.1f}' for r in returns)
    print(f'wrote {path}: {n} frames' + (f'; evaluated returns {said}' if returns else ''))
    return 0


if __name__ == '__main__':
    sys.exit(main())
