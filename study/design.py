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

import math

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


# ---------------------------------------------------------------------- scenario variants
def base_variants(n_planners: int, n_viewpoints: int, repetitions: int, n_variants: int) -> list[int]:
    """The scenario variant of every study slot (planner i, viewpoint j, repetition r; planner-major,
    then viewpoint, then repetition) for participant 0; participant k adds ``variant_shift(k)``.

    A greedy assignment, deterministic: slot by slot, take a variant among those used least so
    far (so within one participant the variants are spread as evenly as possible: counts differ
    by at most one), and among those prefer one this condition has not had yet (its repetitions
    differ while there are variants enough), then one this planner has not had, then one this
    viewpoint has not had; ties go to (i + j + r) mod V onwards. For the default 4 x 2 design and
    4 variants: every variant twice, every viewpoint sees all four, every planner two different.
    """
    if min(n_planners, n_viewpoints, repetitions, n_variants) < 1:
        raise ValueError("the design needs at least one planner, viewpoint, repetition and scenario")
    total = [0] * n_variants
    by_condition: dict[tuple[int, int], list[int]] = {}
    by_planner: dict[int, list[int]] = {}
    by_viewpoint: dict[int, list[int]] = {}
    out = []
    for i in range(n_planners):
        for j in range(n_viewpoints):
            for r in range(repetitions):
                least = min(total)
                prefer = (i + j + r) % n_variants
                v = min((v for v in range(n_variants) if total[v] == least),
                        key=lambda v: (by_condition.get((i, j), []).count(v), by_planner.get(i, []).count(v),
                                       by_viewpoint.get(j, []).count(v), (v - prefer) % n_variants))
                total[v] += 1
                by_condition.setdefault((i, j), []).append(v)
                by_planner.setdefault(i, []).append(v)
                by_viewpoint.setdefault(j, []).append(v)
                out.append(v)
    return out


def order_rows(n: int, ordering: str) -> int:
    """How many different orders the ordering cycles through (1 unless it is a Latin square)."""
    return len(williams_rows(n)) if ordering == "latin_square" and n > 0 else 1


def variant_shift(sequence: int, n_variants: int, n_rows: int = 1) -> int:
    """How far participant ``sequence`` rotates the base variants: (k + k // L) mod V, where
    L = lcm(order rows, V). Any V consecutive participants k = mV .. mV + V - 1 shift by V
    different amounts, so each of them sees each condition on a different variant, and every
    condition is shown on every variant equally often. The extra k // L makes the variant
    independent of the Latin-square row too: over V * L participants every (clip slot,
    position, variant) combination occurs equally often (without it, with 8 rows and 4
    variants, a given position would only ever show two of the variants)."""
    cycle = math.lcm(max(n_rows, 1), n_variants)
    return (sequence + sequence // cycle) % n_variants
