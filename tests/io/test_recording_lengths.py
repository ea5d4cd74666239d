"""The reader's median segment lengths taken together equal numpy's median of each alone.

``_median_lengths`` stacks lengths of one frame count into one ``numpy.median`` call; each
must be bit for bit ``numpy.median`` of that segment's finite lengths over the frames
given (the unit detection's inputs), with absurd (inf, NaN) frames dropped per segment.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.io.recording import _median_lengths


@settings(max_examples=80, deadline=None)
@given(st.integers(1, 50), st.integers(1, 3), st.integers(0, 2**32 - 1), st.booleans())
def test_stacked_medians_are_each_segments_own(n, k, seed, absurd) -> None:
    rng = np.random.default_rng(seed)
    points = [rng.normal(0, 0.3, (n, 3)) for _ in range(k + 1)]
    if absurd:  # a frame beyond float range in one segment only: it drops out there
        points[0][rng.integers(n)] = [1e308, -1e308, 1e308]
        points[-1][rng.integers(n)] = np.nan
    frames = rng.random(n) < 0.8
    pairs = [(points[i + 1], points[i]) for i in range(k)]
    got = _median_lengths(pairs, frames)
    for (a, b), value in zip(pairs, got, strict=True):
        with np.errstate(over="ignore", invalid="ignore"):
            d = np.sqrt(((a[frames] - b[frames]) ** 2).sum(axis=1))
        d = d[np.isfinite(d)]
        expected = float(np.median(d)) if d.size else float("nan")
        assert (np.isnan(value) and np.isnan(expected)) or value == expected
