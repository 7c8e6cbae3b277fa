"""The actor remedies of issue 46 (core/actor_loss.py): each one's loss and gradient against a
hand computation, in the reference, fast and compiled learners; with every remedy off the
update is TD3's own, bit for bit; 'int' only leaves ext's actor as TD3 moves it."""
import copy

import numpy as np
import pytest
import torch

from dexr_ros.core.actor_loss import InvertingTanh, actor_losses
from dexr_ros.core.algorithms import Learner
from dexr_ros.core.config import ActorLossConfig, AgentConfig, IntrinsicConfig, TD3Config
from dexr_ros.core.fast_learner import FastLearner
from dexr_ros.core.options import config_from_params
from dexr_ros.core.population import has_cxx_compiler
from dexr_ros.core.replay import Batch

OBS, ACT, B = 4, 2, 16
MAX = np.array([1.0, 0.5], np.float32)
REMEDIES = {
    'penalty': ActorLossConfig(preact_penalty=0.3),
    'qnorm': ActorLossConfig(q_term='normalised'),
    'qnorm+penalty': ActorLossConfig(q_term='normalised', preact_penalty=0.3),
    'invgrad': ActorLossConfig(bounds='inverting'),
    'layernorm': ActorLossConfig(trunk='layernorm'),
}


def hand_loss(q1, u, cfg):
    """The remedies' loss as written in their sources, one actor: q1 [B], u [B, act]."""
    loss = -q1.mean()
    if cfg.q_term == 'normalised':          # TD3+BC: lambda = 1 / mean|Q|, detached
        loss = loss / q1.detach().abs().mean()
    return loss + cfg.preact_penalty * (u ** 2).sum(dim=1).mean()   # rlkit's pre-activation


def test_each_loss_is_its_hand_computation_and_its_gradient_too():
    g = torch.Generator().manual_seed(0)
    u = (torch.randn(B, ACT, generator=g) * 3).requires_grad_(True)
    w = torch.randn(ACT, generator=g)
    for name, cfg in REMEDIES.items():
        if cfg.bounds != 'tanh':
            continue
        q1 = (torch.tanh(u) * w).sum(dim=1) * 50.0 + 7.0
        mine = actor_losses(q1, u, cfg)
        (grad_mine,) = torch.autograd.grad(mine, u, retain_graph=True)
        hand = hand_loss(q1, u, cfg)
        (grad_hand,) = torch.autograd.grad(hand, u)
        torch.testing.assert_close(mine, hand, rtol=1e-6, atol=1e-6, msg=name)
        torch.testing.assert_close(grad_mine, grad_hand, rtol=1e-6, atol=1e-7, msg=name)
    # And the penalty's gradient by hand: 2 lambda u / B on top of the Q term's.
    q1 = (torch.tanh(u) * w).sum(dim=1)
    (plain,) = torch.autograd.grad(actor_losses(q1, u, ActorLossConfig()), u, retain_graph=True)
    (pen,) = torch.autograd.grad(actor_losses(q1, u, REMEDIES['penalty']), u)
    torch.testing.assert_close(pen - plain, 2 * 0.3 * u.detach() / B)


def test_inverting_gradients_scale_by_the_room_left_in_the_direction_of_the_step():
    """Hausknecht & Stone: up-steps scaled by (max - a) / (2 max), down-steps by (a + max) /
    (2 max), times the straight-through slope max: a saturated unit pushed outward gets no
    gradient, pushed back nearly its whole."""
    max_action = torch.tensor([1.0, 0.5])
    u = torch.tensor([[8.0, 0.0], [8.0, -8.0], [-0.5, 0.3]], requires_grad=True)
    grad_a = torch.tensor([[-1.0, 2.0], [1.0, -3.0], [0.5, -0.25]])   # dL/da
    a = InvertingTanh.apply(u, max_action)
    (du,) = torch.autograd.grad(a, u, grad_a)
    a = a.detach()
    up = grad_a < 0
    hand = torch.where(up, grad_a * (max_action - a) / 2, grad_a * (a + max_action) / 2)
    torch.testing.assert_close(du, hand)
    assert du[0, 0].abs() < 1e-6          # saturated at +max, pushed further up: nothing
    assert du[1, 0] == pytest.approx(1.0 * (1.0 + 1.0) / 2, abs=1e-6)   # pulled back: all
    torch.testing.assert_close(a, max_action * torch.tanh(u.detach()))  # forward unchanged


