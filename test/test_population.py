"""A population of K runs computes exactly what K single runs compute (fp32), and refuses
what it cannot train."""
import csv

import numpy as np
import pytest
import torch
import yaml

from dexr_ros.core.config import (ActorLossConfig, AgentConfig, IntrinsicConfig, RunConfig,
                                  TD3Config, TruncationConfig, replace)
from dexr_ros.core.population import PopulationLearner, has_cxx_compiler
from dexr_ros.records.checkpoints import load_checkpoint
from dexr_ros.runners.train import PopulationTrainer, Trainer, main, run_streams

# float32, bmm over K members vs over one: the same kernels, different batch counts. After
# 200+ updates the members agree with their single runs to ~1e-7; a shared stream, moment,
# target or buffer moves them by > 1e-2.
ATOL = 1e-5


def tiny(algorithm, model='disagreement', seed=0, beta=1.0, trunc=(0.05, 0.01, 50, 210)):
    return RunConfig(task='Hopper', steps=260, seed=seed, start_steps=50, eval_every=130,
                     eval_episodes=1, log_every=100, threads=1,
                     truncation=TruncationConfig(*trunc),
                     agent=AgentConfig(algorithm=algorithm, beta=beta,
                                       td3=TD3Config(hidden=(16, 16), batch_size=32),
                                       intrinsic=IntrinsicConfig(model=model, hidden=(16, 16))))


def members(algorithm, model):
    # Different seeds, betas and truncation schedules in one population.
    return [tiny(algorithm, model, seed=3, beta=1.0),
            tiny(algorithm, model, seed=4, beta=10.0, trunc=(0.2, 0.05, 100, 100)),
            tiny(algorithm, model, seed=5, beta=100.0)]


def _rows(path):
    return list(csv.DictReader(open(path))) if path.is_file() else []


def assert_same_run(a, b, atol=ATOL):
    ca, cb = load_checkpoint(a / 'checkpoint.pt'), load_checkpoint(b / 'checkpoint.pt')
    assert ca['episodes'] == cb['episodes']
    la, lb = ca['learner'], cb['learner']
    assert la['updates'] == lb['updates'] >= 200
    for key in ('actor', 'critic', 'actor_target', 'critic_target', 'intrinsic'):
        if key not in la:
            continue
        for name, t in la[key].items():
            assert (t - lb[key][name]).abs().max().item() < atol, (key, name)
    for key in ('actor_opt', 'critic_opt', 'intrinsic_opt'):
        if key not in la:
            continue
        for pid, st in la[key]['state'].items():
            for name in ('exp_avg', 'exp_avg_sq'):
                # exp_avg_sq reaches 1e2: compared relative to its size
                torch.testing.assert_close(st[name], lb[key]['state'][pid][name], rtol=1e-4,
                                           atol=atol)
    # The same episodes (so the same actions and switches) and the same losses.
    ea, eb = _rows(a / 'episodes.csv'), _rows(b / 'episodes.csv')
    assert [(r['length'], r['ext_steps']) for r in ea] == [(r['length'], r['ext_steps'])
                                                           for r in eb]
    np.testing.assert_allclose([float(r['return']) for r in ea],
                               [float(r['return']) for r in eb], rtol=1e-5, atol=1e-5)
    ta, tb = _rows(a / 'train.csv'), _rows(b / 'train.csv')
    for ra, rb in zip(ta, tb):
        for key in ra:
            if key.endswith('loss') or key.endswith('/q'):
                assert float(ra[key]) == pytest.approx(float(rb[key]), rel=1e-4, abs=1e-5), key


CASES = [('td3', 'disagreement'), ('exp', 'disagreement'), ('derl', 'disagreement'),
         ('dexr', 'disagreement'), ('dexr', 'icm'), ('dexr', 'dynamics')]


@pytest.mark.parametrize('algorithm,model', CASES)
def test_member_k_equals_its_single_run(tmp_path, algorithm, model):
    cfgs = members(algorithm, model)
    pop_dirs = [tmp_path / f'pop{k}' for k in range(len(cfgs))]
    PopulationTrainer(cfgs, pop_dirs, progress=False, tensorboard=False).train()
    for k, cfg in enumerate(cfgs):
        Trainer(cfg, tmp_path / f'single{k}', progress=False, tensorboard=False).train()
        assert_same_run(pop_dirs[k], tmp_path / f'single{k}')


