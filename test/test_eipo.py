"""EIPO on PPO: GAE, the clipped loss and the multiplier on hand-computed cases, bounded
actions, and a learning check on a tiny task."""
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
import torch

from dexr_ros.core.config import AgentConfig, EipoConfig, IntrinsicConfig, RunConfig
from dexr_ros.core.eipo import (EipoLearner, alpha_step, clipped_surrogate_loss, gae,
                                to_bounds)
from dexr_ros.runners.onpolicy import EipoTrainer


def test_gae_on_a_hand_computed_rollout():
    # T = 3, one env; the episode ends after step 1, so step 1 does not bootstrap.
    r = torch.tensor([[1.0], [2.0], [3.0]])
    v = torch.tensor([[0.5], [1.0], [1.5]])
    done = torch.tensor([[0.0], [1.0], [0.0]])
    last = torch.tensor([2.0])
    g, lam = 0.9, 0.8
    d2 = 3 + g * 2.0 - 1.5                   # 4.3
    d1 = 2 - 1.0                             # 1.0 (terminal)
    d0 = 1 + g * 1.0 - 0.5                   # 1.4
    a2, a1 = d2, d1                          # the episode boundary cuts the trace
    a0 = d0 + g * lam * a1                   # 2.12
    adv, ret = gae(r, v, done, last, g, lam)
    assert torch.allclose(adv[:, 0], torch.tensor([a0, a1, a2]))
    assert torch.allclose(ret, adv + v)


def test_clipped_surrogate_on_hand_computed_cases():
    lp_old = torch.zeros(4)
    lp_new = torch.log(torch.tensor([1.5, 1.5, 0.5, 0.5]))
    adv = torch.tensor([1.0, -1.0, 1.0, -1.0])
    # ratio 1.5, A>0: clipped to 1.2 -> 1.2; A<0: min(-1.5, -1.2) = -1.5;
    # ratio 0.5, A>0: min(0.5, 0.8) = 0.5; A<0: min(-0.5, -0.8) = -0.8.
    expected = -(1.2 - 1.5 + 0.5 - 0.8) / 4
    assert clipped_surrogate_loss(lp_new, lp_old, adv, 0.2).item() == pytest.approx(expected)


def test_the_multiplier_moves_with_the_mixed_policys_extrinsic_advantage():
    # Constructed: under pi_E's data the mixed policy makes the positive-advantage actions
    # twice as likely and the negative ones half as likely: it is extrinsically better than
    # pi_E, its surrogate is positive, the loss negative, and alpha grows (the official
    # code's direction); the opposite preference shrinks it. Steps are clipped at lr * 0.05.
    adv = torch.tensor([1.0, 1.0, -1.0, -1.0])
    better = torch.log(torch.tensor([2.0, 2.0, 0.5, 0.5]))
    worse = torch.log(torch.tensor([0.5, 0.5, 2.0, 2.0]))
    lb = clipped_surrogate_loss(better, torch.zeros(4), adv, 0.2).item()
    lw = clipped_surrogate_loss(worse, torch.zeros(4), adv, 0.2).item()
    assert lb < 0 < lw
    assert alpha_step(0.5, lb, 0.005, 0.05) > 0.5 > alpha_step(0.5, lw, 0.005, 0.05)
    assert alpha_step(0.5, -100.0, 0.005, 0.05) == pytest.approx(0.5 + 0.005 * 0.05)


def test_the_truncated_gaussian_never_leaves_the_bounds():
    cfg = AgentConfig(algorithm='eipo', eipo=EipoConfig(num_envs=4),
                      intrinsic=IntrinsicConfig(hidden=(8, 8)))
    lrn = EipoLearner(3, 2, cfg, torch.Generator().manual_seed(0))
    with torch.no_grad():
        lrn.policies['mixed'].log_std.fill_(2.0)      # std 7.4: most samples fall outside
    high = np.array([1.0, 0.4], np.float32)
    _, action, _ = lrn.act(np.random.default_rng(0).normal(size=(2000, 3)))
    bounded = to_bounds(action.numpy(), high)
    assert (np.abs(action.numpy()) > high).any()                 # the sample does leave them
    assert (np.abs(bounded) <= high).all()
    assert (bounded == high).any() and (bounded == -high).any()


def _trained_learner(seed=0, switch_rule='raw', spy=None):
    """An EIPO learner after two updates on random rollouts (alpha, stage, normalisers moved)."""
    from dexr_ros.core.eipo import Rollout
    cfg = AgentConfig(algorithm='eipo', eipo=EipoConfig(num_envs=2, num_steps=8, epochs=2,
                                                        minibatch=8, switch_rule=switch_rule),
                      intrinsic=IntrinsicConfig(hidden=(8, 8)))
    lrn = EipoLearner(3, 2, cfg, torch.Generator().manual_seed(seed))
    if spy is not None:
        switch = lrn._switch
        lrn._switch = lambda up, um: (spy.append((up, um)), switch(up, um))
    rng = np.random.default_rng(seed)
    for _ in range(2):
        raw = rng.normal(size=(8, 2, 3))
        obs, action, logp = zip(*(lrn.act(r) for r in raw))
        lrn.update(Rollout(obs=torch.stack(obs), raw_obs=torch.as_tensor(raw, dtype=torch.float32),
                           action=torch.stack(action), env_action=torch.stack(action).clamp(-1, 1),
                           logp=torch.stack(logp),
                           reward=torch.as_tensor(rng.normal(size=(8, 2)), dtype=torch.float32),
                           done=torch.zeros(8, 2),
                           next_raw_obs=torch.as_tensor(rng.normal(size=(8, 2, 3)),
                                                        dtype=torch.float32),
                           last_obs=lrn.normalise(rng.normal(size=(2, 3)))))
    return lrn, cfg