def _cfg(algorithm='dexr', actor=ActorLossConfig(), impl='fast'):
    return AgentConfig(algorithm=algorithm, beta=5.0, impl=impl, actor=actor,
                       td3=TD3Config(hidden=(16, 16), batch_size=B, policy_delay=1),
                       intrinsic=IntrinsicConfig(hidden=(16, 16)))


def _batch(seed=1):
    g = torch.Generator().manual_seed(seed)
    return Batch(torch.randn(B, OBS, generator=g) * 3, torch.rand(B, ACT, generator=g) * 2 - 1,
                 torch.rand(B, generator=g), torch.randn(B, OBS, generator=g),
                 torch.ones(B), torch.zeros(B, dtype=torch.int64))


def _expected_actor_grads(learner, batch, name, cfg):
    """The actor's gradient by hand_loss from the learner's critic as it is after its critic
    step (TD3's order), on a copy of its actor."""
    agent = learner.agents[name]
    actor = copy.deepcopy(agent.actor)
    u = actor.net(batch.obs)
    a = actor.max_action * torch.tanh(u)
    if cfg.bounds == 'inverting':
        a = InvertingTanh.apply(u, actor.max_action)
    q1 = agent.critic.q1_only(batch.obs, a)
    hand_loss(q1, u, cfg).backward()
    return [p.grad for p in actor.net.parameters()]


@pytest.mark.parametrize('remedy', sorted(REMEDIES))
def test_the_reference_learner_steps_its_actors_along_the_hand_gradient(remedy):
    cfg = REMEDIES[remedy]
    torch.manual_seed(0)
    ref = Learner(OBS, ACT, MAX, _cfg(actor=cfg))
    batch = _batch()
    critics_after = copy.deepcopy(ref)

    # The critic step first (what the actor step reads), then compare the actor's gradient.
    torch.manual_seed(5)
    ref.update(batch)
    torch.manual_seed(5)
    critics_after_update(critics_after, batch)
    for name in ('ext', 'int'):
        expected = _expected_actor_grads(critics_after, batch, name, cfg)
        got = [p.grad for p in ref.agents[name].actor.net.parameters()]
        for e, g in zip(expected, got):
            torch.testing.assert_close(g, e, rtol=1e-5, atol=1e-7)


def critics_after_update(learner, batch):
    """Only the critic steps of learner.update (same draws of the smoothing noise)."""
    bonus = learner.intrinsic.reward(batch.obs, batch.action, batch.next_obs)
    for name, agent in learner.agents.items():
        reward = batch.reward if name == 'ext' else batch.reward + learner.beta * bonus
        cfg = agent.cfg
        with torch.no_grad():
            noise = (torch.randn_like(batch.action) * cfg.policy_noise).clamp(
                -cfg.noise_clip, cfg.noise_clip) * agent.max_action
            nxt = (agent.actor_target(batch.next_obs) + noise).clamp(-agent.max_action,
                                                                     agent.max_action)
            tq1, tq2 = agent.critic_target(batch.next_obs, nxt)
            target = reward + batch.not_done * cfg.gamma * torch.min(tq1, tq2)
        q1, q2 = agent.critic(batch.obs, batch.action)
        loss = ((q1 - target) ** 2).mean() + ((q2 - target) ** 2).mean()
        agent.critic_opt.zero_grad()
        loss.backward()
        agent.critic_opt.step()


