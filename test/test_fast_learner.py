"""The fast (stacked) learner computes what the reference learner computes."""
import copy

import numpy as np
import pytest
import torch

from dexr_ros.core.algorithms import Learner, make_learner
from dexr_ros.core.collection import make_actors
from dexr_ros.core.config import AgentConfig, IntrinsicConfig, TD3Config
from dexr_ros.core.fast_learner import FastLearner
from dexr_ros.core.population import has_cxx_compiler
from dexr_ros.core.replay import Batch
from dexr_ros.core.serialization import pack, unpack_into
from dexr_ros.core.stacked import BF16_MATMUL_MODES, StackedLinear, bf16_matmuls

OBS, ACT, B = 5, 2, 64
# float32 with different reduction orders (bmm vs mm): after 20 updates the parameters agree
# to ~1e-7; 1e-5 leaves room for BLAS differences between machines and still catches any real
# difference in what is computed (a wrong reward or a missed update moves them by >1e-3).
ATOL = 1e-5


def batches(n=20, seed=1):
    g = torch.Generator().manual_seed(seed)
    return [Batch(torch.randn(B, OBS, generator=g), torch.rand(B, ACT, generator=g) * 2 - 1,
                  torch.rand(B, generator=g), torch.randn(B, OBS, generator=g),
                  (torch.rand(B, generator=g) > 0.1).float(), torch.zeros(B, dtype=torch.int64))
            for _ in range(n)]


def pair(algorithm, model='disagreement', beta=3.0):
    torch.manual_seed(0)
    cfg = AgentConfig(algorithm=algorithm, beta=beta, td3=TD3Config(hidden=(32, 32), batch_size=B),
                      intrinsic=IntrinsicConfig(model=model, hidden=(32, 32)))
    ref = Learner(OBS, ACT, np.array([1.0, 0.5], np.float32), cfg)
    fast = FastLearner(OBS, ACT, np.array([1.0, 0.5], np.float32), cfg)
    fast.load_reference(ref)
    return ref, fast


def run(learner, data, beta_from=None):
    """beta_from: (i, beta): beta set before the i-th update (as ros2 param set does)."""
    torch.manual_seed(5)   # the target-smoothing noise draws
    for i, batch in enumerate(data):
        if beta_from is not None and i == beta_from[0]:
            learner.set_beta(beta_from[1])
        metrics = learner.update(batch)
    return metrics


def _blank_like(seq):
    """A new nn.Sequential of the same shape as `seq`, to export a stack member into."""
    return torch.nn.Sequential(*[torch.nn.Linear(m.in_features, m.out_features)
                                 if isinstance(m, torch.nn.Linear) else m for m in seq])


def _diff(a, b):
    return max((x - y).abs().max().item() for x, y in zip(a.parameters(), b.parameters()))


def max_param_diff(ref, fast):
    """Largest difference over every actor and critic parameter of every agent."""
    worst = 0.0
    for i, name in enumerate(fast.names):
        agent = ref.agents[name]
        pairs = [(fast.actor, i, agent.actor.net), (fast.critic, 2 * i, agent.critic.q1),
                 (fast.critic, 2 * i + 1, agent.critic.q2),
                 (fast.critic_target, 2 * i, agent.critic_target.q1),
                 (fast.actor_target, i, agent.actor_target.net)]
        for stack, member, reference in pairs:
            out = _blank_like(reference)
            stack.export_member(member, out)
            worst = max(worst, _diff(reference, out))
    return worst


@pytest.mark.parametrize('algorithm', ['td3', 'exp', 'derl', 'dexr'])
def test_same_parameters_after_n_updates(algorithm):
    ref, fast = pair(algorithm)
    data = batches()
    m_ref, m_fast = run(ref, data), run(fast, data)
    assert max_param_diff(ref, fast) < ATOL
    for key in m_ref:
        assert m_fast[key].item() == pytest.approx(m_ref[key].item(), rel=1e-4, abs=1e-6), key


