"""stable-baselines3's TD3 trained with our TD3 hyperparameters and evaluated with our protocol:
the peer that our td3 is checked against (docs/results.md, the TD3 sanity check).

    python -m dexr_ros.experiments run config/experiments/evidence.yaml   # algorithm sb3_td3

The run directory has what ours has for the figures: config.yaml, evaluations.csv (the same
deterministic rollouts of core.evaluation, seeds eval_seed(seed) + i) and episodes.csv. SB3 is an
optional dependency: pip install -r tools/requirements-bench.txt.
"""
import numpy as np
import torch

from ..core.config import to_dict
from ..core.evaluation import eval_seed, evaluate
from ..core.replay import replay_capacity
from ..core.tasks import make_task
from ..records.runio import RunDirectory


class _Sb3Agent:
    """What core.evaluation needs: act() and q_value(), on SB3's actor and twin critic."""

    def __init__(self, model):
        self.model = model

    def act(self, obs):
        return self.model.predict(obs, deterministic=True)[0]

    @torch.no_grad()
    def q_value(self, obs, action):
        pol = self.model.policy
        obs_t = torch.as_tensor(obs, dtype=torch.float32)
        act_t = pol.scale_action(np.asarray(action)) if hasattr(pol, 'scale_action') else action
        qs = pol.critic(obs_t, torch.as_tensor(act_t, dtype=torch.float32))
        return torch.min(torch.cat(qs, dim=1), dim=1).values


def train_sb3_td3(cfg, out):
    """Train SB3 TD3 on cfg.task for cfg.steps with A.4.1's hyperparameters; returns a summary
    like Trainer.train()'s."""
    from stable_baselines3 import TD3
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.noise import NormalActionNoise
    if cfg.threads > 0:
        torch.set_num_threads(cfg.threads)
    td3 = cfg.agent.td3
    env, eval_env = make_task(cfg.task), make_task(cfg.task)
    act_dim = env.action_space.shape[0]
    high = env.action_space.high.astype(np.float32)
    run = RunDirectory(out, {**to_dict(cfg), 'peer': 'stable-baselines3 TD3'}, tensorboard=False)
    model = TD3('MlpPolicy', env, learning_rate=td3.lr, buffer_size=replay_capacity(cfg.steps),
                learning_starts=cfg.start_steps, batch_size=td3.batch_size, tau=td3.tau,
                gamma=td3.gamma, train_freq=1, gradient_steps=1, policy_delay=td3.policy_delay,
                target_policy_noise=td3.policy_noise, target_noise_clip=td3.noise_clip,
                action_noise=NormalActionNoise(np.zeros(act_dim), td3.expl_noise * high),
                policy_kwargs={'net_arch': list(td3.hidden)}, device='cpu', seed=cfg.seed,
                verbose=0)
    agent, state = _Sb3Agent(model), {'episodes': 0, 'last': None}

    class Protocol(BaseCallback):
        def _on_step(self):
            t = self.num_timesteps
            for done, info in zip(self.locals['dones'], self.locals['infos']):
                if done and 'episode' in info:
                    state['episodes'] += 1
                    run.log('episodes', {'env_steps': t, 'episode': state['episodes'],
                                         'return': info['episode']['r'],
                                         'length': info['episode']['l']}, t)
            if cfg.eval_every and t % cfg.eval_every == 0:
                res = evaluate(eval_env, agent, cfg.eval_episodes, td3.gamma,
                               seed=eval_seed(cfg.seed))
                row = {'env_steps': t, 'updates': max(0, t - cfg.start_steps), **res,
                       'success_rate': float('nan')}
                run.log('evaluations', row, t)
                state['last'] = row
            return True

    model.learn(total_timesteps=cfg.steps, callback=Protocol())
    run.close()
    return {'env_steps': cfg.steps, 'episodes': state['episodes'],
            'final_eval': state['last'] or {}}
