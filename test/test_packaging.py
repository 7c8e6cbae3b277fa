"""Packaging hygiene: one version, an idempotent set-up, and a colcon workspace build."""
import os
import re
import shutil
import subprocess
from pathlib import Path
import sys
import xml.etree.ElementTree as ET

import pytest

from conftest import REPO

VENV = sys.prefix


def _xml_version(path):
    return ET.parse(path).getroot().findtext('version')


def test_one_version_everywhere():
    setup_version = re.search(r"version='([^']+)'", (REPO / 'setup.py').read_text()).group(1)
    import dexr_ros
    assert _xml_version(REPO / 'package.xml') == setup_version == dexr_ros.__version__
    assert _xml_version(REPO / 'msg_defs' / 'package.xml') == setup_version


def test_every_message_file_is_generated():
    listed = re.findall(r'"msg/(\w+)\.msg"', (REPO / 'msg_defs' / 'CMakeLists.txt').read_text())
    on_disk = sorted(p.stem for p in (REPO / 'msg_defs' / 'msg').glob('*.msg'))
    assert sorted(listed) == on_disk


def test_second_setup_run_rebuilds_nothing():
    out = subprocess.run(['bash', str(REPO / 'tools' / 'setup.sh')], capture_output=True,
                         text=True, env={**os.environ, 'DEXR_VENV': VENV}, timeout=600)
    assert out.returncode == 0, out.stderr
    lines = [ln for ln in out.stdout.splitlines() if ln.startswith('[setup]')]
    assert lines == [f'[setup] ready: {VENV}/bin/python'], out.stdout


def test_setup_names_a_missing_tool(tmp_path):
    # A PATH with python but without cmake: one clear line, not a CMake wall of text.
    bin_dir = tmp_path / 'bin'
    bin_dir.mkdir()
    os.symlink(os.path.realpath(sys.executable), bin_dir / 'python3')
    for tool in ('bash', 'sha256sum', 'cat', 'cut', 'dirname', 'nproc'):
        found = shutil.which(tool)
        if found:
            os.symlink(found, bin_dir / tool)
    out = subprocess.run(['/bin/bash', str(REPO / 'tools' / 'setup.sh')], capture_output=True,
                         text=True, env={'PATH': str(bin_dir), 'HOME': str(tmp_path),
                                         'DEXR_VENV': str(tmp_path / 'venv')}, timeout=60)
    assert out.returncode != 0
    assert "'cmake' not found" in out.stderr
    assert not (tmp_path / 'venv').exists()


@pytest.mark.slow
def test_colcon_builds_both_packages(tmp_path):
    env = {**os.environ, 'AMENT_PREFIX_PATH': VENV, 'CMAKE_PREFIX_PATH': VENV,
           'PATH': f'{VENV}/bin:' + os.environ['PATH']}
    # colcon stops descending at the root package.xml, hence both base paths (DESIGN.md).
    cmd = [f'{VENV}/bin/colcon', 'build', '--base-paths', str(REPO), str(REPO / 'msg_defs'),
           '--build-base', str(tmp_path / 'build'), '--install-base', str(tmp_path / 'install'),
           '--cmake-args', '-DBUILD_TESTING=OFF', f'-DPython3_EXECUTABLE={VENV}/bin/python']
    out = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, env=env,
                         timeout=900)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    assert 'Summary: 2 packages finished' in out.stdout
    install = tmp_path / 'install'
    assert (install / 'dexr_msgs' / 'lib' / 'python3.11' / 'site-packages' / 'dexr_msgs').is_dir()
    share = install / 'dexr_ros' / 'share' / 'dexr_ros'
    assert (share / 'package.xml').is_file()
    assert sorted(p.name for p in (share / 'config').glob('*.yaml')) == \
        sorted(p.name for p in (REPO / 'config').glob('*.yaml'))
    for entry in ('bringup', 'learner', 'sim', 'policy', 'train', 'ctl'):  # ros2 run dexr_ros x
        assert (install / 'dexr_ros' / 'lib' / 'dexr_ros' / entry).is_file(), entry


def test_scripts_on_path_do_not_take_generic_names():
    bin_dir = Path(VENV) / 'bin'
    for name in ('bringup', 'learner', 'sim', 'policy', 'train', 'experiments', 'ctl'):
        assert (bin_dir / f'dexr-{name}').is_file(), name
        assert not (bin_dir / name).exists(), f'{name} would shadow other tools on PATH'


def test_every_command_has_a_console_script_and_its_help_exits_0(capsys):
    """Each `python -m dexr_ros.<command>` (the package top's thin modules, and the benchmarks)
    answers --help with exit 0 and has a console script (issue 40)."""
    import importlib
    text = (REPO / 'setup.py').read_text()
    targets = set(re.findall(r"'(dexr_ros\.[\w.]+):main'", text))
    commands = sorted(p.stem for p in (REPO / 'dexr_ros').glob('*.py') if p.stem != '__init__')
    assert commands and {f'dexr_ros.{c}' for c in commands} <= targets
    benchmarks = [f'benchmarks.{p.stem}' for p in (REPO / 'dexr_ros' / 'benchmarks').glob('*.py')
                  if 'def main' in p.read_text()]
    for name in commands + benchmarks:
        module = importlib.import_module(f'dexr_ros.{name}')
        with pytest.raises(SystemExit) as stop:
            module.main(['--help'])
        assert stop.value.code == 0, name
        assert 'usage:' in capsys.readouterr().out, name


def test_the_benchmarks_share_impl_precision_and_one_output(capsys):
    """learner, population and peers measure the same choices under the same flags (issue 40);
    peers' earlier flags still select what they did."""
    import importlib
    for name in ('learner', 'population', 'peers'):
        with pytest.raises(SystemExit):
            importlib.import_module(f'dexr_ros.benchmarks.{name}').main(['--help'])
        text = capsys.readouterr().out
        for flag in ('--impl', '--precision', '--one-output'):
            assert re.search(rf'{flag}\b', text), (name, flag)
    from dexr_ros.benchmarks.peers import variants
    assert variants(['reference', 'fast', 'compiled'], ['fp32', 'bf16'], ['sum', 'baddbmm']) == [
        ('reference', 'fp32', 'sum'), ('fast', 'fp32', 'sum'), ('fast', 'fp32', 'baddbmm'),
        ('fast', 'bf16', 'sum'), ('compiled', 'fp32', 'sum'), ('compiled', 'fp32', 'baddbmm'),
        ('compiled', 'bf16', 'sum')]
