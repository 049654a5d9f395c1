"""
Benchmark report: tables beside the paper's numbers and the paper's figures, as PNG.

:func:`write_report` takes scored :class:`~suspension_sim.evaluation.record.RunRecord`
(however the runs were produced: in process, on the graph, from a bag) and writes
``report.md``, ``report.html`` and the figures into a directory.

- :mod:`.runs`: which runs, in which order, under which names and colours;
- :mod:`.markup`: the document model, one list of blocks rendered as Markdown and HTML;
- :mod:`.tables`: the tables and the verdicts against the paper;
- :mod:`.verdicts`: who wins and who loses on every score, with the numbers; the actuator
  and full-run tables;
- :mod:`.figures`: the figures, with :mod:`.spectra` (road PSD, FFT beside Welch) and
  :mod:`.actuator`; :mod:`.canvas` is what they share (only these import matplotlib);
- :mod:`.writer`: the report's sections in reading order.
"""

from suspension_sim.evaluation.report.tables import format_score
from suspension_sim.evaluation.report.writer import write_report

__all__ = ['format_score', 'write_report']
