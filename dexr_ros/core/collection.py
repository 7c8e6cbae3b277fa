"""How an actor picks each action: the one collection code path of the runner and policy node.

Per step: the PhaseSelector says which policy acts (Algorithm 1); before `start_steps` the
action is uniformly random (official TD3's warm-up), after it the acting policy's
deterministic action plus Gaussian noise of `expl_noise` x max_action, clipped to the bounds.
ActingPolicy does it for one actor with its own actor modules (the policy node);
PopulationActing for K members at once, the deterministic actions from one batched pass.
"""
import numpy as np
import torch

from .config import ActorLossConfig
from .spec import PHASE_AGENT, spec_of
from .networks import Actor
from .truncation import PhaseSelector


def make_actors(algorithm, obs_dim, act_dim, max_action, hidden, remedies=ActorLossConfig()):
    """The actor networks an algorithm acts with, by name (what the weights topic carries);
    remedies: the run's ActorLossConfig, for the actors it gives a LayerNorm trunk."""
    return {name: Actor(obs_dim, act_dim, hidden, max_action, remedies.layer_norm_on(name))
            for name in spec_of(algorithm).agents}


class _Exploration:
    """One actor's warm-up and collection noise, from its own generator."""

    def __init__(self, max_action, expl_noise, start_steps, rng):
        self.max_action = np.asarray(max_action, dtype=np.float32)
        self.expl_noise = float(expl_noise)
        self.start_steps = int(start_steps)
        self.rng = rng
        self.steps = 0            # actions taken so far (the warm-up counts these)

    def state_dict(self):
        return {'steps': self.steps, 'rng': self.rng.bit_generator.state}

    def load_state_dict(self, state):
        self.steps = int(state['steps'])
        self.rng.bit_generator.state = state['rng']

    def warming_up(self):
        return self.steps < self.start_steps

    def action(self, deterministic):
        """The action to take, given the acting policy's deterministic one (None in warm-up)."""
        self.steps += 1
        if self.steps <= self.start_steps:
            action = self.rng.uniform(-self.max_action, self.max_action)
        else:
            action = deterministic
            if self.expl_noise > 0.0:
                action = action + self.rng.normal(0.0, self.expl_noise * self.max_action)
            action = np.clip(action, -self.max_action, self.max_action)
        return action.astype(np.float32)


class ActingPolicy(_Exploration):
    def __init__(self, algorithm, actors, schedule, max_action, expl_noise=0.1, start_steps=0,
                 seed=0):
        super().__init__(max_action, expl_noise, start_steps, np.random.default_rng(seed + 1))
        self.actors = actors
        self.selector = PhaseSelector(algorithm, schedule, seed=seed)

    @property
    def schedule(self):
        return self.selector.schedule

    def begin_episode(self):
        self.selector.begin_episode()

    def actor_for_phase(self, phase):
        return self.actors.get(PHASE_AGENT[phase]) or next(iter(self.actors.values()))

    def step(self, obs):
        """(action, phase) for the next step of the current episode."""
        phase = self.selector.next_phase()
        det = None
        if not self.warming_up():
            with torch.no_grad():
                det = self.actor_for_phase(phase)(
                    torch.as_tensor(obs, dtype=torch.float32).unsqueeze(0))[0].numpy()
        return self.action(det), phase


class PopulationActing:
    """K members' phase selectors and exploration, acting through one PopulationLearner.

    selector_rngs and noise_rngs: one numpy Generator per member (its own streams).
    """

    def __init__(self, learner, schedules, max_action, expl_noise, start_steps, selector_rngs,
                 noise_rngs):
        self.learner = learner
        algorithm = learner.cfg.algorithm
        self.selectors = [PhaseSelector(algorithm, s, rng=r)
                          for s, r in zip(schedules, selector_rngs)]
        self.explore = [_Exploration(max_action, expl_noise, start_steps, r) for r in noise_rngs]
        names = learner.names
        self.agent_of_phase = {ph: names.index(a) if a in names else 0
                               for ph, a in PHASE_AGENT.items()}

    def begin_episode(self, k):
        self.selectors[k].begin_episode()

    def step(self, obs, run_step):
        """(actions [K, act], phases [K]) for the next step (the run's `run_step`-th, from 0)
        of every member."""
        for s in self.selectors:
            s.schedule.advance(run_step)
        phases = np.array([s.next_phase() for s in self.selectors], np.uint8)
        det = [None] * len(self.selectors)
        if not self.explore[0].warming_up():
            det = self.learner.act(obs, [self.agent_of_phase[int(p)] for p in phases])
        return np.stack([e.action(d) for e, d in zip(self.explore, det)]), phases
