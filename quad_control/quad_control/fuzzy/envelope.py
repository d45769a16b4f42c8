"""
Load-time geometry of membership functions on a universe: pieces, crossings, min-envelope.

Everything here runs once when a system is built, never in the evaluation hot path.
"""

from __future__ import annotations

from bisect import bisect_right
from typing import Optional, Sequence

from quad_control.fuzzy.membership import MembershipFunction, Segment

#: A piece of a function restricted to a universe: (y0, y1, analytic segment), y0 < y1.
Piece = tuple[float, float, Segment]

#: Samples per smooth interval when bracketing crossings of two functions. Two crossings closer
#: than (interval / SAMPLES) can be missed; the curves then nearly touch there, so the effect on
#: any integral is of second order in that gap.
SAMPLES = 64


def pieces_on(mf: MembershipFunction, lo: float, hi: float) -> list[Piece]:
    """Return the analytic pieces of ``mf`` clipped to [lo, hi] (zero-width pieces dropped)."""
    out = []
    for seg in mf.segments:
        y0 = max(seg.x0, lo)
        y1 = min(seg.x1, hi)
        if y1 > y0:
            out.append((y0, y1, seg))
    return out


def _segment_at(pieces: Sequence[Piece], starts: Sequence[float], y: float) -> Segment:
    return pieces[max(bisect_right(starts, y) - 1, 0)][2]


def _bisect_root(seg_f: Segment, seg_g: Segment, u: float, v: float, du: float) -> float:
    """Root of f - g in [u, v] given a sign change (du is the sign of f - g at u)."""
    for _ in range(200):
        mid = 0.5 * (u + v)
        if mid <= u or mid >= v:
            break
        dm = seg_f.value(mid) - seg_g.value(mid)
        if dm == 0.0:
            return mid
        if (dm > 0.0) == (du > 0.0):
            u = mid
        else:
            v = mid
    return 0.5 * (u + v)


def crossings(f: MembershipFunction, g: MembershipFunction, lo: float, hi: float
              ) -> list[float]:
    """Points in (lo, hi) where f - g changes sign (bracketed by sampling, then bisected)."""
    pf, pg = pieces_on(f, lo, hi), pieces_on(g, lo, hi)
    sf, sg = [p[0] for p in pf], [p[0] for p in pg]
    cuts = sorted({lo, hi, *(y for p in pf + pg for y in p[:2])})
    roots: list[float] = []
    for u, v in zip(cuts, cuts[1:]):
        mid = 0.5 * (u + v)
        seg_f, seg_g = _segment_at(pf, sf, mid), _segment_at(pg, sg, mid)
        step = (v - u) / SAMPLES
        ya = u
        da = seg_f.value(ya) - seg_g.value(ya)
        for k in range(1, SAMPLES + 1):
            yb = v if k == SAMPLES else u + k * step
            db = seg_f.value(yb) - seg_g.value(yb)
            if da == 0.0 and db != 0.0 and lo < ya < hi:
                roots.append(ya)
            elif da * db < 0.0:
                roots.append(_bisect_root(seg_f, seg_g, ya, yb, da))
            ya, da = yb, db
    return sorted(set(roots))


def lower_envelope(mfs: Sequence[MembershipFunction], lo: float, hi: float,
                   cross: Optional[dict[tuple[int, int], list[float]]] = None) -> list[Piece]:
    """
    Pieces of min_k mfs[k] on [lo, hi], each piece taken from the minimising function.

    ``cross`` may carry precomputed crossings keyed by index pairs (i, j), i < j.
    """
    all_pieces = [pieces_on(mf, lo, hi) for mf in mfs]
    if len(mfs) == 1:
        return all_pieces[0]
    starts = [[p[0] for p in ps] for ps in all_pieces]
    cuts = {lo, hi}
    for ps in all_pieces:
        cuts.update(y for p in ps for y in p[:2])
    for i in range(len(mfs)):
        for j in range(i + 1, len(mfs)):
            if cross is not None and (i, j) in cross:
                cuts.update(cross[(i, j)])
            else:
                cuts.update(crossings(mfs[i], mfs[j], lo, hi))
    points = sorted(cuts)
    out: list[Piece] = []
    for u, v in zip(points, points[1:]):
        if v <= u:
            continue
        mid = 0.5 * (u + v)
        segs = [_segment_at(ps, st, mid) for ps, st in zip(all_pieces, starts)]
        best = min(segs, key=lambda s: s.value(mid))
        if out and out[-1][2] is best:
            out[-1] = (out[-1][0], v, best)
        else:
            out.append((u, v, best))
    return out
