"""The symmetric bound ``|x| <= bound`` used on commands and actuator outputs.

One place for it because the obvious ``max(-b, min(b, x))`` hides a diverged value:
``min(b, nan)`` returns ``b``, and an overflowed ``inf`` would be clamped like a large number.
"""

from __future__ import annotations

import math


def saturate(x: float, bound: float) -> float:
    """``x`` limited to ``[-bound, bound]`` (``bound`` may be ``inf``).

    A non-finite ``x`` is returned unchanged, so the caller's finiteness check still sees it.
    """
    if -bound <= x <= bound or not math.isfinite(x):
        return x
    return bound if x > 0.0 else -bound
