"""What machine a number came from: benchmarks print it, grid runs record it (summary.json).

Runs of one seed on CPUs of different models diverge from the first evaluation on (float
reductions differ), so a result page promises bitwise reproduction only on the same CPU model.
"""
import os
import platform


def _cpuinfo(cpuinfo):
    """(model name, flags) of the first processor in /proc/cpuinfo; ('', set()) elsewhere."""
    model, flags = '', set()
    try:
        with open(cpuinfo) as f:
            for line in f:
                key, _, value = line.partition(':')
                key = key.strip()
                if key == 'model name' and not model:
                    model = value.strip()
                elif key == 'flags' and not flags:
                    flags = set(value.split())
    except OSError:
        pass
    return model, flags


def auto_precision(device='cpu', cpuinfo='/proc/cpuinfo'):
    """What --precision auto means here: bf16 on a GPU or where the CPU has AMX (bf16 matmuls
    5-6x fp32's rate, docs/performance.md), fp32 elsewhere (AVX-512 BF16 gains ~2x on the
    matmuls only, less than the casts cost)."""
    if str(device).startswith('cuda'):
        return 'bf16'
    return 'bf16' if 'amx_bf16' in _cpuinfo(cpuinfo)[1] else 'fp32'


def resolve_precision(precision, device='cpu', on_policy=False, impl='fast'):
    """A run's precision with 'auto' decided: auto_precision where bf16 exists (the TD3
    family's fast and compiled learners), fp32 for eipo and the reference learner."""
    if precision != 'auto':
        return precision
    return auto_precision(device) if not on_policy and impl != 'reference' else 'fp32'


def precision_warning(precision, device='cpu', cpuinfo='/proc/cpuinfo'):
    """A line to warn with where bf16 was asked for on a CPU with neither AMX nor AVX-512
    BF16: there its matmuls run as fp32 products of the bf16 operands (core/stacked.py; torch's
    own bf16 kernel there is ~60x slower than fp32), so bf16 computes bf16's numbers at no gain
    in speed. None elsewhere, and where the flags are unknown."""
    if precision != 'bf16' or not str(device).startswith('cpu'):
        return None
    flags = _cpuinfo(cpuinfo)[1]
    if not flags or flags & {'amx_bf16', 'avx512_bf16'}:
        return None
    return ('bf16 on a CPU without bf16 matmul units (no AMX, no AVX-512 BF16) is no faster '
            "than fp32: its matmuls run in fp32 on the bf16 operands, for bf16's numbers "
            '(--precision auto picks fp32 here)')


def cpu_description(cpuinfo='/proc/cpuinfo'):
    """'<model name>, <n> cores, <matrix/bf16 units>' from /proc/cpuinfo (Linux), else what
    the platform module says."""
    model, flags = _cpuinfo(cpuinfo)
    model = model or platform.processor() or platform.machine() or 'unknown CPU'
    units = ('AMX bf16' if 'amx_bf16' in flags else
             'AVX-512 BF16' if 'avx512_bf16' in flags else
             'AVX-512' if 'avx512f' in flags else
             'AVX2' if 'avx2' in flags else '')
    cores = len(os.sched_getaffinity(0)) if hasattr(os, 'sched_getaffinity') else os.cpu_count()
    return ', '.join(x for x in (model, f'{cores} cores', units) if x)