def _actor_params(learner, name):
    if isinstance(learner, Learner):
        return [p.detach() for p in learner.agents[name].actor.net.parameters()]
    return [p.detach() for p in learner.actors()[name].net.parameters()]


def _train(learner, n=6):
    torch.manual_seed(5)
    for i in range(n):
        learner.update(_batch(i))
    return learner


@pytest.mark.parametrize('remedy', sorted(REMEDIES))
def test_the_fast_learner_computes_what_the_reference_does_with_each_remedy(remedy):
    cfg = _cfg(actor=REMEDIES[remedy])
    torch.manual_seed(0)
    ref = Learner(OBS, ACT, MAX, cfg)
    fast = FastLearner(OBS, ACT, MAX, cfg)
    fast.load_reference(ref)
    _train(ref), _train(fast)
    for name in ('ext', 'int'):
        for a, b in zip(_actor_params(ref, name), _actor_params(fast, name)):
            torch.testing.assert_close(b, a, rtol=1e-5, atol=1e-5)
    # and it is not TD3's own update: the remedy moved the actors elsewhere
    plain = FastLearner(OBS, ACT, MAX, _cfg())
    plain.load_reference(ref_copy_at_start(cfg))
    _train(plain)
    moved = max((a - b).abs().max().item() for a, b in zip(_actor_params(plain, 'int'),
                                                            _actor_params(fast, 'int')))
    assert moved > 1e-4


def ref_copy_at_start(cfg):
    torch.manual_seed(0)
    return Learner(OBS, ACT, MAX, cfg)


def test_with_every_remedy_off_the_update_is_td3s_own_bit_for_bit():
    """The reference actor step against TD3's loss written out (-Q1(s, actor(s)).mean()):
    the same parameters exactly, not to a tolerance."""
    torch.manual_seed(0)
    ref = Learner(OBS, ACT, MAX, _cfg())
    twin = copy.deepcopy(ref)
    torch.manual_seed(5)
    ref.update(_batch())
    torch.manual_seed(5)
    critics_after_update(twin, _batch())
    for name, agent in twin.agents.items():
        loss = -agent.critic.q1_only(_batch().obs, agent.actor(_batch().obs)).mean()
        agent.actor_opt.zero_grad()
        loss.backward()
        agent.actor_opt.step()
        for a, b in zip(_actor_params(ref, name), _actor_params(twin, name)):
            assert torch.equal(a, b), name


def test_int_only_leaves_ext_as_td3_moves_it():
    cfg = ActorLossConfig(preact_penalty=0.3, bounds='inverting', agents='int')
    start = ref_copy_at_start(_cfg())
    plain, remedied = FastLearner(OBS, ACT, MAX, _cfg()), FastLearner(OBS, ACT, MAX,
                                                                      _cfg(actor=cfg))
    plain.load_reference(start)
    remedied.load_reference(start)
    _train(plain), _train(remedied)
    for a, b in zip(_actor_params(plain, 'ext'), _actor_params(remedied, 'ext')):
        torch.testing.assert_close(a, b, rtol=0, atol=1e-6)
    assert max((a - b).abs().max().item() for a, b in zip(
        _actor_params(plain, 'int'), _actor_params(remedied, 'int'))) > 1e-4
    # the reference agrees on which actor gets it
    ref = ref_copy_at_start(_cfg(actor=cfg))
    assert ref.agents['ext'].actor_loss == ActorLossConfig()
    assert ref.agents['int'].actor_loss == cfg