def test_the_comparison_sees_a_different_beta(tmp_path):
    cfg = tiny('dexr', beta=1.0)
    Trainer(cfg, tmp_path / 'a', progress=False, tensorboard=False).train()
    Trainer(replace(cfg, agent=replace(cfg.agent, beta=30.0)), tmp_path / 'b',
            progress=False, tensorboard=False).train()
    with pytest.raises(AssertionError):
        assert_same_run(tmp_path / 'a', tmp_path / 'b')


def test_streams_of_neighbouring_seeds_do_not_overlap():
    # The old layout seeded run s's switch with s + 1, i.e. run s+1's sampler.
    a, b = run_streams(0), run_streams(1)
    draws = {(s, name): tuple(st[name].integers(0, 2**31, 4))
             for s, st in ((0, a), (1, b)) for name in ('sampler', 'switch', 'explore')}
    assert len(set(draws.values())) == len(draws)


@pytest.mark.parametrize('actor', [ActorLossConfig(), ActorLossConfig(trunk='layernorm')],
                         ids=['plain', 'layernorm'])
def test_bf16_learner_tracks_fp32_and_keeps_fp32_masters(actor):
    # The LayerNorm trunk (issue 46) normalises a bf16 hidden layer: it must track fp32 too.
    cfg = AgentConfig(algorithm='dexr', td3=TD3Config(hidden=(32, 32), batch_size=64),
                      intrinsic=IntrinsicConfig(hidden=(32, 32)), actor=actor)
    gens = lambda: [torch.Generator().manual_seed(s) for s in (1, 2)]   # noqa: E731
    fp32 = PopulationLearner(5, 2, np.ones(2, np.float32), [cfg, cfg], gens(), gens())
    bf16 = PopulationLearner(5, 2, np.ones(2, np.float32), [cfg, cfg], gens(), gens(),
                             precision='bf16')
    g = torch.Generator().manual_seed(0)
    from dexr_ros.core.replay import Batch
    for _ in range(30):
        b = Batch(torch.randn(2, 64, 5, generator=g), torch.rand(2, 64, 2, generator=g) * 2 - 1,
                  torch.rand(2, 64, generator=g), torch.randn(2, 64, 5, generator=g),
                  torch.ones(2, 64), torch.zeros(2, 64, dtype=torch.int64))
        m32, m16 = fp32.update(b), bf16.update(b)
    assert all(p.dtype == torch.float32 for p in bf16.critic.parameters())
    assert bf16.low['critic'].copies[0].dtype == torch.bfloat16
    # The copies follow the masters (refreshed after every step).
    assert torch.equal(bf16.low['critic'].copies[0], bf16.critic.layers[0].weight.bfloat16())
    # bf16 rounding (~3 significant digits) moves losses by a few percent, not more.
    for key in ('ext/critic_loss', 'int/critic_loss'):
        np.testing.assert_allclose(m16[key].numpy(), m32[key].numpy(), rtol=0.1)
    for net in ('critic', 'actor'):
        diff = (getattr(bf16, net).layers[1].weight -
                getattr(fp32, net).layers[1].weight).abs().max().item()
        assert 0 < diff < 1e-2, net


def test_bad_populations_are_refused_with_one_line(tmp_path, capsys):
    base = ['--task', 'Hopper', '--steps', '10', '--no-progress', '--out', str(tmp_path)]
    with pytest.raises(SystemExit) as e:        # K = 0 from the command line
        main(base + ['--seeds'])
    assert e.value.code == 2 and 'expected at least one argument' in capsys.readouterr().err
    assert main(base + ['--seeds', '0', '1', '--betas', '1', '-1']) == 2
    assert 'beta must be a finite number >= 0' in capsys.readouterr().err
    cfg = tiny('dexr')
    with pytest.raises(ValueError, match='at least one member'):
        PopulationTrainer([], [], progress=False)
    with pytest.raises(ValueError, match='share their shape.*agent'):
        PopulationTrainer([cfg, replace(cfg, agent=replace(cfg.agent, algorithm='td3'))],
                          [tmp_path / 'a', tmp_path / 'b'], progress=False)
    with pytest.raises(ValueError, match='share their shape.*steps'):
        PopulationTrainer([cfg, replace(cfg, steps=500)], [tmp_path / 'a', tmp_path / 'b'],
                          progress=False)