@pytest.mark.parametrize('model', ['icm', 'dynamics'])
def test_same_parameters_with_each_intrinsic_model(model):
    ref, fast = pair('dexr', model)
    data = batches()
    run(ref, data), run(fast, data)
    assert max_param_diff(ref, fast) < ATOL


def test_the_comparison_can_fail():
    # A different beta changes the int agent: the check above must see it.
    ref, _ = pair('dexr', beta=3.0)
    _, fast = pair('dexr', beta=30.0)
    data = batches()
    run(ref, data), run(fast, data)
    assert max_param_diff(ref, fast) > 1e-3


def test_fast_actors_travel_in_the_reference_format_and_checkpoint_round_trips():
    _, fast = pair('dexr')
    run(fast, batches(4))
    policy_side = make_actors('dexr', OBS, ACT, np.array([1.0, 0.5], np.float32), (32, 32))
    unpack_into(pack(fast.actors(), version=3), policy_side)
    obs = torch.randn(7, OBS)
    for name in ('ext', 'int'):
        assert torch.equal(policy_side[name](obs), fast.actors()[name](obs))
    state = fast.state_dict()
    torch.manual_seed(9)
    other = make_learner(OBS, ACT, np.array([1.0, 0.5], np.float32), fast.cfg)
    other.load_state_dict(state)
    assert torch.equal(other.actors()['int'](obs), fast.actors()['int'](obs))
    assert other.updates == fast.updates == 4


def _moments(opt, param):
    st = opt.state[param]
    return st['exp_avg'], st['exp_avg_sq']


@pytest.mark.parametrize('model', ['disagreement', 'icm', 'dynamics'])
def test_adam_moments_both_targets_and_the_intrinsic_model_match(model):
    ref, fast = pair('dexr', model)
    data = batches()
    run(ref, data), run(fast, data)
    for i, name in enumerate(fast.names):
        agent = ref.agents[name]
        # critic_target.q2 too (member 2i + 1), which the parameter check above leaves out
        out = _blank_like(agent.critic_target.q2)
        fast.critic_target.export_member(2 * i + 1, out)
        assert _diff(agent.critic_target.q2, out) < ATOL
        pairs = [(agent.critic_opt, fast.critic_opt, q, fast.critic, 2 * i + j)
                 for j, q in enumerate((agent.critic.q1, agent.critic.q2))]
        pairs.append((agent.actor_opt, fast.actor_opt, agent.actor.net, fast.actor, i))
        for ref_opt, fast_opt, seq, stack, member in pairs:
            linears = [m for m in seq if isinstance(m, torch.nn.Linear)]
            for lin, layer in zip(linears, stack.layers):
                for ref_p, fast_p, transpose in ((lin.weight, layer.weight, True),
                                                 (lin.bias, layer.bias, False)):
                    for r, f in zip(_moments(ref_opt, ref_p), _moments(fast_opt, fast_p)):
                        f = f[member].T if transpose else f[member, 0]
                        torch.testing.assert_close(f, r, rtol=1e-4, atol=1e-6)
    # The intrinsic model: the same class on both sides; parameters and Adam state agree.
    for (k, a), b in zip(ref.intrinsic.state_dict().items(),
                         fast.intrinsic.state_dict().values()):
        assert (a - b).abs().max().item() < ATOL, k
    ra, fa = ref.intrinsic.optimizer.state_dict(), fast.intrinsic.optimizer.state_dict()
    for pid, st in ra['state'].items():
        for key in ('exp_avg', 'exp_avg_sq'):
            torch.testing.assert_close(fa['state'][pid][key], st[key], rtol=1e-4, atol=1e-6)


