"""python -m dexr_ros.export RUN_DIR [--out DIR]: a run's exploitation actor as ONNX + sidecar.

The actor the run is evaluated with (DEXR, DeRL, TD3: ext; Exp: its one actor; EIPO: pi_E's
mean) becomes one ONNX graph from the raw observation, in the sidecar's joint order, to the
action: the env's velocity clip and EIPO's observation normalisation are inside the graph,
and the action is clipped to its bounds. The export is checked before it is written: the ONNX
model run by onnxruntime must equal the torch actor to 1e-5 on 1,000 observations.
"""
import argparse
import sys
import warnings
from pathlib import Path

import numpy as np
import torch
from torch import nn

from ..core.config import ON_POLICY
from ..records.checkpoints import load_trained
from .layout import LayoutError, joint_layout
from .sidecar import MODEL, sha256_of, write_sidecar

OPSET = 17
TOLERANCE = 1e-5


class PolicyGraph(nn.Module):
    """Raw observation -> clip (the env's) -> normalise (EIPO's) -> actor -> clip to bounds."""

    def __init__(self, actor, obs_low, obs_high, act_low, act_high, mean=None, std=None):
        super().__init__()
        self.actor = actor
        for name, value in (('obs_low', obs_low), ('obs_high', obs_high), ('act_low', act_low),
                            ('act_high', act_high)):
            self.register_buffer(name, torch.as_tensor(value, dtype=torch.float32))
        self.normalise = mean is not None
        if self.normalise:
            self.register_buffer('mean', torch.as_tensor(mean, dtype=torch.float32))
            self.register_buffer('std', torch.as_tensor(std, dtype=torch.float32))

    def forward(self, observation):
        x = torch.clamp(observation, self.obs_low, self.obs_high)
        if self.normalise:      # EipoLearner.normalise: (x - mean) / std, clipped to +-10
            x = torch.clamp((x - self.mean) / self.std, -10.0, 10.0)
        return torch.clamp(self.actor(x), self.act_low, self.act_high)


def policy_graph(run_dir):
    """(PolicyGraph, layout, checkpoint, config) of a run directory's checkpoint."""
    cfg, ckpt, learner = load_trained(run_dir, 'export')
    layout = joint_layout(cfg.task)
    act_low = np.array([a['low'] for a in layout['action']], np.float32)
    act_high = np.array([a['high'] for a in layout['action']], np.float32)
    big = np.float32(3e38)
    obs_low = np.array([e.get('clip', [-big, big])[0] for e in layout['observation']], np.float32)
    obs_high = np.array([e.get('clip', [-big, big])[1] for e in layout['observation']],
                        np.float32)
    if cfg.agent.algorithm in ON_POLICY:
        rms = learner.obs_rms
        graph = PolicyGraph(learner.policies['ext'].mean, obs_low, obs_high, act_low, act_high,
                            mean=rms.mean, std=np.sqrt(rms.var + 1e-8))
    else:
        graph = PolicyGraph(learner.actors()[learner.spec.evaluated], obs_low, obs_high,
                            act_low, act_high)
    return graph.eval(), layout, ckpt, cfg


def probe_observations(n, dim, seed=0):
    """Observations to compare the two on: wide enough to reach the clips and the tanh's flat
    ends, as a falling robot's do."""
    return (np.random.default_rng(seed).standard_normal((n, dim)) * 4.0).astype(np.float32)


def max_difference(model_path, graph, observations):
    import onnxruntime as ort
    session = ort.InferenceSession(str(model_path), providers=['CPUExecutionProvider'])
    ours = session.run(None, {'observation': observations})[0]
    with torch.no_grad():
        theirs = graph(torch.as_tensor(observations)).numpy()
    return float(np.abs(ours - theirs).max())


def export(run_dir, out=None):
    """Write out/policy.onnx and out/policy.yaml for run_dir's checkpoint; the sidecar."""
    graph, layout, ckpt, cfg = policy_graph(run_dir)
    out = Path(out or Path(run_dir) / 'policy')
    out.mkdir(parents=True, exist_ok=True)
    model = out / MODEL
    obs_dim = len(layout['observation'])
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')     # the TorchScript exporter's deprecation notes
        torch.onnx.export(graph, (torch.zeros(1, obs_dim),), str(model), dynamo=False,
                          input_names=['observation'], output_names=['action'],
                          dynamic_axes={'observation': {0: 'batch'}, 'action': {0: 'batch'}},
                          opset_version=OPSET)
    diff = max_difference(model, graph, probe_observations(1000, obs_dim))
    if not diff <= TOLERANCE:
        model.unlink()
        raise ValueError(f'the ONNX model differs from the torch actor by {diff:.2e} '
                         f'(> {TOLERANCE:g}): not written')
    alg = cfg.agent.algorithm
    return write_sidecar(out, {
        'task': cfg.task, 'algorithm': alg,
        'actor': "pi_E's mean" if alg in ON_POLICY else
        {'exp': 'int (its one actor)'}.get(alg, 'ext'),
        'run_id': str(ckpt.get('run_id') or Path(run_dir).resolve().name),
        'checkpoint_step': int(ckpt['env_steps']),
        'control_period_s': layout['control_period_s'],
        'observation': layout['observation'], 'action': layout['action'],
        'command': {'effort': 'gear x action (N m; a JointGroupEffortController)',
                    'action': "the policy's output, in MuJoCo's ctrl units"},
        'onnx': {'file': MODEL, 'sha256': sha256_of(model), 'input': 'observation',
                 'output': 'action', 'opset': OPSET, 'max_difference_to_torch': diff},
    })


def main(argv=None):
    ap = argparse.ArgumentParser(prog='python -m dexr_ros.export', description=__doc__.split(
        '\n\n')[0])
    ap.add_argument('run_dir', help='a run directory with checkpoint.pt (train or bringup)')
    ap.add_argument('--out', help='where policy.onnx and policy.yaml go (default '
                    'RUN_DIR/policy)')
    args = ap.parse_args(argv)
    try:
        path = export(args.run_dir, args.out)
    except (ValueError, LayoutError, OSError) as e:
        print(f'error: {e}', file=sys.stderr)
        return 2
    print(f'exported {path.parent / MODEL} and {path}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
