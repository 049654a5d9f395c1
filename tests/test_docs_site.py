"""The docs build as a site with ``mkdocs build --strict``: a broken link or anchor fails."""

import os
from pathlib import Path
import re
import subprocess
import sys

import yaml

REPO = Path(__file__).resolve().parents[1]
ENV = {**os.environ, 'NO_MKDOCS_2_WARNING': '1'}     # material's banner, not a warning


def build(config: Path, site: Path) -> subprocess.CompletedProcess:
    # Not -q: it hides the warnings, and strict mode then counts none.
    return subprocess.run([sys.executable, '-m', 'mkdocs', 'build', '--strict', '-f',
                           str(config), '--site-dir', str(site)], capture_output=True,
                          text=True, timeout=300, env=ENV, cwd=config.parent)


def test_the_site_builds_with_strict(tmp_path):
    proc = build(REPO / 'mkdocs.yml', tmp_path / 'site')
    assert proc.returncode == 0, proc.stderr
    assert 'WARNING' not in proc.stderr, proc.stderr
    for page in ('index', 'user-guide/index', 'controller-contract/index',
                 'ros-interfaces/index', 'experiment/report/index'):
        assert (tmp_path / 'site' / f'{page}.html').is_file(), page
    assert (tmp_path / 'site' / 'img' / 'node_graph.svg').is_file()


def test_every_page_is_in_the_navigation():
    config = yaml.safe_load((REPO / 'mkdocs.yml').read_text())

    def pages(nav):
        for item in nav:
            for value in item.values():
                yield from pages(value) if isinstance(value, list) else [value]

    listed = set(pages(config['nav']))
    docs = REPO / config['docs_dir']
    assert listed == {str(p.relative_to(docs)) for p in docs.rglob('*.md')}


def test_a_broken_link_or_anchor_fails_the_build(tmp_path):
    config = yaml.safe_load((REPO / 'mkdocs.yml').read_text())
    config.pop('nav')
    docs = tmp_path / 'docs'
    docs.mkdir()
    (docs / 'b.md').write_text('# B\n\n## Here\n')
    (tmp_path / 'mkdocs.yml').write_text(yaml.safe_dump({**config, 'docs_dir': 'docs'}))
    for link, says in (('b.md#here', None), ('missing.md', 'not found'),
                       ('b.md#nowhere', 'does not contain an anchor'),
                       ('../README.md', 'not found')):
        (docs / 'index.md').write_text(f'# A\n\n[a link]({link})\n')
        proc = build(tmp_path / 'mkdocs.yml', tmp_path / 'site')
        if says is None:
            assert proc.returncode == 0, proc.stderr
        else:
            assert proc.returncode != 0 and re.search(says, proc.stderr), (link, proc.stderr)