@pytest.mark.slow
@pytest.mark.parametrize('algorithm,model', [('dexr', 'disagreement'), ('td3', None)])
def test_the_compiled_update_computes_what_the_fast_one_does(algorithm, model):
    """(ICM's and Dynamics' compiled graphs: test_population, as populations; each cold
    compile is about a minute on a 2-core host, so each graph is compiled once in the suite.)
    impl compiled against fast after 20 updates (actor and critic steps, smoothing noise
    from torch's global stream, beta changed after 10: the compiled graph reads it, it must
    not have kept the first value): every stack, both targets, both Adams, the intrinsic
    model and its Adam, and the reference-format actors the policy side gets. It starts from
    a checkpoint of impl fast's after 3 updates: compiled steps torch's Adam state as loaded
    (moments and step counts), as a resumed run does."""
    if not has_cxx_compiler():
        pytest.skip("impl 'compiled' needs a C++ compiler")
    _, fast = pair(algorithm, model or 'disagreement')
    run(fast, batches(3, seed=2))
    comp = FastLearner(OBS, ACT, np.array([1.0, 0.5], np.float32),
                       AgentConfig(**{**vars(fast.cfg), 'impl': 'compiled'}))
    # A copy, as a checkpoint file gives: torch's Optimizer.load_state_dict keeps the very
    # tensors it is given, so both learners would step the same Adam moments.
    comp.load_state_dict(copy.deepcopy(fast.state_dict()))
    data = batches()
    assert_same_training(fast, run(fast, data, (10, 0.5)), comp, run(comp, data, (10, 0.5)),
                         updates=23)


def test_adam_step_computes_torchs_fused_adam_on_its_own_state():
    """impl compiled's Adam (optim.adam_step_, here eager) against torch's fused Adam: 5 steps
    from the same parameters and gradients, then 5 more after a state_dict round trip; and it
    refuses what it does not implement."""
    from dexr_ros.core.optim import adam, adam_inputs, adam_step_
    torch.manual_seed(0)
    ref = [torch.nn.Parameter(torch.randn(3, 8, 4)), torch.nn.Parameter(torch.randn(3, 1, 4))]
    ours = [torch.nn.Parameter(p.detach().clone()) for p in ref]
    ref_opt, our_opt = adam(ref, 3e-4), adam(ours, 3e-4)
    for i in range(10):
        grads = [torch.randn_like(p) for p in ref]
        for p, g in zip(ref, grads):
            p.grad = g.clone()
        ref_opt.step()
        with torch.no_grad():
            adam_step_(grads, *adam_inputs(our_opt))
        if i == 4:
            our_opt.load_state_dict(copy.deepcopy(our_opt.state_dict()))
    for a, b in zip(ref, ours):
        torch.testing.assert_close(b, a, rtol=0, atol=1e-7)
    for a, b in zip(ref_opt.state.values(), our_opt.state.values()):
        assert torch.equal(b['step'], a['step']) and b['step'].item() == 10
        for key in ('exp_avg', 'exp_avg_sq'):
            torch.testing.assert_close(b[key], a[key], rtol=1e-6, atol=1e-9)
    decayed = torch.optim.Adam(ours, lr=3e-4, weight_decay=0.01)
    with pytest.raises(ValueError, match='plain Adam only'):
        adam_inputs(decayed)


