"""
``report.html`` in a real browser: headless Chromium loads every figure, no broken link.

Debian's ``chromium`` (``.ci/run`` installs it); skipped, saying so, where it is absent.
The page is opened twice from a fresh profile: once with a probe script appended (a copy
of the page) that reports each image's loaded size and each link into the DOM, which
``--dump-dom`` prints; once as it is, for a screenshot that must show something.
"""

import dataclasses
import json
from pathlib import Path
import re
import shutil
import subprocess
from urllib.parse import unquote, urlparse

import matplotlib.image
import numpy as np
import pytest
from suspension_sim.evaluation.report import write_report
from suspension_sim.evaluation.scores import full_score_result, performance_gains
from suspension_sim.evaluation.simulate import run
from suspension_sim.params import load_plant
from suspension_sim.scenario import load_scenario

CHROMIUM = shutil.which('chromium') or '/usr/bin/chromium'
FLAGS = ('--headless', '--no-sandbox', '--disable-gpu', '--disable-background-networking',
         '--disable-component-update', '--disable-sync', '--no-first-run')
PROBE = """<script>
window.addEventListener('load', () => {
  const images = [...document.images].map(i => ({src: i.getAttribute('src'),
    complete: i.complete, width: i.naturalWidth, height: i.naturalHeight}));
  const links = [...document.querySelectorAll('a[href]')].map(a => a.getAttribute('href'));
  const ids = [...document.querySelectorAll('[id]')].map(e => e.id);
  const out = document.createElement('pre');
  out.id = 'probe-result';
  out.textContent = JSON.stringify({images, links, ids});
  document.body.appendChild(out);
});
</script>
"""

pytestmark = pytest.mark.skipif(
    not Path(CHROMIUM).is_file(),
    reason=f'headless Chromium not installed ({CHROMIUM}); apt-get install chromium')


@pytest.fixture(scope='module')
def report(tmp_path_factory):
    """Write a report of three short bump runs (in-process) with its figures."""
    plant = load_plant()
    scenario = dataclasses.replace(load_scenario('bump'), duration=1.5)
    runs = []
    for controller in ('passive', 'tdc', 'skyhook'):
        record = run(scenario, controller, plant=plant)
        record.scores = full_score_result(record, plant)
        record.meta['mass_schedule'] = 'nominal'
        runs.append(record)
    for record in runs[1:]:
        record.meta['performance_gains'] = performance_gains(record.scores, runs[0].scores)
    out = tmp_path_factory.mktemp('report')
    return out, write_report(out, runs, title='Browser check')


def chromium(tmp_path: Path, *args: str) -> subprocess.CompletedProcess:
    profile = tmp_path / 'profile'
    profile.mkdir(exist_ok=True)
    return subprocess.run([CHROMIUM, *FLAGS, f'--user-data-dir={profile}', *args],
                          capture_output=True, text=True, timeout=180)


def test_every_figure_loads_and_every_link_resolves(report, tmp_path):
    out, written = report
    page = (out / 'report.html').read_text(encoding='utf-8')
    probe = out / 'probe.html'      # beside the page: the same relative paths
    probe.write_text(page.replace('</body>', PROBE + '</body>'), encoding='utf-8')
    proc = chromium(tmp_path, '--virtual-time-budget=20000', '--dump-dom', probe.as_uri())
    found = re.search(r'<pre id="probe-result">(.*?)</pre>', proc.stdout, re.S)
    assert found, proc.stderr[-2000:]
    result = json.loads(found.group(1).replace('&quot;', '"').replace('&amp;', '&'))
    images = result['images']
    assert sorted(Path(i['src']).name for i in images) == sorted(
        Path(p).name for p in written['figures'])
    broken = [i['src'] for i in images if not (i['complete'] and i['width'] > 0)]
    assert not broken, f'images that did not load: {broken}'
    for href in result['links']:
        target = urlparse(href)
        if target.scheme in ('http', 'https', 'mailto'):
            continue        # no network in tests: outside links are not followed
        if href.startswith('#'):
            assert href[1:] in result['ids'], f'no anchor for {href}'
        else:
            assert (out / unquote(target.path)).exists(), f'broken link {href}'


def test_a_screenshot_of_the_page_shows_it(report, tmp_path):
    out, _ = report
    shot = tmp_path / 'report.png'
    proc = chromium(tmp_path, '--virtual-time-budget=20000', '--window-size=1280,4000',
                    f'--screenshot={shot}', (out / 'report.html').as_uri())
    assert shot.is_file(), proc.stderr[-2000:]
    pixels = matplotlib.image.imread(shot)
    assert pixels.shape[:2] == (4000, 1280)
    # Not a blank page: text and figures give many distinct colours.
    colours = np.unique((pixels[..., :3] * 255).astype(np.uint8).reshape(-1, 3), axis=0)
    assert len(colours) > 50
