"""Code style: ament_flake8 (line length 99) over every Python file of the package."""

import pytest
from ament_flake8.main import main_with_errors

from conftest import REPO

PATHS = ['phase_state_machine', 'handover_node', 'sim_bridge', 'psm_tools', 'test',
         'benchmarks', 'launch', 'setup.py']


@pytest.mark.linter
def test_flake8():
    """Check that ament_flake8 reports no error."""
    rc, errors = main_with_errors(argv=[str(REPO / p) for p in PATHS if (REPO / p).exists()])
    assert rc == 0, 'Found %d code style errors / warnings:\n' % len(errors) + '\n'.join(errors)
