"""How an actor picks each action: the one collection code path of the runner and policy node.

Per step: the PhaseSelector says which policy acts (Algorithm 1); before `start_steps` the
action is uniformly random (official TD3's warm-up), after it the acting policy's
deterministic action plus Gaussian noise of `expl_noise` x max_action, clipped to the bounds.
"""
import numpy as np
import torch

from .algorithms import PHASE_AGENT, spec_of
from .networks import Actor
from .truncation import PhaseSelector


def make_actors(algorithm, obs_dim, act_dim, max_action, hidden):
    """The actor networks an algorithm acts with, by name (what the weights topic carries)."""
    return {name: Actor(obs_dim, act_dim, hidden, max_action)
            for name in spec_of(algorithm).agents}


class ActingPolicy:
    def __init__(self, algorithm, actors, schedule, max_action, expl_noise=0.1, start_steps=0,
                 seed=0):
        self.actors = actors
        self.selector = PhaseSelector(algorithm, schedule, seed=seed)
        self.max_action = np.asarray(max_action, dtype=np.float32)
        self.expl_noise = float(expl_noise)
        self.start_steps = int(start_steps)
        self.rng = np.random.default_rng(seed + 1)
        self.steps = 0            # actions taken so far (the warm-up counts these)

    @property
    def schedule(self):
        return self.selector.schedule

    def begin_episode(self):
        self.selector.begin_episode()

    def end_episode(self):
        self.selector.end_episode()

    def actor_for_phase(self, phase):
        return self.actors.get(PHASE_AGENT[phase]) or next(iter(self.actors.values()))

    def step(self, obs):
        """(action, phase) for the next step of the current episode."""
        phase = self.selector.next_phase()
        self.steps += 1
        if self.steps <= self.start_steps:
            action = self.rng.uniform(-self.max_action, self.max_action)
        else:
            with torch.no_grad():
                action = self.actor_for_phase(phase)(
                    torch.as_tensor(obs, dtype=torch.float32).unsqueeze(0))[0].numpy()
            if self.expl_noise > 0.0:
                action = action + self.rng.normal(0.0, self.expl_noise * self.max_action)
            action = np.clip(action, -self.max_action, self.max_action)
        return action.astype(np.float32), phase
