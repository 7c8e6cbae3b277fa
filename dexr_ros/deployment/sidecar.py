"""The sidecar beside an exported policy (policy.yaml), and reading an observation off a
sensor_msgs/JointState by joint name. numpy and yaml only: the deploy node imports no torch.

A sidecar says everything a deployment must agree on with training: the task, the observation
and action by joint name and in order, the action bounds and how an action becomes a command,
the control period the policy was trained at, which run and checkpoint step it came from, and
the ONNX file's sha256 (checked before the model is loaded).
"""
import hashlib
import math
from pathlib import Path

import numpy as np
import yaml

FORMAT = 'dexr_ros.policy/1'
SIDECAR = 'policy.yaml'
MODEL = 'policy.onnx'
# What a command on the forward command controller's topic is: 'effort' = gear x action
# (N m for MuJoCo's motors: a JointGroupEffortController), or 'action' (the policy's output).
COMMAND_UNITS = ('effort', 'action')


class SidecarError(ValueError):
    pass


def sha256_of(path):
    h = hashlib.sha256()
    with open(path, 'rb') as f:
        for chunk in iter(lambda: f.read(1 << 20), b''):
            h.update(chunk)
    return h.hexdigest()


def write_sidecar(policy_dir, fields):
    path = Path(policy_dir) / SIDECAR
    path.write_text(yaml.safe_dump({'format': FORMAT, **fields}, sort_keys=False))
    return path


def load_sidecar(policy_dir):
    """The sidecar of `policy_dir`, checked: its format, every field deployment needs, and
    the ONNX file's sha256. SidecarError with one line saying what is wrong."""
    policy_dir = Path(policy_dir)
    path = policy_dir / SIDECAR
    try:
        side = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as e:
        raise SidecarError(f'cannot read {path}: {e}') from None
    if not isinstance(side, dict) or side.get('format') != FORMAT:
        raise SidecarError(f'{path} is not a {FORMAT} sidecar')
    for key in ('task', 'observation', 'action', 'control_period_s', 'onnx'):
        if key not in side:
            raise SidecarError(f'{path} has no {key!r}')
    period = side['control_period_s']
    if not isinstance(period, (int, float)) or not 0 < period < math.inf:
        raise SidecarError(f'{path}: control_period_s must be a positive number of seconds')
    for entry in side['observation']:
        if entry.get('field') not in ('position', 'velocity') or not entry.get('joint'):
            raise SidecarError(f'{path}: observation entry {entry} names no joint position or '
                               'velocity')
    for entry in side['action']:
        numbers = [entry.get(k) for k in ('low', 'high', 'gear')]
        if not entry.get('joint') or not all(isinstance(x, (int, float)) and math.isfinite(x)
                                             for x in numbers) or numbers[0] > numbers[1]:
            raise SidecarError(f'{path}: action entry {entry} needs a joint, finite low <= '
                               'high and a gear')
    model = policy_dir / side['onnx']['file']
    if not model.is_file():
        raise SidecarError(f'{model} is missing')
    digest = sha256_of(model)
    if digest != side['onnx']['sha256']:
        raise SidecarError(f'{model}: sha256 {digest[:12]}... is not the sidecar\'s '
                           f'{side["onnx"]["sha256"][:12]}...: not the exported model')
    return side


class JointStateReader:
    """The observation vector (float32, the sidecar's order) from a JointState's name,
    position and velocity lists; joints the robot reports beyond the policy's are ignored."""

    def __init__(self, sidecar):
        self.entries = [(e['joint'], e['field']) for e in sidecar['observation']]
        self.joints = sorted({j for j, _ in self.entries})

    def missing(self, names):
        """The policy's joints a JointState with `names` lacks (activation refuses them)."""
        have = set(names)
        return [j for j in self.joints if j not in have]

    def read(self, names, positions, velocities):
        index = {n: i for i, n in enumerate(names)}
        out = np.empty(len(self.entries), np.float32)
        for k, (joint, field) in enumerate(self.entries):
            values = positions if field == 'position' else velocities
            i = index.get(joint)
            if i is None or i >= len(values):
                raise KeyError(f'joint_states has no {field} of {joint}')
            out[k] = values[i]
        if not np.isfinite(out).all():
            raise ValueError('joint_states holds NaN or inf')
        return out


def command_of(sidecar, action, units):
    """The forward command controller's values for `action` (clipped to the bounds first)."""
    low = np.array([a['low'] for a in sidecar['action']], np.float64)
    high = np.array([a['high'] for a in sidecar['action']], np.float64)
    a = np.clip(np.asarray(action, np.float64), low, high)
    if units == 'effort':
        a = a * np.array([e['gear'] for e in sidecar['action']], np.float64)
    return a


def action_of_command(gear, command, units):
    """The inverse of command_of (the stand-in robot turns a command back into MuJoCo's
    ctrl), with `gear` per actuated joint."""
    c = np.asarray(command, np.float64)
    return c / np.asarray(gear, np.float64) if units == 'effort' else c
