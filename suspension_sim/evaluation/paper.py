"""
The paper's published numbers (paper sections 4.1-4.4) as data.

Only what the paper prints: the bump-road table of section 4.1, the rms reductions it
states for TDANNC on the bump and the random road, and the +25 % bump claim of section 4.4.
Controller keys are the registry names (``passive``, ``pid``, ``tdc``, ``nnc``,
``tdannc``); score keys are those of :data:`suspension_sim.evaluation.scores.SCORES`.
"""

from __future__ import annotations

#: Short reference to the source, for report captions.
SOURCE = 'paper sections 4.1-4.4'

#: Controllers the paper compares, in its order of presentation.
PAPER_CONTROLLERS = ('passive', 'pid', 'tdc', 'nnc', 'tdannc')

#: The paper's bump-road columns as score names, with the paper's own wording. The paper's
#: "highest value" of the body acceleration is read as ``acc_max`` (the largest positive
#: value); it does not say over which window its rms is taken.
BUMP_COLUMNS = {
    'acc_max': 'peak body acceleration',
    'acc_rms': 'rms body acceleration',
    'defl_max': 'max suspension deflection',
    'fdyn_max': 'max dynamic wheel load',
}

#: Bump road (eq. 42), section 4.1: controller -> score -> value (SI).
BUMP = {
    'passive': {'acc_max': 5.4958, 'acc_rms': 2.0695, 'defl_max': 0.0236, 'fdyn_max': 789.0074},
    'pid': {'acc_max': 3.0265, 'acc_rms': 0.8928, 'defl_max': 0.0115, 'fdyn_max': 707.5472},
    'tdc': {'acc_max': 2.9339, 'acc_rms': 0.8267, 'defl_max': 0.0185, 'fdyn_max': 674.7201},
    'nnc': {'acc_max': 2.1086, 'acc_rms': 0.5611, 'defl_max': 0.0149, 'fdyn_max': 627.0944},
    'tdannc': {'acc_max': 1.3275, 'acc_rms': 0.3431, 'defl_max': 0.0103,
               'fdyn_max': 588.6025},
}

#: Bump road, section 4.1: "the rms value of the body acceleration is reduced by the TDANNC
#: by" these percentages against each controller. They follow from :data:`BUMP` except
#: against PID, where the table gives 61.57 % and the text prints 61.67 %.
BUMP_TDANNC_RMS_REDUCTION = {'nnc': 38.85, 'tdc': 58.5, 'pid': 61.67, 'passive': 83.42}

#: Random road (ISO 8608 class D, eq. 44), section 4.3: TDANNC "minimizes the maximum rms
#: values of the sprung mass acceleration" by these percentages against each controller.
#: The paper gives no table for this road; read as the reduction of ``acc_rms``.
RANDOM_TDANNC_RMS_REDUCTION = {'nnc': 26.14, 'tdc': 7.58, 'pid': 49.24, 'passive': 56.51}

#: Random road, section 4.3: the paper states every controller keeps the safety limits.
RANDOM_LIMITS_CLAIM = ('For the tire deflection and dynamic wheel load responses, all '
                       'controllers demonstrate an appropriate restriction that satisfies '
                       'ride safety requirements.')

#: +25 % bump, section 4.4: TDANNC improves ride comfort by this percentage. The paper does
#: not say against which run or on which measure; the report sets it beside the rms gain.
PLUS25_COMFORT_GAIN = 30.25

#: +25 % bump, section 4.4: which controllers keep the rms limits on dynamic wheel load and
#: suspension deflection (True) and which the paper says break one of them (False).
PLUS25_KEEPS_LIMITS = {'pid': False, 'tdc': False, 'nnc': False, 'tdannc': True}

#: +25 % bump, section 4.4, as printed.
PLUS25_CLAIM = ('When the amplitude of the bumpy road surface is raised by 25 %, the '
                'performance advantage of TDANNC is further boosted. While retaining the rms '
                'limitations for dynamic wheel load and suspension deflection, the suggested '
                'controller may improve ride comfort by 30.25 %. However, other controllers '
                'violate the restrictions for dynamic wheel load and/or suspension '
                'deflection.')

#: The paper's qualitative claims per road (sections 4.1-4.4), for the report's text.
CLAIMS = {
    'bump': ('TDANNC has the lowest peak and rms body acceleration, the lowest suspension '
             'deflection and the lowest dynamic wheel load of all controllers (Figs. 4-6, '
             '11).'),
    'sine': ('The body acceleration decays much faster with TDANNC than with the other '
             'controllers (Fig. 7); TDANNC meets all performance criteria (Fig. 12).'),
    'random_d': ('TDANNC has the lowest body acceleration (Fig. 8): rms 26.14 %, 7.58 %, '
                 '49.24 % and 56.51 % lower than NNC, TDC, PID and passive; all controllers '
                 'keep the safety limits (Fig. 13).'),
    'bump_plus25': PLUS25_CLAIM,
}


def tdannc_reduction(scenario: str) -> dict[str, float] | None:
    """Return the paper's rms reductions (%) of TDANNC against each controller, or None."""
    return {'bump': BUMP_TDANNC_RMS_REDUCTION,
            'random_d': RANDOM_TDANNC_RMS_REDUCTION}.get(scenario)