@pytest.mark.slow
def test_the_compiled_update_computes_what_the_fast_one_does_with_the_remedies():
    """Every remedy at once in impl compiled's graphs (td3: the smallest graph to compile, a
    cold compile costs about a minute on a 2-core host; the int-only mask is the same
    torch.where in both learners, tested eagerly above)."""
    if not has_cxx_compiler():
        pytest.skip("impl 'compiled' needs a C++ compiler")
    cfg = ActorLossConfig(q_term='normalised', preact_penalty=0.3, bounds='inverting',
                          trunk='layernorm')
    start = ref_copy_at_start(_cfg('td3', actor=cfg))
    fast = FastLearner(OBS, ACT, MAX, _cfg('td3', actor=cfg))
    comp = FastLearner(OBS, ACT, MAX, _cfg('td3', actor=cfg, impl='compiled'))
    fast.load_reference(start)
    comp.load_reference(start)
    _train(fast), _train(comp)
    for a, b in zip(_actor_params(fast, 'ext'), _actor_params(comp, 'ext')):
        torch.testing.assert_close(b, a, rtol=1e-5, atol=1e-5)


def test_bad_remedies_are_refused_with_a_reason_and_the_options_reach_the_learner_node():
    with pytest.raises(ValueError, match='preact_penalty'):
        ActorLossConfig(preact_penalty=-1.0).validate()
    with pytest.raises(ValueError, match='q_term'):
        ActorLossConfig(q_term='scaled').validate()
    with pytest.raises(ValueError, match='td3 has no int actor'):
        AgentConfig(algorithm='td3', actor=ActorLossConfig(preact_penalty=1.0,
                                                           agents='int')).validate()
    # the learner node builds its learner from its parameters (config_from_params)
    with pytest.raises(ValueError, match='trunk'):
        ActorLossConfig(trunk='batchnorm').validate()
    cfg = config_from_params({'actor_preact_penalty': 0.1, 'actor_q_term': 'normalised',
                              'actor_bounds': 'inverting', 'actor_remedy_on': 'int',
                              'actor_trunk': 'layernorm'})
    assert cfg.agent.actor == ActorLossConfig(0.1, 'normalised', 'inverting', 'int',
                                              'layernorm')
    assert cfg.agent.actor.label == 'qnorm-pen0.1-invgrad-ln-on-int'


def test_eipo_refuses_the_td3_remedies_and_a_label_counts_its_parts():
    with pytest.raises(ValueError, match='PPO-based'):
        AgentConfig(algorithm='eipo', actor=ActorLossConfig(preact_penalty=0.1)).validate()
    from dexr_ros.reporting.remedy_study import _parts
    label = ActorLossConfig(q_term='normalised', preact_penalty=1e-5).label
    assert label == 'qnorm-pen1e-05' and _parts(label) == 2
    assert _parts(ActorLossConfig(bounds='inverting', agents='int').label) == 1


def test_a_fresh_run_directory_starts_with_no_runtime_changes(tmp_path):
    from dexr_ros.records.runio import RunDirectory
    from dexr_ros.records.runtime import RuntimeLog
    log = RuntimeLog(tmp_path, '/learner')
    log.record({'beta': 1000.0}, 42)
    RunDirectory(tmp_path, {}, tensorboard=False, resume=True)
    assert log.latest() == {'beta': 1000.0} and log.changes() == [(42, {'beta': 1000.0})]
    RunDirectory(tmp_path, {}, tensorboard=False, resume=False)
    assert log.latest() == {}


def _hand_trunk(obs, linears, normalise):
    """An actor's MLP written out: LayerNorm (no gain, no bias; biased variance, eps 1e-5, as
    torch's) on the first hidden layer's outputs, before its ReLU."""
    x = obs
    for i, (w, b) in enumerate(linears):
        x = x @ w.T + b
        if i == 0 and normalise:
            mean = x.mean(dim=-1, keepdim=True)
            var = ((x - mean) ** 2).mean(dim=-1, keepdim=True)
            x = (x - mean) / torch.sqrt(var + 1e-5)
        if i < len(linears) - 1:
            x = torch.relu(x)
    return x


