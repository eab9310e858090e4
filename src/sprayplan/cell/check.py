"""Clearance checks of joint paths: at every sample and on the motion between samples.

Every pair of :class:`~sprayplan.cell.model.CollisionModel` must keep its distance on the
whole motion, not only at the samples (a sample check alone steps over a 5 mm plate at
3.9 m/s). The checker works in three passes, all of them conservative:

1. *Quick bounds*, vectorised over all samples: every robot shape is covered by a few
   spheres and every fixed body by a box, which gives a lower bound of each pair's
   distance at each sample without coal.
2. *Exact distances* (coal, through pinocchio) only where a bound is below what the pair
   needs.
3. *Motion bound* (conservative advancement): on the straight joint-space segment between
   two samples, pair p's distance falls by at most ``|dq| @ weights[p]``; a segment whose
   two end margins add up to more than that bound is clear. Others are bisected, with
   exact distances, until each piece is clear, a violation is found, or the bound is below
   ``resolution`` (the clearance then holds to within half of it).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .model import CollisionModel, PairKind, joint_poses

__all__ = [
    "ClearanceReport",
    "Closest",
    "Offence",
    "are_valid",
    "check_motion",
    "check_samples",
    "is_valid",
    "lower_bounds",
]

_CHUNK_BYTES = 64e6


@dataclass(frozen=True)
class Closest:
    """Where two bodies come closest.

    Attributes:
        body_a: report name of the first shape (``link/shape`` or a fixed body's name).
        body_b: report name of the second.
        index: sample index.
        time: sample time [s] (the index when no times were given).
        distance_m: their distance [m] (padded shapes; negative: penetration depth).
    """

    body_a: str
    body_b: str
    index: int
    time: float
    distance_m: float


@dataclass(frozen=True)
class Offence:
    """A run of samples, or the motion between two samples, where a pair is too close.

    Attributes:
        body_a: report name of the first shape.
        body_b: report name of the second.
        first_index: first sample of the run (for a violation between samples, the sample
            before it).
        last_index: last sample of the run (the sample after it, between samples).
        t_start: time of ``first_index`` [s].
        t_end: time of ``last_index`` [s].
        distance_m: least distance found [m] (negative: penetration depth).
        required_m: the distance the pair must keep there [m].
        between_samples: ``True`` when every sample of the run is clear and the violation
            lies on the motion between them.
    """

    body_a: str
    body_b: str
    first_index: int
    last_index: int
    t_start: float
    t_end: float
    distance_m: float
    required_m: float
    between_samples: bool


@dataclass(frozen=True)
class ClearanceReport:
    """Result of a clearance check.

    Attributes:
        collision_free: every checked pair keeps its distance (at the samples, and between
            them when ``checked_between``).
        min_clearance_m: least distance at the samples between two checked bodies [m]
            (gun-part pairs while spraying are not counted).
        closest: where that least distance is.
        offences: each pair's runs of violations.
        checked_between: the motion between samples was certified too.
        resolution_m: bisection stops below this motion bound [m]; between samples the
            clearance holds to within half of it.
        n_samples: samples checked.
        n_exact: exact pair distances computed (coal calls).
        n_subdivisions: intermediate configurations evaluated between samples.
        n_bounded: samples whose quick bounds were computed (the others are certified by
            the motion bound from their neighbours).
    """

    collision_free: bool
    min_clearance_m: float
    closest: Closest | None
    offences: tuple[Offence, ...]
    checked_between: bool
    resolution_m: float
    n_samples: int
    n_exact: int
    n_subdivisions: int
    n_bounded: int

    def summary(self) -> str:
        """One line for a terminal."""
        where = ""
        if self.closest is not None:
            c = self.closest
            where = f" ({c.body_a} to {c.body_b} at t = {c.time:.4f} s)"
        head = "collision free" if self.collision_free else f"{len(self.offences)} offence(s)"
        return f"{head}; least clearance {self.min_clearance_m * 1e3:.1f} mm{where}"


# ---------------------------------------------------------------------- bounds
def _sphere_pairs(cm: CollisionModel) -> tuple:
    cached = getattr(cm, "_sphere_pairs_cache", None)
    if cached is not None:
        return cached
    spheres, boxes = cm._spheres
    owner, centres, radii, joint = [], [], [], []
    start = []
    for g, (J, c, r) in enumerate(spheres):
        start.append(len(owner))
        owner += [g] * len(r)
        centres.append(c)
        radii.append(r)
        joint += [J] * len(r)
    start.append(len(owner))
    centres_a = np.concatenate(centres)
    radii_a = np.concatenate(radii)
    joint_a = np.array(joint)
    si, sj, self_pid, bi, bsi, env_pid = [], [], [], [], [], []
    for p, (a, b) in enumerate(cm.pairs):
        ra = range(start[a], start[a + 1])
        if b < cm.n_robot:
            rb = range(start[b], start[b + 1])
            for x in ra:
                for y in rb:
                    si.append(x)
                    sj.append(y)
                    self_pid.append(p)
        else:
            for x in ra:
                bsi.append(x)
                bi.append(b - cm.n_robot)
                env_pid.append(p)
    out = (
        centres_a,
        radii_a,
        joint_a,
        np.array(si, int),
        np.array(sj, int),
        np.array(self_pid, int),
        np.array(bsi, int),
        np.array(bi, int),
        np.array(env_pid, int),
        boxes,
    )
    object.__setattr__(cm, "_sphere_pairs_cache", out)
    return out


def lower_bounds(cm: CollisionModel, q: np.ndarray) -> np.ndarray:
    """Lower bounds of every pair's padded distance, from sphere covers and boxes.

    Where the shapes do not touch, the exact distance is never below the bound (where they
    penetrate, both are negative).

    Args:
        cm: the collision model.
        q: (n, nq) configurations.

    Returns:
        (n, P) lower bounds [m].
    """
    q = np.atleast_2d(np.asarray(q, float))
    c_loc, r, J, si, sj, spid, bsi, bi, epid, (bc, bR, bh) = _sphere_pairs(cm)
    per_sample = 8 * 6 * (len(si) + len(bsi) + len(r)) + 1
    chunk = max(1, int(_CHUNK_BYTES // per_sample))
    out = np.empty((len(q), cm.n_pairs))
    rr = (r[si] + r[sj])[:, None]
    rb = r[bsi][:, None]
    for s in range(0, len(q), chunk):
        qs = q[s : s + chunk]
        R, t = joint_poses(cm, qs)
        C = np.einsum("nsij,sj->isn", R[:, J], c_loc) + t[:, J].transpose(2, 1, 0)
        C = np.ascontiguousarray(C)  # (3, S, n): rows gather fast
        lb = np.full((cm.n_pairs, len(qs)), np.inf)
        if len(si):
            d2 = (C[0, si] - C[0, sj]) ** 2
            d2 += (C[1, si] - C[1, sj]) ** 2
            d2 += (C[2, si] - C[2, sj]) ** 2
            d = np.sqrt(d2, out=d2)
            d -= rr
            _rows_min(d, spid, lb)
        if len(bsi):
            rel = [C[k, bsi] - bc[bi, k][:, None] for k in range(3)]
            e2 = np.zeros((len(bsi), len(qs)))
            for k in range(3):  # box axis k: local coordinate, then its excess over the half
                loc = rel[0] * bR[bi, 0, k][:, None]
                loc += rel[1] * bR[bi, 1, k][:, None]
                loc += rel[2] * bR[bi, 2, k][:, None]
                np.abs(loc, out=loc)
                loc -= bh[bi, k][:, None]
                np.maximum(loc, 0.0, out=loc)
                e2 += loc * loc
            d = np.sqrt(e2, out=e2)
            d -= rb
            _rows_min(d, epid, lb)
        out[s : s + chunk] = lb.T
    return out


def _rows_min(values: np.ndarray, pid: np.ndarray, out: np.ndarray) -> None:
    """out[p] = min(out[p], least row of values whose pair id is p); pid (k,) sorted."""
    starts = np.flatnonzero(np.r_[True, pid[1:] != pid[:-1]])
    red = np.minimum.reduceat(values, starts, axis=0)
    np.minimum(out[pid[starts]], red, out=red)
    out[pid[starts]] = red


# ---------------------------------------------------------------------- checks
def is_valid(cm: CollisionModel, q: np.ndarray, gun_on: bool = False) -> bool:
    """Whether configuration ``q`` (nq,) keeps every pair's distance (one C++ call)."""
    return cm.is_valid(q, gun_on)


def _needs(cm: CollisionModel, gun_on: np.ndarray) -> np.ndarray:
    """(n, P) least padded distance each pair must keep at each sample [m]."""
    pad = cm.padding[cm.pairs].sum(axis=1)
    off, on = cm.required_off - pad, cm.required_on - pad
    return np.where(np.asarray(gun_on, bool)[:, None], on, off)


def are_valid(cm: CollisionModel, q: np.ndarray, gun_on: np.ndarray | None = None) -> np.ndarray:
    """Whether each configuration keeps every pair's distance, for many at once.

    Args:
        cm: the collision model.
        q: (n, nq) configurations.
        gun_on: (n,) gun state per configuration (off if ``None``).

    Returns:
        (n,) bool.
    """
    q = np.atleast_2d(np.asarray(q, float))
    gun = np.zeros(len(q), bool) if gun_on is None else np.asarray(gun_on, bool)
    need = _needs(cm, gun)
    lb = lower_bounds(cm, q)
    ok = np.ones(len(q), bool)
    for i in np.flatnonzero((lb < need).any(axis=1)):
        ok[i] = cm.is_valid(q[i], bool(gun[i]))
    return ok


class _Checker:
    """State of one check: the distances known so far and the violations found."""

    def __init__(
        self, cm: CollisionModel, q: np.ndarray, gun_on: np.ndarray, resolution: float, stride: int
    ) -> None:
        self.cm, self.q, self.gun = cm, q, gun_on
        self.resolution = resolution
        self.need = _needs(cm, gun_on)
        self.D = self._strided_bounds(stride)
        self.exact = np.zeros_like(self.D, bool)
        self.n_exact = 0
        self.n_sub = 0
        self.bad: list[tuple[int, int, float, float, bool]] = []  # pair, i, d, need, between

    def _strided_bounds(self, stride: int) -> np.ndarray:
        """(n, P) distance lower bounds at every sample, computed at few of them.

        Quick bounds are computed every ``stride`` samples; a block between two computed
        samples whose end margins cover the motion bound over the block (the sum of the
        segment bounds) needs nothing inside; other blocks are split at their middle until
        blocks are single segments. Samples inside a covered block get the bound implied by
        the nearer end (the distance falls by at most the motion bound).
        """
        cm, q = self.cm, self.q
        n = len(q)
        self.n_bounded = 0
        self.bounded = np.ones(n, bool)
        steps = np.abs(np.diff(q, axis=0)) @ cm.weights.T  # (n-1, P)
        cum = np.vstack([np.zeros(cm.n_pairs), np.cumsum(steps, axis=0)])
        self.cum = cum  # (n, P) motion bound from the first sample, per pair [m]
        if stride <= 1 or n <= 2:
            self.n_bounded = n
            return lower_bounds(cm, q)
        D = np.full((n, cm.n_pairs), np.nan)
        new = np.unique(np.r_[np.arange(0, n, stride), n - 1])
        known = np.zeros(n, bool)
        on_cum = np.r_[0, np.cumsum(self.gun)]
        need_off = _needs(cm, np.zeros(1, bool))[0]
        need_on = _needs(cm, np.ones(1, bool))[0]
        while new.size:
            D[new] = lower_bounds(cm, q[new])
            self.n_bounded += new.size
            known[new] = True
            keys = np.flatnonzero(known)
            a, b = keys[:-1], keys[1:]
            wide = b - a > 1
            a, b = a[wide], b[wide]
            if not a.size:
                break
            # strictest need over each block [a, b]: of the gun states found in it
            any_on = on_cum[b + 1] - on_cum[a] > 0
            any_off = (b + 1 - a) - (on_cum[b + 1] - on_cum[a]) > 0
            block_need = np.maximum(
                np.where(any_on[:, None], need_on, -np.inf),
                np.where(any_off[:, None], need_off, -np.inf),
            )
            ok = ((D[a] - block_need) + (D[b] - block_need) >= cum[b] - cum[a]).all(axis=1)
            new = ((a + b) // 2)[~ok]
        self.bounded = known
        keys = np.flatnonzero(known)
        for i, j in zip(keys[:-1], keys[1:], strict=True):
            if j - i > 1:
                k = np.arange(i + 1, j)
                D[k] = np.maximum(D[i] - (cum[k] - cum[i]), D[j] - (cum[j] - cum[k]))
        return D

    def exact_at(self, i: int, pairs: np.ndarray) -> None:
        pairs = pairs[~self.exact[i, pairs]]
        if pairs.size:
            self.D[i, pairs] = self.cm.padded_distances(self.q[i], pairs)
            self.exact[i, pairs] = True
            self.n_exact += pairs.size

    def samples(self) -> None:
        for i in np.flatnonzero((self.D < self.need).any(axis=1)):
            self.exact_at(i, np.flatnonzero(self.D[i] < self.need[i]))
            for p in np.flatnonzero(self.D[i] < self.need[i]):
                self.bad.append(
                    (int(p), int(i), float(self.D[i, p]), float(self.need[i, p]), False)
                )

    def between(self) -> None:
        cm, q = self.cm, self.q
        if len(q) < 2:
            return
        B = np.abs(np.diff(q, axis=0)) @ cm.weights.T  # (n-1, P)
        need = np.maximum(self.need[:-1], self.need[1:])
        fail = (self.D[:-1] - need) + (self.D[1:] - need) < B - 1e-12
        for i in np.flatnonzero(fail.any(axis=1)):
            pairs = np.flatnonzero(fail[i])
            self.exact_at(i, pairs)
            self.exact_at(i + 1, pairs)
            ma = self.D[i, pairs] - need[i, pairs]
            mb = self.D[i + 1, pairs] - need[i, pairs]
            ends_ok = (ma >= 0) & (mb >= 0)  # a bad end is a sample offence already
            still = ends_ok & (ma + mb < B[i, pairs])
            if still.any():
                p = pairs[still]
                self._bisect(i, q[i], q[i + 1], ma[still], mb[still], p, need[i, p])

    def _bisect(
        self,
        i: int,
        qa: np.ndarray,
        qb: np.ndarray,
        ma: np.ndarray,
        mb: np.ndarray,
        pairs: np.ndarray,
        need: np.ndarray,
    ) -> None:
        half = np.abs(qb - qa) @ self.cm.weights[pairs].T * 0.5
        small = half * 2 < self.resolution
        if small.all():
            return
        keep = ~small
        pairs, ma, mb, need, half = pairs[keep], ma[keep], mb[keep], need[keep], half[keep]
        qm = 0.5 * (qa + qb)
        mm = self.cm.padded_distances(qm, pairs) - need
        self.n_exact += pairs.size
        self.n_sub += 1
        hit = mm < 0
        for k in np.flatnonzero(hit):
            self.bad.append((int(pairs[k]), i, float(mm[k] + need[k]), float(need[k]), True))
        ok = ~hit
        left = ok & (ma + mm < half)
        right = ok & (mm + mb < half)
        if left.any():
            self._bisect(i, qa, qm, ma[left], mm[left], pairs[left], need[left])
        if right.any():
            self._bisect(i, qm, qb, mm[right], mb[right], pairs[right], need[right])

    def closest(self, t: np.ndarray, tol: float) -> Closest | None:
        """Least distance at the samples over the pairs that keep the full clearance.

        Branch and bound on the lower bounds: exact distances in increasing order of bound
        until the next bound is within ``tol`` of the least exact distance found.
        """
        cm = self.cm
        gun_part = np.array([k is PairKind.GUN_PART for k in cm.kinds], bool)
        full = ~(self.gun[:, None] & gun_part[None, :])
        lb = np.where(full, self.D, np.inf)
        if not np.isfinite(lb).any():
            return None
        i, p = np.unravel_index(int(np.argmin(lb)), lb.shape)
        self.exact_at(int(i), np.array([p]))
        best = self.D[i, p]
        flat = lb.ravel()
        cand = np.flatnonzero(flat < best - tol)
        order = cand[np.argsort(flat[cand], kind="stable")]
        P = cm.n_pairs
        where = (int(i), int(p))
        live = lb.copy()
        for idx in order:
            if not flat[idx] < best - tol:
                break
            i, p = divmod(int(idx), P)
            if not live[i, p] < best - tol:
                continue  # pruned by a neighbour's exact distance
            self.exact_at(i, np.array([p]))
            d = self.D[i, p]
            if d < best:
                best, where = d, (i, p)
            # the distance changes by at most the motion bound: samples whose bound from
            # here stays above best - tol cannot hold a smaller distance
            c = self.cum[:, p]
            room = d - (best - tol)
            if room > 0:
                lo = np.searchsorted(c, c[i] - room, side="right")
                hi = np.searchsorted(c, c[i] + room, side="left")
                live[lo:hi, p] = np.maximum(live[lo:hi, p], best - tol)
        i, p = where
        a, b = cm.pair_labels(p)
        return Closest(a, b, i, float(t[i]), float(best))

    def offences(self, t: np.ndarray) -> tuple[Offence, ...]:
        out = []
        by_pair: dict[tuple[int, bool], list[tuple[int, float, float]]] = {}
        for p, i, d, need, between in self.bad:
            by_pair.setdefault((p, between), []).append((i, d, need))
        n = len(self.q)
        for (p, between), items in sorted(by_pair.items()):
            items.sort()
            run = [items[0]]
            for it in items[1:] + [None]:
                if it is not None and it[0] <= run[-1][0] + 1:
                    run.append(it)
                    continue
                a, b = self.cm.pair_labels(p)
                first = run[0][0]
                last = min(run[-1][0] + (1 if between else 0), n - 1)
                worst = min(run, key=lambda x: x[1])
                out.append(
                    Offence(
                        a,
                        b,
                        first,
                        last,
                        float(t[first]),
                        float(t[last]),
                        worst[1],
                        worst[2],
                        between,
                    )
                )
                if it is not None:
                    run = [it]
        out.sort(key=lambda o: (o.first_index, o.body_a, o.body_b))
        return tuple(out)


def _inputs(
    cm: CollisionModel,
    q: np.ndarray,
    gun_on: Sequence[bool] | np.ndarray | None,
    t: np.ndarray | None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    q = np.atleast_2d(np.asarray(q, float))
    if q.shape[1] != cm.nq:
        raise ValueError(f"q must have shape (n, {cm.nq}), got {q.shape}")
    n = len(q)
    gun = np.zeros(n, bool) if gun_on is None else np.asarray(gun_on, bool)
    if gun.shape != (n,):
        raise ValueError(f"gun_on must have shape ({n},), got {gun.shape}")
    tt = np.arange(n, dtype=float) if t is None else np.asarray(t, float)
    if tt.shape != (n,):
        raise ValueError(f"t must have shape ({n},), got {tt.shape}")
    return q, gun, tt


def _report(ch: _Checker, t: np.ndarray, between: bool, tol: float) -> ClearanceReport:
    closest = ch.closest(t, tol)
    offences = ch.offences(t)
    return ClearanceReport(
        collision_free=not offences,
        min_clearance_m=closest.distance_m if closest else float("inf"),
        closest=closest,
        offences=offences,
        checked_between=between,
        resolution_m=ch.resolution,
        n_samples=len(ch.q),
        n_exact=ch.n_exact,
        n_subdivisions=ch.n_sub,
        n_bounded=ch.n_bounded,
    )


def check_samples(
    cm: CollisionModel,
    q: np.ndarray,
    gun_on: Sequence[bool] | np.ndarray | None = None,
    t: np.ndarray | None = None,
) -> ClearanceReport:
    """Check every sample (not the motion between them).

    Args:
        cm: the collision model.
        q: (n, nq) joint positions [rad or m].
        gun_on: (n,) gun state per sample (off if ``None``).
        t: (n,) sample times [s] (the indices if ``None``).
    """
    q, gun, tt = _inputs(cm, q, gun_on, t)
    ch = _Checker(cm, q, gun, 0.0, 1)
    ch.samples()
    return _report(ch, tt, False, 0.0)


def check_motion(
    cm: CollisionModel,
    q: np.ndarray,
    gun_on: Sequence[bool] | np.ndarray | None = None,
    t: np.ndarray | None = None,
    resolution: float = 1e-4,
    stride: int = 16,
    min_clearance_tol: float = 1e-3,
) -> ClearanceReport:
    """Check every sample and the straight joint-space motion between consecutive samples.

    Between two samples the stricter of their two gun states applies.

    Args:
        cm: the collision model.
        q: (n, nq) joint positions [rad or m].
        gun_on: (n,) gun state per sample (off if ``None``).
        t: (n,) sample times [s] (the indices if ``None``).
        resolution: bisection stops where the motion bound of a piece is below this [m].
        stride: quick bounds are computed every ``stride`` samples first, and only where
            the motion bound eats the margin in between (1: at every sample).
        min_clearance_tol: the reported least clearance is within this of the exact least
            distance at the samples [m] (0: exact; costs more coal calls).
    """
    q, gun, tt = _inputs(cm, q, gun_on, t)
    ch = _Checker(cm, q, gun, float(resolution), int(stride))
    ch.samples()
    ch.between()
    return _report(ch, tt, True, float(min_clearance_tol))
