"""The fast learner: the reference Learner's arithmetic with every agent's networks stacked.

dexr's four critics (ext q1, q2, int q1, q2) and their targets are one 4-member StackedMLP, its
two actors one 2-member stack, so a learner step is a few batched matmuls instead of dozens of
small ones, with one fused Adam per network kind. It is a population of one
(population.PopulationLearner with K = 1) behind the single-run interface the learner node
and the reference Learner share: [B, ...] batches, scalar metrics, reference-format actors.
Tests check the parameters after N updates against algorithms.Learner.
"""
import torch

from .networks import Actor
from .population import PopulationLearner


class AgentView:
    """What evaluation and acting need of one agent: act() and q_value(), on the stacks."""

    def __init__(self, learner, index):
        self.learner, self.index = learner, index

    @property
    def actor(self):
        return self.learner.actors()[self.learner.names[self.index]]

    @torch.no_grad()
    def act(self, obs):
        """The deterministic action (collection noise is ActingPolicy's job)."""
        return self.actor(torch.as_tensor(obs, dtype=torch.float32).unsqueeze(0))[0].numpy()

    @torch.no_grad()
    def q_value(self, obs, action):
        return self.learner.q_value(torch.as_tensor(obs)[None],
                                    torch.as_tensor(action)[None], self.index)[0]


class FastLearner(PopulationLearner):
    def __init__(self, obs_dim, act_dim, max_action, cfg, generator=None, noise_generator=None,
                 precision='fp32'):
        super().__init__(obs_dim, act_dim, max_action, [cfg],
                         None if generator is None else [generator],
                         None if noise_generator is None else [noise_generator], precision)
        # Reference-format actors for acting and the weights topic, refreshed when read after
        # an actor step: a refresh per actor step (12 transposed copies, 135k floats for dexr)
        # cost ~7% of a td3 update, and the learner node reads them every weights_every.
        self.actor_modules = {name: Actor(obs_dim, act_dim, self.cfg.td3.hidden, max_action,
                                          self.cfg.actor.layer_norm_on(name))
                              for name in self.names}
        self._sync_actor_modules()
        self.agents = {name: AgentView(self, i) for i, name in enumerate(self.names)}

    @property
    def beta(self):
        return self.beta_values[0]

    def actors(self):
        if self._actors_stale:
            self._sync_actor_modules()
        return self.actor_modules

    def _sync_actor_modules(self):
        for i, name in enumerate(self.names):
            self.actor.export_member(i, self.actor_modules[name].net)
        self._actors_stale = False

    def after_actor_step(self):
        self._actors_stale = True

    def update(self, batch):
        """One step on a [B, ...] batch; scalar metrics."""
        metrics = super().update(type(batch)(*(x.unsqueeze(0) for x in batch)))
        return {key: value[0] for key, value in metrics.items()}

    # --- checkpoints and comparison with the reference ---------------------------------------
    def state_dict(self):
        return self.member_state_dict(0)

    def load_state_dict(self, state):
        for key in ('actor', 'critic', 'actor_target', 'critic_target', 'actor_opt',
                    'critic_opt'):
            getattr(self, key).load_state_dict(state[key])
        if self.intrinsic is not None:
            self.intrinsic.load_state_dict(state['intrinsic'])
            self.intrinsic.optimizer.load_state_dict(state['intrinsic_opt'])
            if self.intrinsic.low is not None:     # its bf16 copies: a resumed bf16 run
                for copy in self.intrinsic.low.values():
                    copy.refresh()
        self.set_beta(state['beta'])
        self.updates = int(state['updates'])
        if self.low is not None:
            for copy in self.low.values():
                copy.refresh()
        self._sync_actor_modules()

    @torch.no_grad()
    def load_reference(self, ref):
        """Start from a reference Learner's exact parameters (for equivalence tests)."""
        agents = [ref.agents[name] for name in self.names]
        self.actor.load_members([a.actor.net for a in agents])
        self.critic.load_members([q for a in agents for q in (a.critic.q1, a.critic.q2)])
        self.actor_target.load_members([a.actor_target.net for a in agents])
        self.critic_target.load_members([q for a in agents
                                         for q in (a.critic_target.q1, a.critic_target.q2)])
        if self.intrinsic is not None:
            self.intrinsic.load_state_dict(ref.intrinsic.state_dict())
        self._sync_actor_modules()