def test_the_layernorm_trunk_is_its_hand_computation_in_the_reference_and_stacked_nets():
    from dexr_ros.core.networks import Actor
    from dexr_ros.core.stacked import StackedMLP
    torch.manual_seed(0)
    obs = torch.randn(B, OBS) * 4
    actor = Actor(OBS, ACT, (8, 8), MAX, layer_norm=True)
    linears = [(m.weight, m.bias) for m in actor.net if isinstance(m, torch.nn.Linear)]
    with torch.no_grad():
        torch.testing.assert_close(actor.net(obs), _hand_trunk(obs, linears, True))
        # the same weights without the trunk give other actions: the norm is really there
        assert (actor.net(obs) - _hand_trunk(obs, linears, False)).abs().max() > 1e-2
    # Stacked: member 0 with the trunk, member 1 without (an int-only remedy's mask).
    stack = StackedMLP(2, OBS, (8, 8), ACT, layer_norm=[True, False])
    stack.load_members([actor.net, actor.net])
    with torch.no_grad():
        out = stack(obs.expand(2, B, OBS))
        torch.testing.assert_close(out[0], _hand_trunk(obs, linears, True))
        torch.testing.assert_close(out[1], _hand_trunk(obs, linears, False))
        torch.testing.assert_close(stack(obs.expand(1, B, OBS), members=[1])[0], out[1])
    # and the trunk adds no parameters: checkpoints and the weights topic keep TD3's shapes
    plain = Actor(OBS, ACT, (8, 8), MAX)
    assert [p.shape for p in plain.parameters()] == [p.shape for p in actor.parameters()]
    assert stack.state_dict().keys() == StackedMLP(2, OBS, (8, 8), ACT).state_dict().keys()


def test_a_layernorm_trunk_on_int_only_gives_ext_td3s_actor():
    cfg = _cfg(actor=ActorLossConfig(trunk='layernorm', agents='int'))
    fast, ref = FastLearner(OBS, ACT, MAX, cfg), ref_copy_at_start(cfg)
    for learner in (fast, ref):
        kinds = {n: any(isinstance(m, torch.nn.LayerNorm) for m in a.net)
                 for n, a in learner.actors().items()}
        assert kinds == {'ext': False, 'int': True}
    fast.load_reference(ref)
    _train(ref), _train(fast)
    for name in ('ext', 'int'):
        for a, b in zip(_actor_params(ref, name), _actor_params(fast, name)):
            torch.testing.assert_close(b, a, rtol=1e-5, atol=1e-5)


def test_a_population_gives_each_members_int_actor_the_trunk_and_no_ext_one():
    """Slots are member-major ([m0 ext, m0 int, m1 ext, m1 int]): the mask follows them, on
    the actors and their targets, and member 1's int acts as the hand computation says."""
    from dexr_ros.core.population import PopulationLearner
    cfg = _cfg(actor=ActorLossConfig(trunk='layernorm', agents='int'))
    pop = PopulationLearner(OBS, ACT, MAX, [cfg, cfg])
    assert pop.names == ['ext', 'int']
    for stack in (pop.actor, pop.actor_target):
        assert stack.norm_members.tolist() == [False, True, False, True]
    obs = torch.randn(B, OBS) * 4
    with torch.no_grad():
        out = pop.actor(obs.expand(4, B, OBS))
        for slot, normalise in ((2, False), (3, True)):
            linears = [(layer.weight[slot].T, layer.bias[slot, 0]) for layer in pop.actor.layers]
            torch.testing.assert_close(out[slot], _hand_trunk(obs, linears, normalise))


def test_an_older_record_without_the_trunk_reads_as_todays_plain_actor():
    """--extend-from compares a checkpoint's config with the grid's: a field added since (the
    trunk) takes its default instead of making every older run differ."""
    from dexr_ros.core.config import RunConfig, to_dict
    from dexr_ros.grids.grid import recorded_config
    saved = to_dict(RunConfig())
    del saved['agent']['actor']['trunk']
    assert saved != to_dict(RunConfig())
    assert recorded_config(saved) == to_dict(RunConfig())
