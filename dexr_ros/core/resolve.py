"""The one resolver of a run's configuration (issue 48): RunConfig's defaults, then a file's
values, then flags (or node parameters, or a grid cell's entries), then the defaults the paper
fixes per task where neither set them. `train`, the bringup and every grid cell call it, so
the same file resolves to the same run whichever of them trains it.

A run's own config.yaml holds the RunConfig fields and, beside them, RUN_RECORD_KEYS: how the
run was trained (not what it is), which the commands read back on their own.
"""
from .config import RunConfig, from_dict, paper_start_steps, paper_truncation, replace
from .options import set_path

# What a run directory's config.yaml records beside the RunConfig fields: the matmul precision,
# the device, the size of the population it trained in (the in-process runner) and how often
# the learner node published weights (the graph).
RUN_RECORD_KEYS = ('precision', 'device', 'population', 'weights_every')


def split_record(data, where='the config'):
    """(RunConfig values, record) of a YAML mapping: the run's fields, and the RUN_RECORD_KEYS
    it holds beside them."""
    if not isinstance(data, dict):
        raise ValueError(f'{where} does not hold a mapping of RunConfig fields')
    values = dict(data)
    record = {k: values.pop(k) for k in RUN_RECORD_KEYS if k in values}
    return values, record


def resolve_run(values=None, flags=None, paper_schedule=False):
    """The run's RunConfig: defaults < `values` (a nested mapping of RunConfig fields, a file's)
    < `flags` ({dotted path: value}). Where neither sets them, the warm-up is TD3's own for the
    task (A.1) and the truncation schedule the task's A.5 one over the budget; `paper_schedule`
    takes A.5's even where the values set one. A bad value or key: ValueError naming it."""
    from .tasks import task_info      # builds a user's env once (its time limit, A.1's 1/H)
    values, flags = dict(values or {}), dict(flags or {})
    cfg = from_dict(RunConfig, values)
    for path, value in flags.items():
        if not path.startswith('truncation.'):
            cfg = set_path(cfg, path, value)
    info = task_info(cfg.task)        # an unknown task id: refused with the known ones
    if 'start_steps' not in flags and 'start_steps' not in values:
        cfg = replace(cfg, start_steps=paper_start_steps(cfg.task))
    if paper_schedule or 'truncation' not in values:
        cfg = replace(cfg, truncation=paper_truncation(cfg.task, cfg.steps, cfg.start_steps,
                                                       info.horizon))
    # The schedule's own flags last: they refine whichever schedule applies.
    for path, value in flags.items():
        if path.startswith('truncation.'):
            cfg = set_path(cfg, path, value)
    return cfg.validate()


__all__ = ['RUN_RECORD_KEYS', 'split_record', 'resolve_run']