def assert_same_training(fast, m_fast, other, m_other, updates=20):
    """Every stack, both targets, both Adams, the intrinsic model and its Adam, the
    reference-format actors the policy side gets and the metrics, after the same updates."""
    for name in ('actor', 'critic', 'actor_target', 'critic_target', 'intrinsic'):
        if getattr(fast, name) is None:                  # td3: no intrinsic model
            assert getattr(other, name) is None
            continue
        for (key, a), b in zip(getattr(fast, name).state_dict().items(),
                               getattr(other, name).state_dict().values()):
            torch.testing.assert_close(b, a, rtol=0, atol=ATOL, msg=f'{name}.{key}')
    for name in ('actor_opt', 'critic_opt'):
        for a, b in zip(getattr(fast, name).state.values(),
                        getattr(other, name).state.values()):
            for key in ('exp_avg', 'exp_avg_sq'):
                torch.testing.assert_close(b[key], a[key], rtol=1e-4, atol=1e-6)
            assert torch.equal(b['step'], a['step'])     # Adam's bias correction reads it
    if fast.intrinsic is not None:
        for a, b in zip(fast.intrinsic.optimizer.state.values(),
                        other.intrinsic.optimizer.state.values()):
            for key in ('exp_avg', 'exp_avg_sq'):
                torch.testing.assert_close(b[key], a[key], rtol=1e-4, atol=1e-6)
            assert torch.equal(b['step'], a['step'])
    obs = torch.randn(7, OBS)
    assert set(other.actors()) == set(fast.actors())
    for name in fast.actors():
        torch.testing.assert_close(other.actors()[name](obs), fast.actors()[name](obs),
                                   rtol=0, atol=ATOL)
    assert other.updates == fast.updates == updates
    for key in m_fast:
        assert m_other[key].item() == pytest.approx(m_fast[key].item(), rel=1e-4,
                                                    abs=1e-6), key


def test_one_output_layers_as_a_sum_compute_what_baddbmm_does():
    """The critics' last layer as a multiply and sum (the default for training batches)
    against the baddbmm it replaced: one layer's output and gradients, with and without a
    member subset, then 20 dexr updates of a whole learner."""
    from dexr_ros.core.stacked import ONE_OUTPUT_MIN_BATCH, StackedLinear, one_output
    torch.manual_seed(0)
    layer = StackedLinear(6, 32, 1)
    x = torch.randn(6, ONE_OUTPUT_MIN_BATCH, 32)
    grads = {}
    for mode in ('baddbmm', 'sum'):
        with one_output(mode):
            layer.zero_grad()
            y = layer(x[:3], members=slice(0, 6, 2))          # members 0, 2, 4
            (y.square().sum() + layer(x).sum()).backward()
            grads[mode] = (y.detach(), layer.weight.grad.clone(), layer.bias.grad.clone())
    for a, b in zip(grads['baddbmm'], grads['sum']):
        torch.testing.assert_close(b, a, rtol=1e-5, atol=ATOL)   # float32, another sum order
    assert grads['sum'][1][1].abs().sum() > 0        # member 1, in the second call only
    _, plain = pair('dexr')                          # batches of B = 64: the sum's path
    summed = FastLearner(OBS, ACT, np.array([1.0, 0.5], np.float32), plain.cfg)
    summed.load_state_dict(plain.state_dict())
    data = batches()
    with one_output('baddbmm'):
        m_plain = run(plain, data)
    assert StackedLinear.one_output_as_sum                 # restored on leaving
    assert_same_training(plain, m_plain, summed, run(summed, data))
    with pytest.raises(ValueError, match='unknown one-output mode'):
        with one_output('gemv'):
            pass


def test_impl_compiled_is_refused_where_it_cannot_run(monkeypatch):
    cfg = AgentConfig(algorithm='td3', impl='compiled', td3=TD3Config(hidden=(8, 8)))
    monkeypatch.setattr('shutil.which', lambda name: None)
    with pytest.raises(ValueError, match='needs a C.. compiler .* none is installed'):
        FastLearner(OBS, ACT, np.ones(ACT, np.float32), cfg)


def gradient_errors(exact, *others):
    """{'critic.<param>': (each other learner's largest gradient error against exact's,
    relative to exact's largest gradient)} over the critics, actors and intrinsic model."""
    errors = {}
    for name in ('critic', 'actor', 'intrinsic'):
        stacks = [list(getattr(lrn, name).named_parameters()) for lrn in (exact, *others)]
        for (key, e), *rest in zip(*stacks):
            scale = e.grad.abs().max().item()
            assert scale > 0, f'{name}.{key}: no gradient'
            errors[f'{name}.{key}'] = tuple((o.grad - e.grad).abs().max().item() / scale
                                            for _, o in rest)
    return errors


