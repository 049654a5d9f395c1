"""The README's benchmark figures are a quote of docs/benchmarks.md, and the docs stand alone."""

import importlib.util
from pathlib import Path
import re
import sys

import pytest

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope='module')
def run_all():
    spec = importlib.util.spec_from_file_location('run_all', REPO / 'benchmarks' / 'run_all.py')
    module = importlib.util.module_from_spec(spec)
    sys.modules['run_all'] = module     # its dataclasses look their module up there
    spec.loader.exec_module(module)
    yield module
    sys.modules.pop('run_all', None)


def test_the_readme_quotes_the_headline_figures_of_docs_benchmarks(run_all):
    readme = (REPO / 'README.md').read_text()
    quote = run_all.headline_quote((REPO / 'docs' / 'benchmarks.md').read_text())
    assert quote in readme, 'README.md: run make bench (or run_all.py --quote-only)'
    assert '| bench_realtime.py |' in quote and '- git revision:' in quote


def test_quote_into_replaces_only_what_lies_between_the_markers(run_all, tmp_path):
    benchmarks = tmp_path / 'benchmarks.md'
    benchmarks.write_text('# Benchmarks\n\n- date: today\n- git revision: `abc`\n\n'
                          '## Headline figures\n\n| a | b |\n|---|---|\n| x | 1 |\n\nrest\n')
    readme = tmp_path / 'README.md'
    readme.write_text(f'before\n{run_all.QUOTE_BEGIN}\nstale | 0 |\n{run_all.QUOTE_END}\nafter\n')
    assert run_all.quote_into(readme, benchmarks)
    text = readme.read_text()
    assert text.startswith('before\n') and text.endswith('\nafter\n')
    assert '| x | 1 |' in text and 'stale' not in text and 'rest' not in text
    assert '- date: today' in text
    readme.write_text('no markers\n')
    assert not run_all.quote_into(readme, benchmarks)


def test_the_docs_point_at_nothing_outside_the_repository():
    for path in [REPO / 'README.md', *sorted((REPO / 'docs').glob('*.md'))]:
        text = path.read_text()
        assert '../shared' not in text, path.name
        assert not re.search(r'\bSPEC section\b', text), path.name
