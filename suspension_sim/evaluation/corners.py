"""
Decentralised control of any vehicle model: one quarter-car law per corner.

Written once in :mod:`suspension_control.nodes.corners` (below the evaluation layer, so that
the controller node runs the same laws per corner as :func:`~.model_run.run_model`); its
names are the evaluation's here.
"""

from suspension_control.nodes.corners import (  # noqa: F401 (the evaluation's names)
    corner_context, corner_gains, corner_laws, CornerView, MASS_GAIN)
