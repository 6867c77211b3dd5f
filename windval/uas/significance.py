"""Whether a fitted slope (the tilt curve's ``a``, an axis gain ``k``) is significant.

Apart from :mod:`windval.uas.calibration` so that the dataset API (:mod:`windval.uas.wind`,
which warns with a descriptor whose tilt fit is not) and the calibration (which runs the
dataset API on its flights) do not import each other.
"""

from __future__ import annotations

import numpy as np

from windval.config.aircraft import TiltCalibration

__all__ = ["MIN_T_RATIO", "slope_weakness", "tilt_calibration_weakness"]

#: A fitted slope (the tilt curve's ``a``, an axis gain ``k``) is significant when it is at
#: least this many (autocorrelation-corrected) standard errors away from zero, with the
#: physical sign: about the two-sided 95 % level.
MIN_T_RATIO = 2.0


def slope_weakness(
    name: str, value: float, se: float | None, *, sign: float, r: float | None = None
) -> str | None:
    """Why a fitted slope is not significant, or None when it is.

    A slope is significant when it has the physical ``sign`` and lies at least
    :data:`MIN_T_RATIO` standard errors from zero (the standard errors of this module are
    corrected for autocorrelated windows, so this is a test on the effective number of
    independent windows).

    Parameters
    ----------
    name : str
        The slope's name in the message (``a``, ``k_x``).
    value, se : float
        The slope and its standard error (None or NaN: not testable, None returned).
    sign : float
        +1 or -1: the sign physics requires (more wind, more tilt).
    r : float, optional
        Correlation of the fit, quoted in the message.

    Returns
    -------
    str or None

    Examples
    --------
    >>> slope_weakness("a", 1.592, 1.951, sign=1.0, r=0.13)
    'a = 1.592 ± 1.951 is within 2 standard errors of zero (r 0.13)'
    >>> slope_weakness("a", -9.4, 4.1, sign=1.0)
    'a = -9.4 ± 4.1 has the wrong sign (less tilt in more wind)'
    >>> slope_weakness("a", 22.3, 1.5, sign=1.0) is None
    True
    """
    if se is None or not np.isfinite(se) or not np.isfinite(value):
        return None
    corr = f" (r {r:.2f})" if r is not None and np.isfinite(r) else ""
    if abs(value) < MIN_T_RATIO * se:
        within = f"within {MIN_T_RATIO:g} standard errors of zero"
        return f"{name} = {value:.4g} ± {se:.4g} is {within}{corr}"
    if value * sign <= 0:
        return f"{name} = {value:.4g} ± {se:.4g} has the wrong sign (less tilt in more wind){corr}"
    return None


def tilt_calibration_weakness(calibration: TiltCalibration | None) -> str | None:
    """:func:`slope_weakness` of a descriptor's tilt calibration (None without one)."""
    if calibration is None:
        return None
    return slope_weakness("a", calibration.a.value, calibration.a.se, sign=1.0)
