"""--precision auto, the default: bf16 where the host has AMX or the device is a GPU, fp32
elsewhere; the run records what auto chose."""
import pytest
import yaml

from dexr_ros.records.host import auto_precision, precision_warning
from dexr_ros.train import main as train_main


def cpuinfo(tmp_path, flags):
    path = tmp_path / f'cpuinfo-{len(flags)}'
    path.write_text(f'processor\t: 0\nmodel name\t: Test CPU\nflags\t\t: {" ".join(flags)}\n')
    return path


def test_auto_is_bf16_with_amx_or_a_gpu_and_fp32_elsewhere(tmp_path):
    amx = cpuinfo(tmp_path, ['avx2', 'avx512f', 'avx512_bf16', 'amx_bf16', 'amx_tile'])
    avx512 = cpuinfo(tmp_path, ['avx2', 'avx512f', 'avx512_bf16'])
    assert auto_precision('cpu', amx) == 'bf16'
    assert auto_precision('cpu', avx512) == 'fp32'
    assert auto_precision('cuda', avx512) == 'bf16'
    assert auto_precision('cpu', tmp_path / 'missing') == 'fp32'


def test_bf16_is_warned_of_where_the_cpu_has_no_bf16_matmul_units(tmp_path):
    avx2 = cpuinfo(tmp_path, ['fma', 'avx2'])
    assert 'no faster than fp32' in precision_warning('bf16', 'cpu', avx2)
    assert precision_warning('fp32', 'cpu', avx2) is None
    assert precision_warning('bf16', 'cuda', avx2) is None
    for flags in (['avx2', 'avx512f', 'avx512_bf16'], ['avx2', 'amx_bf16']):
        assert precision_warning('bf16', 'cpu', cpuinfo(tmp_path, flags)) is None
    assert precision_warning('bf16', 'cpu', tmp_path / 'missing') is None


@pytest.mark.parametrize('given', [['--precision', 'auto'], []])
def test_a_run_with_auto_the_default_records_the_precision_auto_chose(tmp_path, capsys,
                                                                       given):
    out = tmp_path / 'run'
    code = train_main(['--task', 'Hopper', '--algorithm', 'td3', '--steps', '60',
                       '--start-steps', '50', '--eval-every', '0', '--hidden', '8', '8',
                       *given, '--out', str(out), '--no-progress'])
    assert code == 0
    chosen = auto_precision('cpu')                   # this host's answer
    assert f'precision auto: {chosen}' in capsys.readouterr().out
    assert yaml.safe_load((out / 'config.yaml').read_text())['precision'] == chosen
