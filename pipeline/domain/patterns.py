"""Human arm motion patterns (HAMPs) as strings, and their connection types (§2.1, §3.2).

A HAMP is the sequence of merged primitive types of a movement (or of one phase) joined by
``-`` (eq. 1: k frames of ΦPO then m frames of PO give ``ΦPO-PO``). Its connection types
(eq. 2) are the ordered pairs ``pi-pi+1`` (i < k) and the terminal ``pk-``, so a HAMP of k
primitives has N_c = k connection types.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pipeline.domain.vocabulary import ACTIVITY_WEIGHTS, PRIMITIVE_TYPES

#: separator between the primitives of a HAMP (and of a connection type)
SEPARATOR = "-"

_TYPES = frozenset(PRIMITIVE_TYPES[1:])


def _check(primitives: tuple[str, ...], what: str) -> tuple[str, ...]:
    bad = [p for p in primitives if p not in _TYPES]
    if not primitives or bad:
        raise ValueError(f"{what}: {bad or 'no primitives'} not primitive types "
                         f"(expected some of {', '.join(PRIMITIVE_TYPES[1:])})")
    return primitives


def parse_hamp(hamp: str) -> tuple[str, ...]:
    """The primitive types of a HAMP in order: ``"ΦPO-PO"`` → ``("ΦPO", "PO")``.

    Raises
    ------
    ValueError
        When a token is not one of the seven non-empty primitive types.
    """
    return _check(tuple(hamp.split(SEPARATOR)), f"HAMP {hamp!r}")


def format_hamp(primitives: Iterable[str]) -> str:
    """The HAMP string of a sequence of primitive types: ``("ΦPO", "PO")`` → ``"ΦPO-PO"``.

    Adjacent equal types are not merged here (see :func:`merge_adjacent`).

    Raises
    ------
    ValueError
        When a type is empty or unknown, or there is none.
    """
    return SEPARATOR.join(_check(tuple(primitives), "primitives"))


def merge_adjacent(labels: Iterable[str]) -> tuple[str, ...]:
    """Runs of equal consecutive labels merged into one (§2.2 step 4); order kept."""
    return tuple(label for label, _ in itertools.groupby(str(x) for x in labels))


def hamp_of_labels(labels: Iterable[str]) -> str:
    """The HAMP of per-frame primitive types: merged (:func:`merge_adjacent`), then joined."""
    return format_hamp(merge_adjacent(labels))


def connection_types(hamp: str) -> tuple[str, ...]:
    """Connection types of a HAMP in order (eq. 2): ``"ΦPO-PO"`` → ``("ΦPO-PO", "PO-")``."""
    tokens = parse_hamp(hamp)
    pairs = [f"{a}{SEPARATOR}{b}" for a, b in itertools.pairwise(tokens)]
    return (*pairs, f"{tokens[-1]}{SEPARATOR}")


def n_connections(hamp: str) -> int:
    """N_c of eq. 2: the number of connection types of a HAMP (= its number of primitives)."""
    return len(parse_hamp(hamp))


def primitive_labels(phi_active: ArrayLike, p_active: ArrayLike,
                     o_active: ArrayLike) -> NDArray[np.str_]:
    """Primitive type of each frame from the three activity flags (any equal shapes).

    ``PRIMITIVE_TYPES[4·Φ + 2·P + O]``: the active elements in the order Φ, P, O, ``""``
    where nothing is active.
    """
    code = sum(w * np.asarray(a, dtype=np.intp)
               for w, a in zip(ACTIVITY_WEIGHTS, (phi_active, p_active, o_active), strict=True))
    return np.asarray(PRIMITIVE_TYPES, dtype=np.str_)[code]
