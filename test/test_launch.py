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
    assert len(executables) == 5, executables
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


def test_launch_sets_the_dds_transport_the_demo_and_the_fault_suite_run_on():
    """The nodes get the DDS transport of make demo and the fault suite unless told otherwise."""
    from psm_tools.bringup import DEFAULT_TRANSPORT, TRANSPORTS
    from psm_tools.demo import build_parser as demo_parser
    from psm_tools.fault_suite import build_parser
    text = LAUNCH.read_text()
    default = re.search(r"'dds_transport', default_value='(\w+)'", text).group(1)
    assert default == DEFAULT_TRANSPORT in TRANSPORTS
    assert default == build_parser().get_default('transport')
    assert default == demo_parser().get_default('transport')
    assert "SetEnvironmentVariable('FASTDDS_BUILTIN_TRANSPORTS', " \
           "LaunchConfiguration('dds_transport'))" in text


def _node_parameter_values() -> dict:
    """Return {(executable, parameter): value expression} of the Node(...) parameter dicts.

    A name bound earlier in generate_launch_description is replaced by the expression it was
    bound to, so that ``{'real_time_factor': rtf}`` shows what ``rtf`` is.
    """
    tree = ast.parse(LAUNCH.read_text())
    bound = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign) and len(node.targets) == 1 \
                and isinstance(node.targets[0], ast.Name):
            bound[node.targets[0].id] = node.value
    out = {}
    for call in ast.walk(tree):
        if not (isinstance(call, ast.Call) and getattr(call.func, 'id', '') == 'Node'):
            continue
        kw = {k.arg: k.value for k in call.keywords}
        for item in getattr(kw.get('parameters'), 'elts', []):
            item = bound.get(getattr(item, 'id', None), item)
            if isinstance(item, ast.Dict):
                for key, value in zip(item.keys, item.values):
                    value = bound.get(getattr(value, 'id', None), value)
                    out[(kw['executable'].value, key.value)] = value
    return out


def test_launch_arguments_reach_typed_parameters_with_their_type():
    """A launch argument that sets a number or a flag is wrapped in ParameterValue(value_type).

    launch writes an argument into the node's parameter file as YAML: ``real_time_factor:=2``
    becomes the integer 2, which a floating-point parameter refuses. Every argument passed to a
    parameter whose spec is not a string must carry the parameter's type.
    """
    from handover_node.decision.parameters import SPECS as PSM
    from handover_node.motion.parameters import SPECS as CONTROLLER
    from handover_node.scene.parameters import SPECS as SCENE
    from sim_bridge.parameters import BRIDGE_SPECS, HUMAN_SPECS
    specs = {'psm_node': PSM, 'handover_controller': CONTROLLER, 'sim_bridge': BRIDGE_SPECS,
             'human_sim': HUMAN_SPECS, 'scene_publisher': SCENE}
    types = {float: 'float', bool: 'bool', int: 'int'}
    values = _node_parameter_values()
    assert values, 'no Node parameters found in the launch file'
    checked = 0
    for (exe, name), expr in values.items():
        if name == 'use_sim_time':
            continue
        spec = {s.name: s for s in specs[exe]}[name]
        kind = type(spec.default)
        if kind in types:
            assert isinstance(expr, ast.Call) and expr.func.id == 'ParameterValue', \
                f'{exe}.{name}: a {kind.__name__} parameter set from a launch argument must be ' \
                'ParameterValue(..., value_type=...)'
            value_type = {k.arg: k.value for k in expr.keywords}['value_type'].id
            assert value_type == types[kind], (exe, name, value_type)
            checked += 1
    assert checked >= 2
