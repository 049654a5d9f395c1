"""
Every command the README and the docs show exists, with every flag it uses in its --help.

The commands are read from the pages: fenced code blocks and inline code that start with
``suspension`` (or ``.venv/bin/suspension``), ``make``, ``ros2 run active_suspension``,
``.venv/lib/active_suspension/NODE``, ``ros2 launch active_suspension`` or ``python -m
MODULE``, also after a prompt, variables or ``time`` and after ``;``, ``&&`` or ``|``. For
``suspension``, each option must appear as a whole in the subcommand's ``--help``; for a
node, each ``-p NAME:=VALUE`` must be a parameter its ``--help`` lists; for the launch file,
each ``NAME:=VALUE`` one of its arguments; for ``make``, the target must be a rule of the
Makefile; a module run with ``--help`` must exit 0.
"""

import ast
import contextlib
import functools
import io
from pathlib import Path
import re
import shlex
import subprocess
import sys

import pytest
from suspension_sim.app import cli
from suspension_sim.app.graph import MODULES

REPO = Path(__file__).resolve().parents[1]
#: The pages written by hand (docs/benchmarks.md and the experiment's report are generated
#: with the commands that made them, absolute paths included).
PAGES = [REPO / 'README.md', *sorted(p for p in (REPO / 'docs').glob('*.md')
                                     if p.name != 'benchmarks.md')]
FENCE = re.compile(r'^```[a-z]*\n(.*?)^```', re.M | re.S)
INLINE = re.compile(r'`([^`\n]+(?:\n[^`\n]+)?)`')
PYTHONS = ('.venv/bin/python', 'python', 'python3')
STARTS = ('suspension ', '.venv/bin/suspension ', 'make ', 'ros2 run active_suspension ',
          'ros2 launch active_suspension ', '.venv/lib/active_suspension/',
          *(f'{python} -m ' for python in PYTHONS))
OPTION = re.compile(r'^\[?(--?[A-Za-z][\w-]*)')
#: What may stand before a command on its line: a prompt, variables, a wrapper command.
PREFIX = re.compile(r'^(\$\s+|\w+=\S*\s+|(/usr/bin/)?time\s+|timeout\s+\S+\s+)')
LAUNCH = REPO / 'launch' / 'graph.launch.py'


def pieces(line: str) -> list[str]:
    """Return the commands of one line (``a && b; c | d``), each without its prefixes."""
    parts, current, quote = [], '', None
    for char in line:
        if quote:
            quote = None if char == quote else quote
        elif char in '\'"':
            quote = char
        elif char in ';&|':
            parts.append(current)
            current = ''
            continue
        current += char
    parts.append(current)
    out = []
    for part in (p.strip() for p in parts):
        while PREFIX.match(part):
            part = PREFIX.sub('', part, count=1)
        if part:
            out.append(part)
    return out


def commands(text: str) -> list[str]:
    """Return the command lines of a page: code block lines, then inline code."""
    found = []
    for block in FENCE.findall(text):
        for line in block.splitlines():
            if re.search(r'\s#\s*refused\b', line):
                continue        # an example of a command the tool refuses, said so
            line = re.sub(r'\s+#\s.*$', '', line).strip()     # a trailing comment
            found += [c for c in pieces(line) if c.startswith(STARTS)]
    prose = FENCE.sub('', text)
    for span in INLINE.findall(prose):
        span = ' '.join(span.split())
        found += [c for c in pieces(span) if c.startswith(STARTS)]
    return found


def mentions(option: str, text: str) -> bool:
    """Tell whether ``text`` names ``option`` as a whole (``--mass`` is not ``--mass-x``)."""
    return re.search(rf'(?<![\w-]){re.escape(option)}(?![\w-])', text) is not None


@functools.lru_cache(maxsize=None)
def launch_arguments() -> set[str]:
    """Return the argument names ``launch/graph.launch.py`` declares (its ARGUMENTS)."""
    tree = ast.parse(LAUNCH.read_text())
    [table] = [n.value for n in tree.body if isinstance(n, ast.Assign)
               and [t.id for t in n.targets] == ['ARGUMENTS']]
    return {row.elts[0].value for row in table.elts}


