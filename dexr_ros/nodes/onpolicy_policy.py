"""EIPO's actor node (the bringup starts this module for --algorithm eipo): it samples the
collecting policy (pi_E or pi_E+I, as the learner's weights say) and acts only with the
learner's current weights: an observation that would be acted on with stale ones is held until
the next version arrives (docs/eipo.md).
"""
import torch
from dexr_msgs.msg import Action

from ..core.config import ON_POLICY, EipoConfig
from ..core.eipo import EipoActor, OnPolicyActing, to_bounds
from .messages import to_f32
from .params import int_param
from .policy import ACTOR_SEED_STRIDE, ActorNodeBase
from .spin import run_node


class OnPolicyPolicyNode(ActorNodeBase):
    ALGORITHMS = ON_POLICY
    DEFAULT_HIDDEN = EipoConfig().hidden       # A.4.2: (64, 64)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        rollout_steps = int_param(self, 'rollout_steps', EipoConfig().num_steps, 'actions per '
                                  "weights version: this actor's share of the learner's "
                                  'rollout (A.4.2: 32)', 1)
        torch.manual_seed(self.seed)
        self.actors = {'eipo': EipoActor(self.obs_dim, self.act_dim, self.hidden)}
        self.onpolicy = OnPolicyActing(self.actors['eipo'], rollout_steps,
                                       self.seed + ACTOR_SEED_STRIDE * self.actor_id)
        self.held = None
        self.start_topics(lambda: {
            'actor id': self.actor_id, 'weights version': self.version,
            'actions': self.onpolicy.steps, 'actions with this version': self.onpolicy.acted,
            'holding an observation for new weights': self.held is not None})
        self.get_logger().info(f'policy {self.actor_id}: eipo on {self.task}, '
                               f'{rollout_steps} actions per weights version')

    def act(self, msg, key, obs):
        if not self.onpolicy.ready(self.version):
            self.held = msg     # answered as soon as the next weights version arrives
            return
        self.held = None
        sample = self.onpolicy.step(obs)
        phase = Action.PHASE_INT if self.actors['eipo'].acting == 'mixed' else Action.PHASE_EXT
        out = self.answer(msg, key, to_bounds(sample, self.max_action), phase)
        out.sample = to_f32(sample)
        self.action_pub.publish(out)

    def weights_loaded(self, msg):
        self.onpolicy.new_version()
        if self.held is not None:
            self.on_observation(self.held)


def main(args=None):
    torch.set_num_threads(1)
    return run_node(OnPolicyPolicyNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
