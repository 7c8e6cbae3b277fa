"""Which agents each algorithm has, which reward each learns from, and the learner step."""
import torch

from .config import ActorLossConfig, validated_beta
from .intrinsic import make_intrinsic
from .spec import spec_of
from .td3 import TD3Agent


class Learner:
    """The agents and the intrinsic model of one algorithm, and one gradient step on a batch.

    Both agents are trained on the same sampled batch (one sample, one intrinsic-reward pass);
    each still sees the whole shared buffer, as in Algorithm 1.
    """

    def __init__(self, obs_dim, act_dim, max_action, cfg):
        cfg.validate()
        self.cfg = cfg
        self.spec = spec_of(cfg.algorithm)
        self.beta = float(cfg.beta)
        plain = ActorLossConfig()
        self.agents = {name: TD3Agent(obs_dim, act_dim, max_action, cfg.td3,
                                      cfg.actor if cfg.actor.applies_to(name) else plain)
                       for name in self.spec.agents}
        self.intrinsic = (make_intrinsic(obs_dim, act_dim, cfg.intrinsic)
                          if self.spec.uses_intrinsic else None)
        self.updates = 0

    def set_beta(self, beta):
        self.beta = validated_beta(beta)

    def update(self, batch):
        """One gradient step of every agent and the intrinsic model; returns detached metrics."""
        metrics = {}
        if self.intrinsic is not None:
            # b(s, a, s') of the sampled batch, once, from the model before this step's update.
            bonus = self.intrinsic.reward(batch.obs, batch.action, batch.next_obs)
            metrics['intrinsic_reward'] = bonus.mean()
        for name, agent in self.agents.items():
            if name == 'ext':
                reward = batch.reward                              # Eq. 6: task reward only
            else:
                # Eq. 7: r + beta * b (times int_reward_scale, 1 in the paper)
                reward = self.cfg.int_reward_scale * (batch.reward + self.beta * bonus)
            for key, value in agent.update(batch, reward).items():
                metrics[f'{name}/{key}'] = value
        if self.intrinsic is not None:
            # A.1: the model trains every env step on 25% of the batch, so the reward does not
            # shrink too fast (Burda et al. 2018).
            n = max(1, int(round(self.cfg.intrinsic.batch_fraction * batch.obs.shape[0])))
            part = batch.head(n)
            metrics.update(self.intrinsic.update(part.obs, part.action, part.next_obs))
        self.updates += 1
        return metrics

    def state_dict(self):
        state = {'agents': {n: a.state_dict() for n, a in self.agents.items()},
                 'beta': self.beta, 'updates': self.updates}
        if self.intrinsic is not None:
            state['intrinsic'] = self.intrinsic.state_dict()
            state['intrinsic_opt'] = self.intrinsic.optimizer.state_dict()
        return state

    def load_state_dict(self, state):
        for name, agent in self.agents.items():
            agent.load_state_dict(state['agents'][name])
        if self.intrinsic is not None:
            self.intrinsic.load_state_dict(state['intrinsic'])
            self.intrinsic.optimizer.load_state_dict(state['intrinsic_opt'])
        self.beta = float(state['beta'])
        self.updates = int(state['updates'])

    def actors(self):
        """name -> actor module: what the policy side needs (and the weights topic carries)."""
        return {name: agent.actor for name, agent in self.agents.items()}



def make_learner(obs_dim, act_dim, max_action, cfg, precision='fp32'):
    """The learner cfg.impl names: 'fast' (stacked, the default), 'compiled' (fast, its
    gradients compiled) or 'reference' (plain); precision 'bf16' (fast and compiled) runs the
    matmuls in bf16 on fp32 masters."""
    if cfg.impl == 'reference':
        if precision != 'fp32':
            raise ValueError('the reference learner is fp32 only; use impl fast for bf16')
        return Learner(obs_dim, act_dim, max_action, cfg)
    from .fast_learner import FastLearner
    return FastLearner(obs_dim, act_dim, max_action, cfg, precision=precision)


class ReferenceAsPopulation:
    """The reference Learner behind the population interface with K = 1, so the runner can
    train the plain path (--impl reference) that the fast one is checked against. It draws
    from torch's global generator, seeded here."""

    members = 1

    def __init__(self, obs_dim, act_dim, max_action, cfg, seed):
        torch.manual_seed(seed)
        self.ref = Learner(obs_dim, act_dim, max_action, cfg)
        self.cfg, self.spec, self.names = cfg, self.ref.spec, list(self.ref.agents)

    @property
    def updates(self):
        return self.ref.updates

    @property
    def beta_values(self):
        return [self.ref.beta]

    def update(self, batch):
        metrics = self.ref.update(type(batch)(*(x[0] for x in batch)))
        return {key: torch.as_tensor(v).reshape(1) for key, v in metrics.items()}

    @torch.no_grad()
    def act(self, obs, agent_index):
        actor = self.ref.agents[self.names[agent_index[0]]].actor
        return actor(torch.as_tensor(obs, dtype=torch.float32)).numpy()

    @torch.no_grad()
    def q_value(self, obs, action, agent):
        agent = self.ref.agents[self.names[agent]]
        return agent.q_value(torch.as_tensor(obs[0]), torch.as_tensor(action[0]))[None]

    def member_state_dict(self, k):
        return self.ref.state_dict()