def words(command: str) -> list[str]:
    try:
        return shlex.split(command)
    except ValueError:          # an unbalanced quote in a placeholder: split on spaces
        return command.split()


@functools.lru_cache(maxsize=None)
def suspension_help(*subcommand: str) -> str:
    """Return ``suspension SUBCOMMAND... --help``, or '' if it is no subcommand."""
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
        try:
            cli.build_parser().parse_args([*subcommand, '--help'])
        except SystemExit as exit_:
            if exit_.code != 0:
                return ''
    return out.getvalue()


@functools.lru_cache(maxsize=None)
def node_help(module: str) -> tuple[int, str]:
    proc = subprocess.run([sys.executable, '-m', module, '--help'], capture_output=True,
                          text=True, timeout=120)
    return proc.returncode, proc.stdout


def problems_of(command: str) -> list[str]:
    """Return what is wrong with one command line (nothing when all is in --help)."""
    argv = words(command)
    if argv[0] == 'make':
        makefile = (REPO / 'Makefile').read_text()
        variables = dict(re.findall(r'^(\w+) :?= (\S+)$', makefile, re.M))
        for _ in range(3):      # $(TEST_STAMP) is $(VENV)/.stamp-test
            makefile = re.sub(r'\$\((\w+)\)', lambda m: variables.get(m[1], m[0]), makefile)
        rules = re.findall(r'^([\w./-]+):', makefile, re.M)
        return [f'make {t}: no such rule' for t in argv[1:] if t not in rules]
    if argv[0].endswith('suspension'):
        args = argv[1:argv.index('--ros-args')] if '--ros-args' in argv else argv[1:]
        if not args or args[0].startswith('-'):
            return [f'{o}: not in suspension --help' for o in _options(args)
                    if not mentions(o, suspension_help())]
        sub = args[:2] if args[0] == 'bag' and len(args) > 1 else args[:1]
        text = suspension_help(*sub)
        if not text:
            return [f'suspension {" ".join(sub)}: no such command']
        return [f'suspension {" ".join(sub)} {o}: not in its --help'
                for o in _options(args[len(sub):]) if not mentions(o, text)]
    if argv[:2] == ['ros2', 'launch']:
        if argv[3:4] != [LAUNCH.name]:
            return [f'{" ".join(argv[2:4])}: no such launch file']
        return [f'{LAUNCH.name} {a}: no such launch argument' for a in argv[4:]
                if ':=' in a and a.split(':=')[0] not in launch_arguments()]
    if argv[0] == 'ros2' or argv[0].startswith('.venv/lib/active_suspension/'):
        node = argv[3] if argv[0] == 'ros2' else argv[0].rsplit('/', 1)[1]
        if not node:            # the folder itself
            return []
        if node not in MODULES:
            return [f'{node}: no such node']
        return _node_problems(MODULES[node], node, argv)
    if argv[0] in PYTHONS and argv[1:2] == ['-m']:
        module = argv[2]
        if module in MODULES.values():
            return _node_problems(module, module, argv)
        status, text = node_help(module)
        if status != 0:
            return [f'{module} --help: exit status {status}']
        args = argv[3:argv.index('--ros-args')] if '--ros-args' in argv else argv[3:]
        return [f'{module} {o}: not in its --help' for o in _options(args)
                if not mentions(o, text)]
    return []


def _options(args: list[str]) -> list[str]:
    return [m.group(1) for a in args for m in [OPTION.match(a)] if m]


def _node_problems(module: str, node: str, argv: list[str]) -> list[str]:
    status, text = node_help(module)
    if status != 0:
        return [f'{node} --help: exit status {status}']
    declared = set(re.findall(r'^  (\S+) \(', text, re.M))
    names = [argv[i + 1].split(':=')[0] for i, a in enumerate(argv[:-1]) if a == '-p']
    return [f'{node}: -p {name}: not a parameter in its --help' for name in names
            if name not in declared]


