"""Which joints a task's observation and action are made of, read from its MuJoCo model.

A ros2_control robot reports joints by name (sensor_msgs/JointState) and takes one command per
joint of a forward command controller, so a policy leaves the lab only with its observation
and action spelled by joint name, in order. The layout is checked against the env itself:
rebuilt from the joints' positions and velocities it must equal the env's observation.
"""
import numpy as np

from ..core.config import is_maze
from ..core.tasks import make_task

# gymnasium's MuJoCo v5 locomotion envs: observation = the joints' positions but the first
# (the x of the root, left out so the policy is translation invariant), then every joint's
# velocity, clipped where the env clips it.
VELOCITY_CLIP = {'Hopper': 10.0, 'Walker2d': 10.0, 'HalfCheetah': None}
FREE, BALL, SLIDE, HINGE = 0, 1, 2, 3


class LayoutError(ValueError):
    pass


def _body(task_id):
    body = task_id[len('Sparse'):] if task_id.startswith('Sparse') else task_id
    if is_maze(task_id) or ':' in task_id or body not in VELOCITY_CLIP:
        raise LayoutError(f'{task_id}: export knows the joint layout of '
                          f'{", ".join(sorted(VELOCITY_CLIP))} (dense and Sparse); other tasks '
                          'observe more than joint positions and velocities (contact forces, a '
                          "maze's goal), which no joint_states topic carries")
    return body


def joint_layout(task_id, check_steps=200, seed=0):
    """{'observation': [{'joint', 'field', ('clip')}], 'action': [{'joint', 'low', 'high',
    'gear'}], 'control_period_s'}: the observation and action of `task_id` by joint name,
    checked on `check_steps` random steps of the env."""
    import mujoco
    body = _body(task_id)
    env = make_task(task_id)
    try:
        u = env.unwrapped
        m = u.model
        name = lambda j: mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j)   # noqa: E731
        if any(m.jnt_type[j] not in (SLIDE, HINGE) for j in range(m.njnt)):
            raise LayoutError(f'{task_id}: a joint with more than one degree of freedom')
        clip = VELOCITY_CLIP[body]
        obs = [{'joint': name(j), 'field': 'position'} for j in range(1, m.njnt)]
        obs += [{'joint': name(j), 'field': 'velocity',
                 **({'clip': [-clip, clip]} if clip else {})} for j in range(m.njnt)]
        act = []
        for a in range(m.nu):
            if m.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_JOINT:
                raise LayoutError(f'{task_id}: actuator {a} does not drive one joint')
            low, high = (float(x) for x in m.actuator_ctrlrange[a])
            act.append({'joint': name(int(m.actuator_trnid[a, 0])), 'low': low, 'high': high,
                        'gear': float(m.actuator_gear[a, 0])})
        layout = {'observation': obs, 'action': act, 'control_period_s': float(u.dt)}
        _check(env, layout, check_steps, seed)
        return layout
    finally:
        env.close()


def observation_of(layout, data, model):
    """The observation the layout spells, from MuJoCo's state (what joint_states carries)."""
    import mujoco
    out = []
    for entry in layout['observation']:
        j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, entry['joint'])
        value = data.qpos[model.jnt_qposadr[j]] if entry['field'] == 'position' else \
            data.qvel[model.jnt_dofadr[j]]
        if 'clip' in entry:
            value = np.clip(value, *entry['clip'])
        out.append(value)
    return np.asarray(out, np.float32)


def _check(env, layout, steps, seed):
    u = env.unwrapped
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        ours = observation_of(layout, u.data, u.model)
        if ours.shape != obs.shape or not np.allclose(ours, obs, atol=1e-6):
            raise LayoutError(f'{u.spec.id if u.spec else env}: the joint layout does not '
                              'rebuild the observation')
        obs, _, term, trunc, _ = env.step(rng.uniform(env.action_space.low,
                                                      env.action_space.high))
        if term or trunc:
            obs, _ = env.reset()
