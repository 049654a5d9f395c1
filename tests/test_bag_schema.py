"""
Schemas as rosbag2 writes them: LocalMessageDefinitionSource's layout (Jazzy).

The expected texts here come from rosbag2's rules and tests, not from the writer's code:
rosbag2's own test case verbatim, a package of edge cases written out by hand, and, for
every type the graph records, a text built in this file from the installed .msg files.
"""

from pathlib import Path
import sys

import pytest
from suspension_msgs_py import bag, topics

SEPARATOR = '=' * 80


def section(name: str, text: str) -> str:
    """One dependency as rosbag2's get_full_text appends it."""
    return f'\n{SEPARATOR}\nMSG: {name}\n{text}'


@pytest.fixture
def fake_share(tmp_path, monkeypatch):
    """Install .msg files into a prefix that AMENT_PREFIX_PATH points to."""
    def install(files: dict[str, str]) -> None:
        for name, text in files.items():
            package, type_name = name.split('/')
            path = tmp_path / 'share' / package / 'msg' / f'{type_name}.msg'
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(text)
        monkeypatch.setenv('AMENT_PREFIX_PATH', str(tmp_path))
    return install


def test_rosbag2s_own_test_case(fake_share):
    # rosbag2_cpp/test/rosbag2_cpp/test_local_message_definition_source.cpp (jazzy),
    # can_find_msg_deps, with rosbag2_test_msgdefs' two .msg files.
    fake_share({'rosbag2_test_msgdefs/BasicMsg': 'float32 c\n',
                'rosbag2_test_msgdefs/ComplexMsg': 'rosbag2_test_msgdefs/BasicMsg b\n'})
    assert bag.message_definition('rosbag2_test_msgdefs/ComplexMsg') == (
        'rosbag2_test_msgdefs/BasicMsg b\n'
        '\n'
        '================================================================================\n'
        'MSG: rosbag2_test_msgdefs/BasicMsg\n'
        'float32 c\n')


def test_dependency_names_order_and_repeats_follow_rosbag2(fake_share):
    top = ('# A comment naming layout_test_msgs/Ignored types\n'
           'Middle[] middles\n'
           'layout_test_msgs/Leaf[3] leaves\n'
           'string<=8 label\n'
           'Leaf[<=2] more\n'
           '  other_msgs/Thing thing  # indented\n'
           'uint8 CONSTANT=1\n')
    middle = 'Leaf leaf\nother_msgs/Thing thing\n'
    fake_share({'layout_test_msgs/Top': top, 'layout_test_msgs/Middle': middle,
                'layout_test_msgs/Leaf': 'float64 x\n', 'other_msgs/Thing': 'int32 y\n'})
    # Top uses Leaf, Middle and Thing (a bare name is of its own package; comments, bounded
    # strings and constants of primitive types name nothing), in name order; Middle's Thing
    # comes inside Middle, and each type once in the whole text.
    assert bag.message_definition('layout_test_msgs/msg/Top') == (
        top + section('layout_test_msgs/Leaf', 'float64 x\n')
        + section('layout_test_msgs/Middle', middle)
        + section('other_msgs/Thing', 'int32 y\n'))


# -- every type of the graph, from the installed .msg files -----------------------------
PRIMITIVES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16',
              'uint16', 'int32', 'uint32', 'int64', 'uint64', 'string'}


def installed_msg(name: str) -> str:
    package, *_, type_name = name.split('/')
    return (Path(sys.prefix) / 'share' / package / 'msg' / f'{type_name}.msg').read_text()


def used_types(text: str, package: str) -> list[str]:
    """List the message types of a .msg text's fields, line by line, sorted, each once."""
    used = set()
    for line in text.splitlines():
        line = line.strip()
        if not line or line.startswith('#'):
            continue
        base = line.split()[0].split('[')[0]
        if '<' in base or base in PRIMITIVES:
            continue
        used.add(base if '/' in base else f'{package}/{base}')
    return sorted(used)


def rosbag2_text(type_name: str) -> tuple[str, list[str]]:
    """(text, dependency names) as get_full_text composes them, with an explicit stack."""
    package = type_name.split('/')[0]
    text = installed_msg(type_name)
    seen: set[str] = set()
    names: list[str] = []
    # Each frame: the dependencies of one definition still to visit, in order.
    stack = [iter(used_types(text, package))]
    while stack:
        name = next(stack[-1], None)
        if name is None:
            stack.pop()
        elif name not in seen:
            seen.add(name)
            names.append(name)
            body = installed_msg(name)
            text += section(name, body)
            stack.append(iter(used_types(body, name.split('/')[0])))
    return text, names


#: The dependency names rosbag2 writes for each type the graph records (Jazzy interfaces).
GRAPH_DEPENDENCIES = {
    'rosgraph_msgs/msg/Clock': ['builtin_interfaces/Time'],
    'sensor_msgs/msg/JointState': ['std_msgs/Header', 'builtin_interfaces/Time'],
    'trajectory_msgs/msg/JointTrajectory': ['std_msgs/Header', 'builtin_interfaces/Time',
                                            'trajectory_msgs/JointTrajectoryPoint',
                                            'builtin_interfaces/Duration'],
    'sensor_msgs/msg/Imu': ['geometry_msgs/Quaternion', 'geometry_msgs/Vector3',
                            'std_msgs/Header', 'builtin_interfaces/Time'],
    'geometry_msgs/msg/WrenchStamped': ['geometry_msgs/Wrench', 'geometry_msgs/Vector3',
                                        'std_msgs/Header', 'builtin_interfaces/Time'],
    'diagnostic_msgs/msg/DiagnosticArray': ['diagnostic_msgs/DiagnosticStatus',
                                            'diagnostic_msgs/KeyValue', 'std_msgs/Header',
                                            'builtin_interfaces/Time'],
}


@pytest.mark.parametrize('type_name', sorted(GRAPH_DEPENDENCIES))
def test_every_graph_type_has_rosbag2s_text(type_name):
    assert type_name in topics.TOPIC_TYPES.values()
    expected, names = rosbag2_text(type_name)
    assert names == GRAPH_DEPENDENCIES[type_name]
    text = bag.message_definition(type_name)
    assert text == expected
    assert '/msg/' not in ''.join(line for line in text.splitlines()
                                  if line.startswith('MSG: '))


def test_the_graph_records_no_other_type():
    assert set(topics.TOPIC_TYPES.values()) == set(GRAPH_DEPENDENCIES)
