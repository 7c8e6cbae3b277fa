"""impl 'compiled': the update's gradients as pure functions of the weights, compiled with
their backward passes.

torch.func.grad puts a loss's backward pass inside the traced function, so inductor fuses the
elementwise work of the forward and backward passes alike (a `.backward()` call is a graph
break: compiling the eager update left every backward pass eager, and it did not pay; see
docs/performance.md, issue 31). Two compiled pieces: what reads the weights as they are when
the update starts (the intrinsic reward, the Bellman targets, the critics' and the intrinsic
model's gradients, and their Adam steps), and the actors' gradients, Adam step and the
targets' polyak averaging, which read the critics after their step. Adam's arithmetic runs
in the graphs (optim.adam_step_, on the optimizers' own state) where impl fast calls torch's
fused Adam: inductor fuses it with the gradients' last kernels, and each eager step cost as
much in Optimizer.step's bookkeeping as in its kernel.

bf16: the fp32 masters are cast where they are used, inside the graph, so there are no bf16
copies to refresh after each optimizer step; the cast's backward gives fp32 gradients of bf16
precision, as LowPrecisionCopy.push_grads does in impl fast.
"""
import torch
from torch.func import functional_call, grad

from .actor_loss import actions
from .optim import adam_inputs, adam_step_, polyak_
from .stacked import stacked_forward


def _detached(module):
    return [p.detach() for p in module.parameters()]


def _leave_grads(module, grads):
    """The gradients on .grad, where impl fast's backward leaves them."""
    for p, g in zip(module.parameters(), grads):
        p.grad = g