@pytest.mark.slow
def test_the_compiled_update_in_bf16_computes_what_the_fast_one_does():
    """The masters cast inside the compiled graphs against impl fast's refreshed bf16 copies,
    both against fp32 from the same weights: the same bf16 values go into every matmul, but
    inductor keeps some intermediates (a fused sum, a one-column product) in fp32 where eager
    rounds them to bf16, so the two bf16 gradients differ by more than a last bit. What must
    hold: compiled's error against fp32 is about fast's (within a quarter). (Parameters after many
    updates are not compared: Adam's step is ~lr whatever the gradient's size, so a near-zero
    gradient whose sign rounding flips moves a parameter by 2 lr; bf16 against fp32 too.)"""
    if not has_cxx_compiler():
        pytest.skip("impl 'compiled' needs a C++ compiler")
    torch.manual_seed(0)
    cfg = AgentConfig(algorithm='dexr', beta=3.0, intrinsic=IntrinsicConfig(hidden=(32, 32)),
                      td3=TD3Config(hidden=(32, 32), batch_size=B, policy_delay=1))
    learners = {}
    for impl, precision in (('fast', 'fp32'), ('fast', 'bf16'), ('compiled', 'bf16')):
        learners[impl, precision] = FastLearner(OBS, ACT, np.array([1.0, 0.5], np.float32),
                                                AgentConfig(**{**vars(cfg), 'impl': impl}),
                                                precision=precision)
        learners[impl, precision].load_state_dict(learners['fast', 'fp32'].state_dict())
    comp = learners['compiled', 'bf16']
    assert comp.low is None and comp.intrinsic.low is None and comp.intrinsic.cast is not None
    assert learners['fast', 'bf16'].low is not None
    data = batches(1)
    metrics = {key: run(lrn, data) for key, lrn in learners.items()}   # critic and actor steps
    for where, (err_fast, err_comp) in gradient_errors(*learners.values()).items():
        assert err_comp <= 1.25 * max(err_fast, 2 ** -8), where
    for key, value in metrics['fast', 'bf16'].items():
        assert metrics['compiled', 'bf16'][key].item() == pytest.approx(value.item(), rel=1e-2,
                                                                         abs=1e-4), key


def test_a_bf16_learner_loaded_from_a_checkpoint_uses_the_loaded_intrinsic_model():
    """Its intrinsic model's bf16 copies are refreshed on load (they kept the new learner's
    own initial weights until the first intrinsic update: a resumed bf16 run's first bonus)."""
    torch.manual_seed(0)
    cfg = AgentConfig(algorithm='dexr', td3=TD3Config(hidden=(16, 16), batch_size=B),
                      intrinsic=IntrinsicConfig(hidden=(16, 16)))
    saved, resumed = (FastLearner(OBS, ACT, np.ones(ACT, np.float32), cfg, precision='bf16')
                      for _ in range(2))
    batch = batches(1)[0]
    args = [x.unsqueeze(0) for x in (batch.obs, batch.action, batch.next_obs)]
    assert not torch.equal(resumed.intrinsic.reward(*args), saved.intrinsic.reward(*args))
    resumed.load_state_dict(saved.state_dict())
    torch.testing.assert_close(resumed.intrinsic.reward(*args), saved.intrinsic.reward(*args),
                               rtol=0, atol=0)


def test_a_bf16_layer_via_fp32_rounds_the_exact_product_as_torchs_bf16_kernel_does():
    """bf16 operands multiplied in fp32 and rounded once (hosts without bf16 units): against
    the float64 product of the same bf16 values, within one bf16 step, as torch's kernel is."""
    torch.manual_seed(0)
    layer = StackedLinear(3, 40, 24).to(torch.bfloat16)
    x = torch.randn(3, 50, 40).to(torch.bfloat16)
    exact = torch.baddbmm(layer.bias.double(), x.double(), layer.weight.double())
    step = 2.0 ** (torch.floor(torch.log2(exact.abs().clamp_min(1e-30))) - 7)
    with torch.no_grad():
        for mode in BF16_MATMUL_MODES:
            with bf16_matmuls(mode):
                out = layer(x)
            assert out.dtype == torch.bfloat16, mode
            assert ((out.double() - exact).abs() <= step).all(), mode
    with pytest.raises(ValueError, match="unknown bf16 matmul mode 'fp16'"):
        with bf16_matmuls('fp16'):
            pass


