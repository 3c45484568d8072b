"""`colcon build` installs the package where `ros2 run` and the ament index look for it."""

import os
import pathlib
import shutil
import subprocess
import sys

import pytest

from conftest import REPO

IGNORE = shutil.ignore_patterns('.venv', '.git', 'build', 'install', 'log', 'runs', '__pycache__',
                                '*.egg-info', '.pytest_cache')
EXECUTABLES = ['psm_node', 'handover_controller', 'sim_bridge', 'human_sim', 'psm-simulate',
               'psm-bag-play', 'psm-bag-record']


@pytest.fixture(scope='module')
def colcon_install(tmp_path_factory) -> pathlib.Path:
    """Build a copy of the source tree with colcon and return its install prefix."""
    ws = tmp_path_factory.mktemp('ws')
    shutil.copytree(REPO, ws / 'src' / 'psm_handover', ignore=IGNORE)
    bindir = pathlib.Path(sys.executable).parent
    env = dict(os.environ, PATH=f'{bindir}{os.pathsep}{os.environ.get("PATH", "")}')
    proc = subprocess.run(
        [str(bindir / 'colcon'), '--log-base', str(ws / 'log'), 'build',
         '--base-paths', str(ws / 'src'), '--build-base', str(ws / 'build'),
         '--install-base', str(ws / 'install'), '--event-handlers', 'console_direct-'],
        cwd=ws, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return ws / 'install'


def test_executables_installed_for_ros2_run(colcon_install):
    """Console scripts land in lib/psm_handover, where `ros2 run psm_handover X` looks."""
    libexec = colcon_install / 'psm_handover' / 'lib' / 'psm_handover'
    for name in EXECUTABLES:
        assert (libexec / name).is_file(), f'{name} missing under {libexec}'
        assert os.access(libexec / name, os.X_OK)


def test_share_and_ament_index(colcon_install):
    """package.xml, config/ and the ament index marker are installed."""
    share = colcon_install / 'psm_handover' / 'share'
    assert (share / 'psm_handover' / 'package.xml').is_file()
    assert (share / 'ament_index' / 'resource_index' / 'packages' / 'psm_handover').is_file()
    configs = sorted(p.name for p in (share / 'psm_handover' / 'config').glob('*.yaml'))
    sources = sorted(p.name for p in (REPO / 'config').glob('*.yaml'))
    assert configs == sources and configs, configs
