"""Presentation orders: counterbalanced across participants, and stored per participant.

* ``latin_square``: a balanced Latin square (Williams design) over the n study clips. Row r is
  the order for participants r, r + R, r + 2R, ... (R = n rows for even n, 2n for odd n); every
  clip appears once at every position and every clip follows every other clip equally often.
* ``shuffle``: a random permutation per participant from ``numpy.random.default_rng((seed,
  participant sequence number))`` - reproducible from the stored sequence number.
* ``fixed``: the study file's order for everyone.

The practice clip always comes first; the attention check is inserted among the study clips at
the position the study file gives (the middle by default).
"""

from __future__ import annotations

import numpy as np


def williams_rows(n: int) -> list[list[int]]:
    """A balanced Latin square over ``n`` items (n rows for even n, 2n for odd n)."""
    if n < 1:
        raise ValueError("a Latin square needs at least one item")
    first = [0]
    low, high = 1, n - 1
    for k in range(1, n):
        if k % 2:
            first.append(low)
            low += 1
        else:
            first.append(high)
            high -= 1
    rows = [[(x + r) % n for x in first] for r in range(n)]
    if n % 2:
        rows += [list(reversed(row)) for row in rows]
    return rows


def study_order(n: int, sequence: int, ordering: str, seed: int) -> list[int]:
    """Indices 0..n-1 of the study clips in the order participant number ``sequence`` sees them."""
    if ordering == "latin_square":
        rows = williams_rows(n)
        return rows[sequence % len(rows)]
    if ordering == "shuffle":
        return [int(i) for i in np.random.default_rng((seed, sequence)).permutation(n)]
    if ordering == "fixed":
        return list(range(n))
    raise ValueError(f"unknown ordering {ordering!r}; choose latin_square, shuffle or fixed")


def insert_attention(order: list, attention, position: int | None) -> list:
    """Insert the attention-check item at ``position`` (None: the middle) among the study items."""
    at = len(order) // 2 if position is None else min(position, len(order))
    return order[:at] + [attention] + order[at:]
