"""Data-quality checks of one recording's arm (docs/method.md §Data quality).

Each check measures one number over the analysed span of the recording and compares it with
its accepted values: the median upper-arm (S–E), forearm (E–W) and hand (W–F) lengths
against anthropometric ranges, their spread over the frames (a rigid segment keeps its
length; a marker swap or solver glitch does not), the forearm/upper-arm ratio, the distance
between the two wrists (a right hand that is a copy of the left hand is one track twice),
the share of interpolated frames, gaps too long to fill, and the share of frames on which the
swivel angle is ill-defined. All but the last are *hard*: a trial failing one is
``suspect``. Swivel conditioning is recorded only; the movement it affects gets no ΔΦ
instead (§Swivel conditioning). Arrays in, rows out: nothing here reads files.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


@dataclass(frozen=True)
class QualityCheck:
    """One ``trial_quality`` row: the check, the measured value, its limit, the verdict.

    ``hard`` checks make a failing trial ``suspect``; the others are recorded only.
    """

    check: str
    value: float
    limit: str
    passed: bool
    hard: bool = True

    def row(self) -> tuple[str, float, str, bool]:
        """(check, value, limit, passed) as stored."""
        return self.check, self.value, self.limit, self.passed

    def reason(self) -> str:
        """The failure in words, e.g. ``forearm_ratio 2.1 outside [0.5, 1.5]``."""
        return f"{self.check} {self.value:.3g} outside {self.limit}"


def _between(check: str, value: float, bounds: tuple[float, float], unit: str = ""
             ) -> QualityCheck:
    lo, hi = bounds
    suffix = f" {unit}" if unit else ""
    return QualityCheck(check, value, f"[{lo:g}, {hi:g}]{suffix}",
                        bool(np.isfinite(value) and lo <= value <= hi))


def _at_most(check: str, value: float, limit: float, hard: bool = True) -> QualityCheck:
    return QualityCheck(check, value, f"<= {limit:g}", bool(value <= limit), hard)


def _lengths(a: FloatArray, b: FloatArray) -> FloatArray:
    d = np.linalg.norm(np.asarray(b) - np.asarray(a), axis=1)
    return d[np.isfinite(d)]


def _median(x: FloatArray) -> float:
    return float(np.median(x)) if x.size else float("nan")


def _length_stats(lengths: list[FloatArray]) -> list[tuple[float, float, float]]:
    """(median, 1st, 99th percentile) of each length over its frames (NaN when it has none).

    Lengths of one frame count go through one ``numpy.median`` and one ``numpy.percentile``
    call along the frames of their stack (each row's values are those of a call of its
    own: order statistics and the same interpolation); others are taken one by one.
    """
    if len({x.size for x in lengths}) == 1 and lengths[0].size:
        stack = np.stack(lengths)
        medians = np.median(stack, axis=1)
        p1, p99 = np.percentile(stack, [1.0, 99.0], axis=1)
        return [(float(m), float(a), float(b)) for m, a, b in zip(medians, p1, p99,
                                                                strict=True)]
    stats = []
    for x in lengths:
        if not x.size:
            stats.append((float("nan"),) * 3)
            continue
        a, b = np.percentile(x, [1.0, 99.0])
        stats.append((_median(x), float(a), float(b)))
    return stats


def _spread(median: float, p1: float, p99: float) -> float:
    """(99th − 1st percentile) / median of a length over frames (0 for a rigid segment)."""
    if not median > 0:
        return float("nan")
    return float((p99 - p1) / median)


def quality_checks(shoulder: FloatArray, elbow: FloatArray, wrist: FloatArray,
                   fingertip: FloatArray | None, *, upper_arm_m: tuple[float, float],
                   forearm_m: tuple[float, float], hand_m: tuple[float, float],
                   forearm_ratio: tuple[float, float], max_length_spread: float,
                   min_hand_separation_m: float, max_interpolated_share: float,
                   interpolated: BoolArray, long_gaps: int,
                   other_wrist: FloatArray | None = None,
                   phi_conditioned: BoolArray | None = None,
                   max_ill_share: float = 1.0) -> list[QualityCheck]:
    """The checks of one recording's analysed span (docs/method.md §Data quality).

    Parameters
    ----------
    shoulder, elbow, wrist
        S, E, W over the analysed span (m), shape (N, 3).
    fingertip
        F over the span (m), or None when the recording has no fingertip of its own (F = W,
        or F placed at a fixed length from W): no hand-length checks then.
    upper_arm_m, forearm_m, hand_m, forearm_ratio
        Accepted (lo, hi) of the median lengths (m) and of forearm / upper arm.
    max_length_spread, min_hand_separation_m, max_interpolated_share
        Largest (p99 − p1) / median of a length, smallest median wrist-to-wrist distance
        (m), largest share of filled frames (the ``[quality]`` keys of the same names).
    interpolated
        (N,) frames filled over a gap or glitch.
    long_gaps
        Runs of invalid frames longer than may be interpolated, and stretches cut off by a
        jump that cleaning could not explain (:func:`~pipeline.kinematics.cleaning.clean_tracks`).
    other_wrist
        The opposite arm's wrist (m), (N, 3), or None when the skeleton has none.
    phi_conditioned, max_ill_share
        (N,) frames where Φ is well defined, and the share of ill-defined frames a movement
        may hold (§Swivel conditioning); recorded, not a hard check.
    """
    segments = [_lengths(shoulder, elbow), _lengths(elbow, wrist)]
    if fingertip is not None:
        segments.append(_lengths(wrist, fingertip))
    stats = _length_stats(segments)
    upper_m, fore_m = stats[0][0], stats[1][0]
    checks = [_between("upper_arm_m", upper_m, upper_arm_m, "m"),
              _between("forearm_m", fore_m, forearm_m, "m")]
    if fingertip is not None:
        checks.append(_between("hand_m", stats[2][0], hand_m, "m"))
    checks += [_at_most("upper_arm_spread", _spread(*stats[0]), max_length_spread),
               _at_most("forearm_spread", _spread(*stats[1]), max_length_spread)]
    if fingertip is not None:
        checks.append(_at_most("hand_spread", _spread(*stats[2]), max_length_spread))
    ratio = fore_m / upper_m if upper_m > 0 else float("nan")
    checks.append(_between("forearm_ratio", ratio, forearm_ratio))
    if other_wrist is not None:
        separation = _median(_lengths(wrist, other_wrist))
        checks.append(QualityCheck("hand_separation_m", separation,
                                   f">= {min_hand_separation_m:g} m",
                                   bool(separation >= min_hand_separation_m)))
    n = max(int(np.asarray(interpolated).size), 1)
    checks += [_at_most("interpolated_share", float(np.count_nonzero(interpolated)) / n,
                        max_interpolated_share),
               _at_most("long_gaps", float(long_gaps), 0)]
    if phi_conditioned is not None:
        ill = float(np.count_nonzero(~np.asarray(phi_conditioned, dtype=bool))) / n
        checks.append(_at_most("phi_ill_share", ill, max_ill_share, hard=False))
    return checks


def suspect_reason(checks: list[QualityCheck]) -> str | None:
    """The failed hard checks in words, '; '-joined, or None when all passed."""
    failed = [c.reason() for c in checks if c.hard and not c.passed]
    return "; ".join(failed) or None
