"""Where the project's Python lives, for the linter tests."""

from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

#: Every directory (and loose file) of Python source the linters check.
NAMES = ('suspension_msgs_py', 'suspension_sim', 'suspension_control', 'tests', 'benchmarks',
         'launch', 'examples', 'tools', 'setup.py')
LINTED = [ROOT / name for name in NAMES if (ROOT / name).exists()]