@pytest.mark.parametrize('page', PAGES, ids=lambda p: p.name)
def test_every_command_of_the_page_is_in_its_help(page):
    found = commands(page.read_text())
    problems = [f'{page.name}: `{c}`: {p}' for c in found for p in problems_of(c)]
    assert not problems, '\n'.join(problems)


def test_the_readme_shows_the_commands_a_newcomer_needs():
    found = commands((REPO / 'README.md').read_text())
    for needed in ('make install', 'make run', 'make test', 'make docs'):
        assert any(c.startswith(needed) for c in found), needed
    assert any(c.startswith('.venv/bin/suspension graph') for c in found)


def test_a_missing_flag_a_command_a_rule_or_a_parameter_is_found():
    assert problems_of('.venv/bin/suspension graph --scenario bump --no-such-flag') == [
        'suspension graph --no-such-flag: not in its --help']
    assert problems_of('suspension nothing --x') == ['suspension nothing: no such command']
    assert problems_of('suspension bag repair DIR') == []
    assert problems_of('make no-such-rule') == ['make no-such-rule: no such rule']
    assert problems_of('make .venv/.stamp-test docs') == []
    assert problems_of('ros2 run active_suspension plant --ros-args -p nope:=1') == [
        'plant: -p nope: not a parameter in its --help']
    assert problems_of('ros2 run active_suspension plant --ros-args -p scenario:=sine') == []
    assert commands('text `suspension score BAG... [--json]` and\n```sh\nmake x  # why\n```\n'
                    ) == ['make x', 'suspension score BAG... [--json]']
    # An example of a refusal, said so by its comment, is not a command to check.
    assert commands('```text\n$ suspension graph --nope   # refused: a typo\n```\n') == []


def test_a_flag_is_found_whole_and_commands_after_a_prefix_or_a_separator_are_checked():
    # A prefix of a real flag (--sensor of --sensors) is no flag of the command.
    assert problems_of('suspension graph --sensor realistic') == [
        'suspension graph --sensor: not in its --help']
    assert commands('```sh\n$ ROS_DOMAIN_ID=7 /usr/bin/time suspension graph --x && '
                    'make y; python -m m --help | head\n```\n`ulimit -f 1; suspension z`') == [
        'suspension graph --x', 'make y', 'python -m m --help', 'suspension z']
    assert commands("`suspension check-controller --controller-cmd 'python -m m; x'`") == [
        "suspension check-controller --controller-cmd 'python -m m; x'"]
    assert problems_of('python3 -m no_such_module_here --help') == [
        'no_such_module_here --help: exit status 1']
    assert problems_of('python -m suspension_sim.app.ros_params --config-dir config') == []
    assert problems_of('python -m suspension_sim.app.ros_params --config-dirs config') == [
        'suspension_sim.app.ros_params --config-dirs: not in its --help']
    assert problems_of('ros2 launch active_suspension graph.launch.py controller:=tdc') == []
    assert problems_of('ros2 launch active_suspension graph.launch.py sensor:=ideal') == [
        'graph.launch.py sensor:=ideal: no such launch argument']
    assert problems_of('ros2 launch active_suspension nothing.launch.py') == [
        'active_suspension nothing.launch.py: no such launch file']


def test_what_the_pages_commands_write_outside_docs_is_git_ignored():
    written = {m for page in PAGES
               for m in re.findall(r'--(?:out|bag)[ =]([a-z][\w./-]*)', page.read_text())}
    # The docs' own outputs (docs/benchmarks.md, docs/experiment/...) are committed.
    outside = sorted(d for d in written if not d.startswith('docs/'))
    assert {'plots', 'results_mine'} <= set(outside)
    done = subprocess.run(['git', 'check-ignore', '--no-index', *(f'{d}/x' for d in outside)],
                          cwd=REPO, capture_output=True, text=True)
    ignored = {line.rsplit('/', 1)[0] for line in done.stdout.splitlines()}
    assert sorted(set(outside) - ignored) == []


def test_the_readme_names_every_node_executable():
    readme = (REPO / 'README.md').read_text()
    section = readme.split('## The nodes', 1)[1].split('\n## ', 1)[0]
    assert sorted(n for n in MODULES if f'`{n}`' not in section) == []
