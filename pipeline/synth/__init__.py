"""Virtual participants with planted, known truth (``hamp synth``).

``hamp synth --out DIR --preset demo|paper --seed N [--noise-mm X] [--set KEY=VALUE ...]``
writes ``DIR/manifest.csv`` (README §Input layout), one Motive-style BVH per trial
(``DIR/<participant>/<task>/…bvh``: 21 joints, Y up, facing +Z, 120 Hz) and
``DIR/ground_truth.json`` (every planted parameter, the planted laws per task, the
participants, one row per trial).

Modules
-------
``presets``
    Every planted parameter (:class:`~pipeline.synth.presets.SynthParams`), the ``demo`` and
    ``paper`` presets and ``--set`` overrides.
``skeleton``
    Anthropometry (Winter 2009 ratios, GB/T 10000-1988 statures) and the 21-joint skeleton
    (Motive or FBX names, m or cm), a :class:`pipeline.io.bvh.BvhSkeleton`.
``motion``
    Minimum-jerk P (eq. 13), cosine-bell Φ and O (eq. 11–12), the per-trial solution of
    the planted R_Φ(R_d) relations, planted HAMP labels, elbow IK from Φ (method.md §Swivel angle).
``generate``
    ``compute_participant``: one participant's trials, frames and joint angles (pure).
``truth``, ``dataset``, ``cli``
    ``ground_truth.json`` / ``manifest.csv``, the process-pool writer (BVH text by
    :func:`pipeline.io.bvh.format_bvh`), the command.

The design and the planted defaults are described in ``docs/decisions.md`` (section
"Virtual participants").
"""
