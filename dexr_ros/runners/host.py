"""What machine a number came from: benchmarks print it, grid runs record it (summary.json).

Runs of one seed on CPUs of different models diverge from the first evaluation on (float
reductions differ), so a result page promises bitwise reproduction only on the same CPU model.
"""
import os
import platform


def cpu_description(cpuinfo='/proc/cpuinfo'):
    """'<model name>, <n> cores, <matrix/bf16 units>' from /proc/cpuinfo (Linux), else what
    the platform module says."""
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
    model = model or platform.processor() or platform.machine() or 'unknown CPU'
    units = ('AMX bf16' if 'amx_bf16' in flags else
             'AVX-512 BF16' if 'avx512_bf16' in flags else
             'AVX-512' if 'avx512f' in flags else
             'AVX2' if 'avx2' in flags else '')
    cores = len(os.sched_getaffinity(0)) if hasattr(os, 'sched_getaffinity') else os.cpu_count()
    return ', '.join(x for x in (model, f'{cores} cores', units) if x)
