"""The rig's constants that every part of the loop must agree on.

The plant, the estimator and the controller each carry these as parameters of their
own (a node started alone has everything it needs); :func:`disagreements` is the one
check that they describe the same rig, run by every tool that configures a whole loop
(tsm-sim, tsm-launch, the batch).
"""

from __future__ import annotations

import math
from typing import Mapping

# The constant, and where each part keeps it (node, parameter). The quadrature of the
# encoders is the estimator's ×4 by construction (its dead band is π/(2·cpr)).
SHARED = {
    'control period T [s]': 'period',
    'actuator pulley radius r_i [m]': 'r_i',
    'joint pulley radius r_o [m]': 'r_o',
    'encoder cycles per revolution': 'cpr',
}
QUADRATURE = 4


def encoder_resolution(cpr: int, quadrature: int = QUADRATURE) -> float:
    """One count, Δx = 2π/(quadrature·cpr) [rad]; π/7200 for 3600 cpr ×4."""
    return 2.0 * math.pi / (quadrature * cpr)


def disagreements(values: Mapping[str, Mapping[str, float]]) -> list[str]:
    """One line per shared constant whose holders disagree.

    ``values``: constant key (SHARED's values) → {holder name: value}.
    """
    lines = []
    for label, key in SHARED.items():
        held = values.get(key, {})
        if len(set(held.values())) > 1:
            listed = ', '.join(f'{k} = {v:g}' for k, v in held.items())
            lines.append(f'the {label} must be the same everywhere ({listed})')
    return lines
