"""Docstring style: ament_pep257 over every Python file of the package.

The ament convention, with the summary on the first line of a multi-line docstring (numpydoc
style, D212) instead of the second (D213).
"""

import pytest
from ament_pep257.main import main

from conftest import REPO

PATHS = ['phase_state_machine', 'handover_node', 'sim_bridge', 'psm_tools', 'test',
         'benchmarks', 'launch', 'setup.py']


@pytest.mark.linter
def test_pep257():
    """Check that ament_pep257 reports no error."""
    paths = [str(REPO / p) for p in PATHS if (REPO / p).exists()]
    rc = main(argv=['--add-ignore', 'D213', '--add-select', 'D212', *paths])
    assert rc == 0, 'Found code style errors / warnings'
