"""Words of the method: tasks, scopes, the elements Φ, P, O and the primitive types (§2.1).

A primitive type lists the active elements of a frame in the order Φ, P, O (paper eq. 1:
``ΦPO``, ``PO`` ...). Its code is the activity bits 4·Φ + 2·P + O, so
``PRIMITIVE_TYPES[code]`` is the label and code 0 (nothing active) is the empty string.
"""

from __future__ import annotations

#: the two handover tasks of the paper (manifest ``task`` column)
TASKS: tuple[str, ...] = ("pickup", "delivery")
#: the whole movement and its two phases, split at the peak fingertip speed (§3.1)
SCOPES: tuple[str, ...] = ("whole", "1", "2")
#: the two phases alone
PHASES: tuple[str, ...] = ("1", "2")

#: the elements: swivel angle Φ, hand position P, hand orientation O
PHI, POSITION, ORIENTATION = "Φ", "P", "O"
ELEMENTS: tuple[str, ...] = (PHI, POSITION, ORIENTATION)
#: weight of each element of ``ELEMENTS`` in a primitive type's code
ACTIVITY_WEIGHTS: tuple[int, ...] = (4, 2, 1)

#: primitive type of a frame by its activity bits 4·Φ + 2·P + O ("" = nothing active)
PRIMITIVE_TYPES: tuple[str, ...] = tuple(
    "".join(e for e, w in zip(ELEMENTS, ACTIVITY_WEIGHTS, strict=True) if code & w)
    for code in range(8))
#: the primitive type with every element active
FULL: str = PRIMITIVE_TYPES[-1]

#: up-axis labels of a recording's world frame (the axis and its sign)
UP_AXIS_LABELS: tuple[str, ...] = ("+x", "+y", "+z", "-x", "-y", "-z")

#: the arm a recording's movement is made with (a left arm is mirrored into the right's)
ARMS: tuple[str, ...] = ("right", "left")

#: ``trials.status``: read; read but failed a data-quality check; not read
TRIAL_OK, TRIAL_SUSPECT, TRIAL_SKIPPED = "ok", "suspect", "skipped"


def analysed_statuses(include_suspect: bool) -> tuple[str, ...]:
    """The ``trials.status`` values whose trials the analysis takes (``[quality]``)."""
    return (TRIAL_OK, TRIAL_SUSPECT) if include_suspect else (TRIAL_OK,)