def test_a_bf16_update_via_fp32_matmuls_computes_what_the_native_one_does():
    """One dexr update's every gradient (critics, actors, intrinsic model) with bf16 matmuls
    done natively and via fp32, both against fp32 from the same weights: the same error."""
    torch.manual_seed(0)
    cfg = AgentConfig(algorithm='dexr', beta=3.0, intrinsic=IntrinsicConfig(hidden=(32, 32)),
                      td3=TD3Config(hidden=(32, 32), batch_size=B, policy_delay=1))
    high = np.array([1.0, 0.5], np.float32)
    learners = {mode: FastLearner(OBS, ACT, high, cfg, precision=p)
                for mode, p in (('exact', 'fp32'), ('native', 'bf16'), ('fp32', 'bf16'))}
    for lrn in learners.values():
        lrn.load_state_dict(learners['exact'].state_dict())
    data = batches(1)
    for mode, lrn in learners.items():
        with bf16_matmuls('native' if mode == 'exact' else mode):
            run(lrn, data)
    for where, (err_native, err_via) in gradient_errors(*learners.values()).items():
        assert err_via <= 1.25 * max(err_native, 2 ** -8), where
        assert err_native <= 1.25 * max(err_via, 2 ** -8), where
        assert 0 < err_via, f'{where}: via fp32 is not bf16'


def test_set_beta_is_what_the_next_update_adds_to_ints_reward():
    """ros2 param set beta reaches the update (the tensor it reads), not just a field: two
    copies of one learner, one told a new beta, differ in int's target by exactly
    (new - old) x the mean bonus on the same batch, and not at all in ext's."""
    _, fast = pair('dexr', beta=1.0)
    other = copy.deepcopy(fast)
    other.set_beta(1000.0)
    batch = batches(1)[0]
    torch.manual_seed(5)
    before = fast.update(batch)
    torch.manual_seed(5)
    after = other.update(batch)
    bonus = float(before['intrinsic_reward'])
    assert bonus > 0
    assert float(after['int/target']) - float(before['int/target']) == \
        pytest.approx(999.0 * bonus, rel=1e-4)
    assert float(after['ext/target']) == float(before['ext/target'])


def test_int_reward_scale_multiplies_ints_whole_reward_and_leaves_ext_alone():
    """int_reward_scale c: int regresses on c (r + beta b), ext on r. With c = 1 nothing
    changes (the paper's); with c = 0.5 int's target's reward part halves."""
    _, fast = pair('dexr', beta=3.0)
    scaled_cfg = AgentConfig(**{**vars(fast.cfg), 'int_reward_scale': 0.5})
    scaled = FastLearner(OBS, ACT, np.array([1.0, 0.5], np.float32), scaled_cfg)
    scaled.load_state_dict(copy.deepcopy(fast.state_dict()))
    batch = batches(1)[0]
    bonus = fast.intrinsic.reward(batch.obs, batch.action, batch.next_obs)
    rows = fast.agent_rewards(batch.reward[None], bonus[None])[0]
    halved = scaled.agent_rewards(batch.reward[None], bonus[None])[0]
    ext, intr = fast.names.index('ext'), fast.names.index('int')
    assert torch.equal(rows[ext], batch.reward) and torch.equal(halved[ext], batch.reward)
    assert torch.allclose(rows[intr], batch.reward + 3.0 * bonus)
    assert torch.allclose(halved[intr], 0.5 * (batch.reward + 3.0 * bonus))
    with pytest.raises(ValueError, match='int_reward_scale'):
        AgentConfig(int_reward_scale=0.0).validate()