def test_the_stage_switch_compares_raw_or_normalised_objective_means():
    """'raw' (ours) compares U+/U- means; 'normalised' (the official code) their means after
    normalising, which are 0 up to rounding."""
    raw, normalised = [], []
    _trained_learner(switch_rule='raw', spy=raw)
    _trained_learner(switch_rule='normalised', spy=normalised)
    assert len(raw) == len(normalised) == 2
    assert max(abs(u) for pair in raw for u in pair) > 1e-3
    assert max(abs(u) for pair in normalised for u in pair) < 1e-5
    with pytest.raises(ValueError, match='switch_rule'):
        EipoConfig(switch_rule='official').validate()


def test_an_actor_loaded_from_the_learner_samples_what_the_learner_would():
    """What the weights topic carries (EipoActor) is enough to act exactly as the learner."""
    from dexr_ros.core.eipo import EipoActor
    lrn, cfg = _trained_learner()
    actor = EipoActor(3, 2, cfg.eipo.hidden).load_from(lrn)
    assert actor.acting == lrn.acting
    obs = np.random.default_rng(1).normal(size=3).astype(np.float32)
    lrn.generator = torch.Generator().manual_seed(5)
    _, expected, _ = lrn.act(obs[None])
    got = actor.sample(obs, torch.Generator().manual_seed(5))
    np.testing.assert_allclose(got, expected.numpy()[0], rtol=1e-5, atol=1e-6)


def test_a_learner_state_round_trips_through_its_state_dict():
    lrn, cfg = _trained_learner(seed=0)
    other = EipoLearner(3, 2, cfg, torch.Generator().manual_seed(9))
    other.load_state_dict(lrn.state_dict())
    a, b = lrn.state_dict(), other.state_dict()
    assert (a['alpha'], a['max_stage'], a['updates']) == (b['alpha'], b['max_stage'],
                                                          b['updates'])
    for group in ('policies', 'values', 'intrinsic'):
        for k, v in a[group].items():
            torch.testing.assert_close(b[group][k], v)
    assert a['opt']['state'].keys() == b['opt']['state'].keys()
    for k, st in a['opt']['state'].items():
        torch.testing.assert_close(b['opt']['state'][k]['exp_avg_sq'], st['exp_avg_sq'])
    np.testing.assert_array_equal(other.ext_norm.ret, lrn.ext_norm.ret)
    assert other.obs_rms.count == lrn.obs_rms.count and lrn.obs_rms.count > 1


class Reach(gym.Env):
    """A point on a line; reward -|x| each step, 20 steps: push toward 0."""
    observation_space = gym.spaces.Box(-5.0, 5.0, (1,), np.float32)
    action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        self.x, self.t = float(self.np_random.uniform(-3, 3)), 0
        return np.array([self.x], np.float32), {}

    def step(self, action):
        self.x = float(np.clip(self.x + 0.5 * float(action[0]), -5, 5))
        self.t += 1
        return np.array([self.x], np.float32), -abs(self.x), False, self.t >= 20, {}


def tiny_cfg(algorithm='eipo', steps=8192):
    return RunConfig(task='Hopper', steps=steps, seed=0, eval_every=0, eval_episodes=10,
                     threads=1,
                     agent=AgentConfig(algorithm=algorithm,
                                       eipo=EipoConfig(num_envs=8, num_steps=32, epochs=4),
                                       intrinsic=IntrinsicConfig(hidden=(16, 16))))


def random_return(episodes=10):
    env, rng, total = Reach(), np.random.default_rng(0), 0.0
    for i in range(episodes):
        env.reset(seed=10_000 + i)
        done = False
        while not done:
            _, r, term, trunc, _ = env.step(rng.uniform(-1, 1, 1))
            total += r
            done = term or trunc
    return total / episodes


@pytest.mark.parametrize('use_intrinsic', [False, True])
def test_ppo_and_eipo_beat_a_random_policy_on_a_tiny_task(tmp_path, use_intrinsic):
    summary = EipoTrainer(tiny_cfg(), tmp_path, progress=False, tensorboard=False,
                          make_env=Reach, use_intrinsic=use_intrinsic).train()
    learned, rand = summary['final_eval']['mean_return'], random_return()
    assert learned > 0.35 * rand, (learned, rand)   # returns are negative: a third of the cost


def test_train_cli_runs_eipo_and_names_what_does_not_apply(tmp_path):
    out = tmp_path / 'run'
    cmd = [sys.executable, '-m', 'dexr_ros.train', '--task', 'PointMaze-MediumUMaze',
           '--algorithm', 'eipo', '--steps', '1100', '--eval-every', '1024',
           '--eval-episodes', '1', '--threads', '1', '--truncation-p', '0.5', '--no-progress',
           '--out', str(out)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert 'eipo has no truncation schedule; --truncation-p ignored' in proc.stderr
    assert (out / 'checkpoint.pt').is_file() and (out / 'train.csv').is_file()
    from dexr_ros.records.checkpoints import load_checkpoint
    ckpt = load_checkpoint(out / 'checkpoint.pt')
    assert ckpt['learner']['impl'] == 'eipo' and ckpt['env_steps'] >= 1100
    assert ckpt['trainer'] == 'eipo' and ckpt['counters']['received'] == ckpt['env_steps']
    import numpy as np
    xy = np.load(out / 'visits.npz')['xy']       # the collected data's coverage (Fig. 4a)
    assert xy.shape == (ckpt['env_steps'], 2) and np.abs(xy).max() < 4
    proc = subprocess.run(cmd[:-1] + [str(tmp_path / 'r2'), '--seeds', '0', '1'],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and 'eipo trains one run at a time' in proc.stderr
