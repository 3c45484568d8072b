"""The launch file for full ROS 2 installs compiles and names only things that exist.

`launch` and `launch_ros` are not installable here, so the file is checked statically: it must
byte-compile, every `executable=` must be a console script of setup.py, every parameter file it
joins onto the config directory must exist in config/.
"""

import ast
import py_compile
import re

from conftest import REPO

LAUNCH = REPO / 'launch' / 'handover.launch.py'


def _console_scripts() -> set:
    setup = (REPO / 'setup.py').read_text()
    return set(re.findall(r"'([\w\-]+) = [\w.]+:\w+'", setup))


def test_launch_file_byte_compiles(tmp_path):
    """The launch file is valid Python."""
    py_compile.compile(str(LAUNCH), cfile=str(tmp_path / 'launch.pyc'), doraise=True)


def test_launch_file_names_existing_executables_and_files():
    """Executables are console scripts; parameter files exist in config/."""
    tree = ast.parse(LAUNCH.read_text())
    executables, files = [], []
    for node in ast.walk(tree):
        if isinstance(node, ast.keyword) and node.arg == 'executable':
            executables.append(node.value.value)
        if isinstance(node, ast.Constant) and isinstance(node.value, str) \
                and node.value.endswith('.yaml'):
            files.append(node.value)
    assert len(executables) == 4, executables
    scripts = _console_scripts()
    assert scripts, 'no console scripts found in setup.py'
    for exe in executables:
        assert exe in scripts, f'{exe} is not a console script of setup.py'
    assert files
    for name in files:
        assert (REPO / 'config' / name).is_file(), f'config/{name} does not exist'


def test_launch_scenario_default_exists():
    """The default scenario argument names a scenario shipped in config/scenarios."""
    text = LAUNCH.read_text()
    default = re.search(r"'scenario', default_value='([\w\-]+)'", text).group(1)
    assert (REPO / 'config' / 'scenarios' / f'{default}.yaml').is_file()
