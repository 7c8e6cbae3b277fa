"""The algorithm core stays free of ROS: importing all of it must not load rclpy."""
import pkgutil
import subprocess
import sys

import dexr_ros.core

CORE_MODULES = sorted(m.name for m in pkgutil.walk_packages(dexr_ros.core.__path__,
                                                            'dexr_ros.core.'))


def test_core_has_the_expected_modules():
    for name in ('algorithms', 'config', 'evaluation', 'intrinsic', 'networks', 'replay',
                 'serialization', 'tasks', 'td3', 'truncation'):
        assert f'dexr_ros.core.{name}' in CORE_MODULES


def test_no_core_module_imports_rclpy():
    modules = CORE_MODULES + ['dexr_ros.train', 'dexr_ros.records.runio',
                              'dexr_ros.theory.compare', 'dexr_ros.reporting.report']
    code = ('import sys\n' + ''.join(f'import {m}\n' for m in modules)
            + 'bad = sorted(m for m in sys.modules if m.split(".")[0] in '
              '("rclpy", "rcl_interfaces", "dexr_msgs"))\n'
            + 'print(",".join(bad))\n')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == ''