def test_a_population_that_does_not_fit_is_refused_before_training(tmp_path, capsys):
    # 64 Humanoid members with 1M-transition buffers: ~180 GB.
    code = main(['--task', 'Humanoid', '--steps', '1000000', '--seeds', *map(str, range(64)),
                 '--no-progress', '--out', str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 2 and 'does not fit in memory' in err and 'GiB' in err
    assert not any(tmp_path.iterdir())     # nothing was written


def test_sixteen_hopper_members_with_full_buffers_fit():
    from dexr_ros.runners.train import population_memory
    need, _ = population_memory([RunConfig(task='Hopper', steps=1_000_000)] * 16, 11, 3)
    assert need < 4 * 2 ** 30


@pytest.mark.parametrize('task,algorithm', [('Hopper', 'dexr'),
                                            ('PointMaze-MediumUMaze', 'derl')])
def test_an_interrupted_and_resumed_run_equals_the_uninterrupted_one(tmp_path, task, algorithm):
    from dexr_ros.records.runio import load_arrays
    cfgs = [replace(c, task=task, steps=390, eval_every=130, log_every=65)
            for c in members(algorithm, 'disagreement')[:2]]
    whole = [tmp_path / f'whole{k}' for k in range(2)]
    cut = [tmp_path / f'cut{k}' for k in range(2)]
    PopulationTrainer(cfgs, whole, progress=False, tensorboard=False).train()
    first = PopulationTrainer(cfgs, cut, progress=False, tensorboard=False)
    assert first.train(stop_after=130) is None            # "interrupted" after step 130
    assert load_checkpoint(cut[0] / 'checkpoint.pt')['env_steps'] == 130
    if algorithm == 'derl':
        # A checkpoint written before each object saved its own state (one 'rngs' dict, the
        # warm-up count beside it) resumes the same: as the running grids' do.
        import torch
        for d in cut:
            ckpt = load_checkpoint(d / 'checkpoint.pt')
            r = ckpt['resume']
            r['rngs'] = {'sampler': r.pop('sampler'), 'switch': r['selector'].pop('rng'),
                         'explore': r['explore']['rng']}
            r['explore_steps'] = r.pop('explore')['steps']
            torch.save(ckpt, d / 'checkpoint.pt')
    resumed = PopulationTrainer.resume([cut[1]], progress=False, tensorboard=False)
    assert resumed.t == 130 and [str(d) for d in resumed.out_dirs] == [str(d) for d in cut]
    resumed.train()
    for a, b in zip(whole, cut):
        assert_same_run(a, b, atol=1e-6)
        ra, rb = load_arrays(a / 'replay.npz'), load_arrays(b / 'replay.npz')
        assert all(np.array_equal(ra[k], rb[k]) for k in ra)        # the same data, exactly
        assert _rows(a / 'evaluations.csv') == _rows(b / 'evaluations.csv')
        assert _rows(a / 'episodes.csv') == _rows(b / 'episodes.csv')   # no row twice


def test_a_finished_run_continued_to_a_larger_budget_equals_one_given_it(tmp_path):
    from dexr_ros.records.runio import load_arrays
    cfgs = [replace(c, task='PointMaze-MediumUMaze', steps=390, eval_every=130, log_every=65)
            for c in members('derl', 'disagreement')[:2]]
    whole = [tmp_path / f'whole{k}' for k in range(2)]
    short = [tmp_path / f'short{k}' for k in range(2)]
    PopulationTrainer(cfgs, whole, progress=False, tensorboard=False).train()
    # Its buffer holds exactly its 260 steps (full, ptr back at 0): the longer run must go
    # on writing after them, not over them.
    PopulationTrainer([replace(c, steps=260) for c in cfgs], short, progress=False,
                      tensorboard=False).train()
    with pytest.raises(ValueError, match='at step 260; it cannot continue to 200'):
        PopulationTrainer.resume(short, progress=False, tensorboard=False, steps=200)
    longer = PopulationTrainer.resume(short, progress=False, tensorboard=False, steps=390)
    assert longer.t == 260 and longer.buffer.capacity == 390 and longer.buffer.ptr == 260
    longer.train()
    for a, b in zip(whole, short):
        assert_same_run(a, b, atol=1e-6)
        ra, rb = load_arrays(a / 'replay.npz'), load_arrays(b / 'replay.npz')
        assert all(np.array_equal(ra[k], rb[k]) for k in ra)
        assert _rows(a / 'evaluations.csv') == _rows(b / 'evaluations.csv')
        assert _rows(a / 'episodes.csv') == _rows(b / 'episodes.csv')
    with pytest.raises(ValueError, match='population of 2; resume all 2 together, not 3'):
        PopulationTrainer.resume(short + [tmp_path / 'whole0'], progress=False,
                                 tensorboard=False)


def test_resume_refuses_a_directory_without_a_checkpoint(tmp_path, capsys):
    assert main(['--resume', str(tmp_path)]) == 2
    assert 'nothing to resume' in capsys.readouterr().err


@pytest.mark.slow
@pytest.mark.parametrize('model', ['icm', 'dynamics'])
def test_a_compiled_population_trains_the_same_runs(tmp_path, model):
    """impl compiled for a population (each member's smoothing noise from its own
    generator): the same runs as impl fast, weights, targets and Adam states. ICM and
    Dynamics here, Disagreement and td3 in test_fast_learner: each intrinsic model's graph
    compiled once in the suite (test_benchmarks_run shares the ICM one's shapes)."""
    if not has_cxx_compiler():
        pytest.skip("impl 'compiled' needs a C++ compiler")
    cfgs = members('dexr', model)[:2]
    compiled = [replace(c, agent=replace(c.agent, impl='compiled')) for c in cfgs]
    fast = [tmp_path / f'fast{k}' for k in range(2)]
    comp = [tmp_path / f'comp{k}' for k in range(2)]
    PopulationTrainer(cfgs, fast, progress=False, tensorboard=False).train()
    PopulationTrainer(compiled, comp, progress=False, tensorboard=False).train()
    for a, b in zip(fast, comp):
        assert_same_run(a, b)
        ea, eb = _rows(a / 'episodes.csv'), _rows(b / 'episodes.csv')
        assert [{**r, 'return': 0} for r in ea] == [{**r, 'return': 0} for r in eb]
        # the same episodes; returns to float rounding (the actors differ by ~1e-7)
        np.testing.assert_allclose([float(r['return']) for r in eb],
                                   [float(r['return']) for r in ea], rtol=1e-5)


def test_a_run_resumed_mid_window_logs_the_rate_of_the_steps_it_took(tmp_path, monkeypatch):
    # A clock that runs at exactly 100 env steps/s: every window must log about 100. The
    # window after a resume mid-window holds fewer than log_every steps (it logged 224).
    import types
    import dexr_ros.runners.population as train_module   # where the training loop keeps time
    cfgs = [replace(c, task='Hopper', steps=260, eval_every=100, log_every=65)
            for c in members('exp', 'disagreement')[:2]]
    cut = [tmp_path / f'cut{k}' for k in range(2)]
    trainer = PopulationTrainer(cfgs, cut, progress=False, tensorboard=False)
    monkeypatch.setattr(train_module, 'time',
                        types.SimpleNamespace(monotonic=lambda: trainer.t / 100))
    assert trainer.train(stop_after=100) is None                 # stopped between two logs
    trainer = PopulationTrainer.resume(cut, progress=False, tensorboard=False)
    trainer.train()
    rows = _rows(cut[0] / 'train.csv')
    assert [int(r['env_steps']) for r in rows] == [65, 130, 195, 260]
    logged = [float(r['steps_per_second']) for r in rows]    # of the fake clock, not timing
    assert all(90 < rate < 110 for rate in logged), logged


def test_resume_keeps_the_device_the_run_trained_on(tmp_path):
    import torch
    if torch.cuda.is_available():
        pytest.skip('needs a host without a GPU')
    cfg = replace(members('td3', 'disagreement')[0], steps=200, eval_every=100, log_every=50)
    out = tmp_path / 'run'
    assert PopulationTrainer([cfg], [out], progress=False, tensorboard=False).train(
        stop_after=100) is None
    ckpt = load_checkpoint(out / 'checkpoint.pt')
    assert ckpt['device'] == 'cpu'
    ckpt['device'] = 'cuda'                   # as a GPU host would have written it
    torch.save(ckpt, out / 'checkpoint.pt')
    with pytest.raises(ValueError, match="device 'cuda' asked for, but torch sees no GPU"):
        PopulationTrainer.resume([out], progress=False, tensorboard=False)
    # A checkpoint from before the device was in it: the run's config.yaml says.
    del ckpt['device']
    torch.save(ckpt, out / 'checkpoint.pt')
    record = yaml.safe_load((out / 'config.yaml').read_text())
    (out / 'config.yaml').write_text(yaml.safe_dump({**record, 'device': 'cuda'}))
    with pytest.raises(ValueError, match="device 'cuda' asked for"):
        PopulationTrainer.resume([out], progress=False, tensorboard=False)