class CompiledUpdate:
    """The update of a PopulationLearner (impl 'compiled'), called as its _eager_update is."""

    def __init__(self, learner, precision):
        self.learner = learner
        self.dtype = torch.bfloat16 if precision == 'bf16' else torch.float32
        self.critic_and_model_step = torch.compile(self._critic_and_model_step)
        self.actor_step = torch.compile(self._actor_step)
        if learner.intrinsic is not None and precision == 'bf16':
            learner.intrinsic.cast_inside(self.dtype)

    def __call__(self, batch, actor_step):
        lrn = self.learner
        n, k = lrn.n, lrn.members
        b, act_dim = batch.action.shape[1], batch.action.shape[2]
        metrics = {}
        model = lrn.intrinsic
        # Drawn eagerly, from the same streams and in the same order as impl fast's.
        noise = lrn.smoothing_noise((k, n, b, act_dim)).view(k * n, b, act_dim)
        # One graph for everything that reads the weights as they are at the start of the
        # update: the intrinsic reward, the critics' and the intrinsic model's steps.
        critic, intrinsic = self.critic_and_model_step(
            adam_inputs(lrn.critic_opt), _detached(lrn.actor_target),
            _detached(lrn.critic_target),
            adam_inputs(model.optimizer) if model is not None else None,
            batch.obs, batch.action, batch.next_obs, batch.not_done, batch.reward, noise)
        grads, critic_losses, q_mean, target_mean = critic
        _leave_grads(lrn.critic, grads)
        for i, name in enumerate(lrn.names):
            metrics[f'{name}/critic_loss'] = critic_losses[:, i]
            metrics[f'{name}/q'] = q_mean[:, i]
            metrics[f'{name}/target'] = target_mean[:, i]
        if model is not None:
            model_grads, metrics['intrinsic_loss'], metrics['intrinsic_reward'] = intrinsic
            _leave_grads(model, model_grads)

        if actor_step:
            grads, actor_losses = self.actor_step(
                adam_inputs(lrn.actor_opt), _detached(lrn.critic), _detached(lrn.actor_target),
                _detached(lrn.critic_target), batch.obs)
            _leave_grads(lrn.actor, grads)
            lrn.after_actor_step()
            for i, name in enumerate(lrn.names):
                metrics[f'{name}/actor_loss'] = actor_losses[:, i]
        return metrics

    def _critic_and_model_step(self, critic_adam, actor_target, critic_target, model_adam,
                               obs, action, next_obs, not_done, reward, noise):
        """The critics' and the intrinsic model's Adam steps (their parameters and moments
        in place): ((critic gradients, losses, Q and target means), (the intrinsic model's
        gradients, losses, reward mean) or None)."""
        lrn, dtype = self.learner, self.dtype
        td3, n, k = lrn.cfg.td3, lrn.n, lrn.members
        b = action.shape[1]
        critic = critic_adam[0]
        model, model_out, bonus = lrn.intrinsic, None, None
        if model is not None:
            # Its weights as given (functional_call), not read off the module: the graph
            # steps these tensors in place, and reading the module's own Parameters too would
            # give it two aliases of each, one of them written.
            names = [name for name, _ in model.named_parameters()]
            weights = dict(zip(names, model_adam[0]))
            bonus = functional_call(model, weights, (obs, action, next_obs),
                                    {'rewards': True})                              # [K, B]
            m = lrn.model_batch(b)
            grads, losses = self._intrinsic_grads(weights, obs[:, :m], action[:, :m],
                                                  next_obs[:, :m])
            model_grads = [grads[name] for name in names]
            model_out = (model_grads, losses, bonus.mean(dim=1))
        rewards = lrn.agent_rewards(reward, bonus)                               # [K, n, B]
        noise = (noise * td3.policy_noise).clamp(-td3.noise_clip, td3.noise_clip)
        next_obs_per_agent = lrn.per_agent(next_obs)
        next_action = (lrn.max_action * torch.tanh(stacked_forward(
            lrn.actor_target, actor_target, next_obs_per_agent, dtype=dtype))
            + noise * lrn.max_action).clamp(-lrn.max_action, lrn.max_action)
        # Clipped double Q: each agent's two target critics see its own next action.
        x_next = torch.cat([next_obs_per_agent.repeat_interleave(2, dim=0),
                            next_action.repeat_interleave(2, dim=0)], dim=-1)
        tq = stacked_forward(lrn.critic_target, critic_target, x_next,
                             dtype=dtype).view(k, n, 2, b).min(dim=2).values
        # TD3's target for each agent's reward (Eq. 6 for ext, Eq. 7 for int):
        target = rewards + not_done.unsqueeze(1) * td3.gamma * tq                   # [K, n, B]
        x = lrn.per_agent(torch.cat([obs, action], dim=-1)).repeat_interleave(2, dim=0)

        def loss(params):
            q = stacked_forward(lrn.critic, params, x, dtype=dtype).view(k, n, 2, b)
            losses = (q - target.unsqueeze(2)).pow(2).mean(dim=3).sum(dim=2)       # [K, n]
            return losses.sum(), (losses.detach(), q.detach()[:, :, 0].mean(dim=2))

        grads, (losses, q_mean) = grad(loss, has_aux=True)(critic)
        adam_step_(grads, *critic_adam)
        if model is not None:
            adam_step_(model_grads, *model_adam)
        return (grads, losses, q_mean, target.mean(dim=2)), model_out

    def _actor_step(self, actor_adam, critic, actor_target, critic_target, obs):
        """Each actor ascends its own agent's Q1 (delayed policy updates; the critic's
        weights are constants here, so no gradient of theirs is computed), then both targets
        move toward their networks by tau (TD3's soft update): (gradients, losses)."""
        lrn, dtype = self.learner, self.dtype
        k, n, b = lrn.members, lrn.n, obs.shape[1]
        actor = actor_adam[0]
        obs_per_agent = lrn.per_agent(obs)

        def loss(params):
            u = stacked_forward(lrn.actor, params, obs_per_agent, dtype=dtype)   # pre-tanh
            a = actions(u, lrn.max_action, lrn.cfg.actor, lrn.remedy_on)
            xq = torch.cat([obs_per_agent, a], dim=-1)
            q1 = stacked_forward(lrn.critic, critic, xq, members=slice(0, 2 * k * n, 2),
                                 dtype=dtype)
            losses = lrn.actor_losses(q1.view(k, n, b), u.view(k, n, b, -1))
            return losses.sum(), losses.detach()

        grads, losses = grad(loss, has_aux=True)(actor)
        adam_step_(grads, *actor_adam)
        polyak_(critic_target, critic, actor_target, actor, lrn.cfg.td3.tau)
        return grads, losses

    def _intrinsic_grads(self, params, obs, action, next_obs):
        model = self.learner.intrinsic

        def loss(ps):
            losses = functional_call(model, ps, (obs, action, next_obs))          # [K]
            return losses.sum(), losses.detach()

        return grad(loss, has_aux=True)(params)
