"""Strokes over a mesh, from parallel plane sections on the fitted surface (:func:`mesh_strokes`).

Each plane's cut is chained into polylines along the stroke direction (:func:`_plane_chains`);
each piece is resampled on the smooth surface fitted to the mesh, the gun along its normal and
the fan across the strokes (:func:`_surface_frames`), runs on beyond the part (as far as its
fan band still meets the part, :func:`_piece_reach`), and switches the gun where its axis meets
the outline (:func:`_where_axis_meets`), all in :func:`_piece_stroke`.

May import: :mod:`sprayplan.painting.settings`, :mod:`sprayplan.painting.part`, :mod:`.stroke`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import gaussian_filter1d
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation
from trimesh.intersections import mesh_multiplane
from trimesh.transformations import transform_points

from ...errors import PathError
from ..part.kinds import MeshPart
from ..part.surface import SurfaceFit, geodesic_offsets
from ..settings import Brush, Raster
from .stroke import _COUNT_TOL, Stroke, stroke_offsets

__all__ = ["mesh_strokes"]

_MERGE_TOL = 1e-7  # m: section end points closer than this are the same point
_POSITION_SMOOTHING = 0.025  # m: Gaussian sigma of the TCP line along a mesh stroke
_MIN_PIECE = 0.01  # m: a cut piece shorter than this (a corner's touch) is no stroke


def _chains(segments: np.ndarray, faces: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """Polylines from a plane section's segments.

    Args:
        segments: (m, 2, 3) segment end points [m].
        faces: (m,) face of each segment.

    Returns:
        ``(points (q, 3), faces (q - 1,))`` per polyline; a closed loop is returned open
        (its closing segment kept, the first point repeated at the end).
    """
    keep = np.linalg.norm(segments[:, 1] - segments[:, 0], axis=1) > _MERGE_TOL
    segments, faces = segments[keep], faces[keep]
    if not len(segments):
        return []
    ends = segments.reshape(-1, 3)
    pairs = cKDTree(ends).query_pairs(_MERGE_TOL, output_type="ndarray")
    n_ends = len(ends)
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n_ends, n_ends))
    _, node_of = connected_components(graph, directed=False)
    n_nodes = node_of.max() + 1
    position = np.zeros((n_nodes, 3))
    np.add.at(position, node_of, ends)
    position /= np.bincount(node_of, minlength=n_nodes)[:, None]
    edge_nodes = node_of.reshape(-1, 2)
    incident: list[list[int]] = [[] for _ in range(n_nodes)]
    for e, (a, b) in enumerate(edge_nodes):
        if a != b:
            incident[a].append(e)
            incident[b].append(e)
    used = np.zeros(len(edge_nodes), dtype=bool)
    used[edge_nodes[:, 0] == edge_nodes[:, 1]] = True

    def walk(node: int, edge: int) -> tuple[np.ndarray, np.ndarray]:
        nodes, walked = [node], []
        while True:
            used[edge] = True
            walked.append(edge)
            a, b = edge_nodes[edge]
            node = b if a == node else a
            nodes.append(node)
            if len(incident[node]) != 2:
                break
            nxt = [e for e in incident[node] if not used[e]]
            if not nxt:
                break
            edge = nxt[0]
        return position[nodes], faces[walked]

    chains = []
    for start in range(n_nodes):  # open chains: from ends and branch points
        if len(incident[start]) != 2:
            for e in incident[start]:
                if not used[e]:
                    chains.append(walk(start, e))
    for e in range(len(edge_nodes)):  # what is left are closed loops
        if not used[e]:
            chains.append(walk(int(edge_nodes[e, 0]), e))
    return chains


def _smooth(x: np.ndarray, sigma: float) -> np.ndarray:
    """Gaussian smoothing along axis 0 that keeps linear trends at the ends (odd padding)."""
    k = len(x)
    if k < 3 or sigma <= 0.0:
        return x
    m = min(k - 1, int(np.ceil(4.0 * sigma)))
    padded = np.concatenate([2.0 * x[0] - x[m:0:-1], x, 2.0 * x[-1] - x[-2 : -m - 2 : -1]])
    return gaussian_filter1d(padded, sigma, axis=0, mode="nearest")[m : m + k]


def _run_on(line: np.ndarray, ext: np.ndarray, spacing: float) -> np.ndarray:
    """Points beyond the end of ``line`` (k, 3) at distances ``ext``, its curvature fading out.

    The end's tangent ``t`` and curvature vector ``k`` (a quadratic fit over the last 50 mm)
    continue, the curvature fading along a smoothstep over the run-on's length ``L``:
    ``p(e) = p_end + t e + k L^2 (x^2/2 - x^4/4 + x^5/10)`` with ``x = e / L``, whose second
    derivative is ``k (1 - 3 x^2 + 2 x^3)``. A straight run-on would stop the curving at the
    part's edge at once, and the joints would see that as jerk over the part.
    """
    n = min(len(line), max(3, int(round(0.05 / spacing)) + 1))
    tail = line[-n:]
    u = (np.arange(n) - (n - 1)) * spacing  # 0 at the end
    coef = np.polyfit(u, tail, 2) if n >= 3 else np.zeros((3, 3))
    t = coef[1] / max(np.linalg.norm(coef[1]), 1e-12)
    k = 2.0 * coef[0]
    k -= (k @ t) * t  # curvature is normal to the tangent
    length = float(ext[-1])
    x = ext / length
    bend = length**2 * (x**2 / 2 - x**4 / 4 + x**5 / 10)
    return line[-1] + ext[:, None] * t + bend[:, None] * k


def _extend_rotations(
    rotations: Rotation, ext: np.ndarray, spacing: float, ext_after: np.ndarray | None = None
) -> Rotation:
    """The stroke's orientations with run-ons at both ends whose turn rate fades to zero.

    Holding the orientation on the run-on would stop the gun's turning at the part's edge at
    once, and the joints would need an unbounded acceleration there, so the planner would
    slow down over the part. Instead the body-frame turn rate ``w`` at each end fades to zero
    over the run-on of length ``L`` along a smoothstep, ``w (1 - 3 x^2 + 2 x^3)`` with
    ``x = e / L``, so that the turn rate and its derivative are continuous at the edge (the
    joints' jerk stays bounded there): the angle at distance ``e`` is ``w L (x - x^3 + x^4/2)``.
    ``ext`` are the run-on's distances before the start, ``ext_after`` those after the end
    (``ext`` too if ``None``); an empty one is no run-on.
    """

    def angle(e: np.ndarray) -> np.ndarray:  # (n_ext,) [m] times the end rate [rad/m]
        if not len(e):
            return e
        length = float(e[-1])
        x = e / length
        return length * (x - x**3 + 0.5 * x**4)

    ext_after = ext if ext_after is None else ext_after
    w0 = (rotations[0].inv() * rotations[1]).as_rotvec() / spacing
    w1 = (rotations[-2].inv() * rotations[-1]).as_rotvec() / spacing
    parts = [rotations]
    if len(ext):
        parts.insert(0, rotations[0] * Rotation.from_rotvec(-angle(ext)[::-1, None] * w0))
    if len(ext_after):
        parts.append(rotations[-1] * Rotation.from_rotvec(angle(ext_after)[:, None] * w1))
    return Rotation.concatenate(parts) if len(parts) > 1 else rotations


#: The largest outline slant kept (|tan| of the angle): an outline nearly along the stroke.
_MAX_SLANT = 4.0


def _outline_edges(mesh) -> tuple[np.ndarray, np.ndarray]:
    """(m, 3) start and end points of the mesh's outline: the edges of one face only."""
    from trimesh.grouping import group_rows

    edges = mesh.edges_sorted[group_rows(mesh.edges_sorted, require_count=1)]
    return mesh.vertices[edges[:, 0]], mesh.vertices[edges[:, 1]]


def _outline_slant(outline, point: np.ndarray, along: np.ndarray, across: np.ndarray) -> float:
    """``|tan|`` of the angle between the outline nearest ``point`` and the across direction."""
    a, b = outline
    if not len(a):
        return 0.0
    ab = b - a
    t = np.clip(np.einsum("ij,ij->i", point - a, ab) / np.einsum("ij,ij->i", ab, ab), 0.0, 1.0)
    k = int(np.argmin(np.linalg.norm(a + t[:, None] * ab - point, axis=1)))
    edge = ab[k] / np.linalg.norm(ab[k])
    along = along / max(np.linalg.norm(along), 1e-300)
    return float(min(abs(edge @ along) / max(abs(edge @ across), 1e-9), _MAX_SLANT))


def _band_reach(
    outline_c: tuple[np.ndarray, np.ndarray],
    outline_d: tuple[np.ndarray, np.ndarray],
    centre: float,
    half: float,
    ends: tuple[float, float],
    limits: tuple[float, float],
) -> tuple[float, float]:
    """How far beyond a piece's ends along ``d`` the band ``|c - centre| <= half`` meets the part.

    The part within the band reaches furthest along ``d`` on its outline (within the band,
    or where the band's edge lines leave the part, which is on the outline too), so the
    outline's edges are clipped to the band and their spans along ``d`` merged outward from
    each end of the piece while they touch (a separate lobe of the part, beyond a gap, is
    not the piece's to paint), and at most to ``limits`` (halfway to the next piece on the
    same plane: its own run-in paints the rest).

    Args:
        outline_c: the outline edges' end points' coordinates across the strokes [m].
        outline_d: the same along ``d`` [m].
        centre: the stroke's centre line across [m].
        half: the band's half-width [m] (half the fan width).
        ends: the piece's ``(first, last)`` coordinates along ``d`` [m], first < last.
        limits: ``(low, high)`` along ``d`` that the reach stops at [m].

    Returns:
        ``(before, after)``: reach before the first end and after the last, along ``d``
        [m], >= 0.
    """
    (ca, cb), (da, db) = outline_c, outline_d
    if not len(ca):
        return 0.0, 0.0
    dc = cb - ca
    flat = np.abs(dc) < 1e-12
    step = np.where(flat, 1.0, dc)
    t1 = (centre - half - ca) / step
    t2 = (centre + half - ca) / step
    inside = np.abs(ca - centre) <= half
    t_lo = np.where(flat, np.where(inside, 0.0, 1.0), np.clip(np.minimum(t1, t2), 0.0, 1.0))
    t_hi = np.where(flat, np.where(inside, 1.0, 0.0), np.clip(np.maximum(t1, t2), 0.0, 1.0))
    keep = t_lo <= t_hi
    if not keep.any():
        return 0.0, 0.0
    p = da[keep] + t_lo[keep] * (db[keep] - da[keep])
    q = da[keep] + t_hi[keep] * (db[keep] - da[keep])
    lo, hi = np.minimum(p, q), np.maximum(p, q)
    tol = 1e-4  # m: edges sharing an end point touch; the piece's end lies on an edge

    def walk(start: float, lo: np.ndarray, hi: np.ndarray, limit: float) -> float:
        far = start
        for k in np.argsort(lo, kind="stable"):
            if hi[k] <= far:
                continue
            if lo[k] > far + tol:
                break
            far = hi[k]
        return max(min(far, limit) - start, 0.0)

    first, last = ends
    after = walk(last, lo, hi, limits[1])
    before = walk(-first, -hi, -lo, -limits[0])
    return before, after


class _AxisRays:
    """Whether gun axes meet a mesh: rays from the TCP along the gun axis, Moeller-Trumbore.

    A ray meets the mesh when it crosses one of its faces between the TCP and twice the
    standoff; only the faces whose centroid lies within the standoff plus the largest face
    radius of the aim point (``standoff`` along the axis) are tried.
    """

    def __init__(self, mesh, standoff: float) -> None:
        self.tri = np.asarray(mesh.triangles)
        centers = self.tri.mean(axis=1)
        self.tree = cKDTree(centers)
        self.reach = standoff + float(np.max(np.linalg.norm(self.tri - centers[:, None], axis=2)))
        self.standoff = standoff

    def meet(self, origin: np.ndarray, direction: np.ndarray) -> np.ndarray:
        """(k,) bool: the rays from ``origin`` (k, 3) along unit ``direction`` (k, 3)."""
        out = np.zeros(len(origin), dtype=bool)
        middle = origin + self.standoff * direction
        for k, near in enumerate(self.tree.query_ball_point(middle, self.reach)):
            if not near:
                continue
            t = self.tri[near]
            e1, e2 = t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]
            p = np.cross(direction[k], e2)
            det = np.einsum("ij,ij->i", e1, p)
            ok = np.abs(det) > 1e-15
            inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
            rel = origin[k] - t[:, 0]
            u = np.einsum("ij,ij->i", rel, p) * inv
            q = np.cross(rel, e1)
            v = (q @ direction[k]) * inv
            d = np.einsum("ij,ij->i", e2, q) * inv
            inside = (u >= 0.0) & (v >= 0.0) & (u + v <= 1.0)
            out[k] = bool(np.any(ok & inside & (d > 0.0) & (d < 2.0 * self.standoff)))
        return out


#: How far from the section's end along the stroke the gun's axis is looked for where it
#: meets the part's outline [m].
_AXIS_SEARCH = 0.03
_AXIS_BISECTIONS = 12  # halvings of a point step where the axis crosses the outline
#: A crossing this close to the section's end is the section's end [m] (a straight stroke's
#: axis runs along the outline's edge there, and meets it or not by rounding).
_AXIS_SNAP = 1e-5


def _where_axis_meets(
    rays: _AxisRays,
    points: np.ndarray,
    axes: np.ndarray,
    chord: np.ndarray,
    nominal: int,
    entering: bool,
    spacing: float,
) -> float:
    """The arc length along a stroke where its gun axis crosses the part's outline.

    ``points`` (k, 3) and ``axes`` (k, 3) are the stroke's TCP and gun axis, ``chord`` (k,)
    their arc length, ``nominal`` the index of the section's end (where the surface point
    leaves the mesh), ``entering`` whether the stroke comes over the part there (its start)
    or leaves it (its end). Within :data:`_AXIS_SEARCH` of it, the crossing of the axis
    nearest to it (a point whose axis misses next to one whose axis meets the part), found
    to a few micrometres by bisecting the step between them (position and axis interpolated
    linearly); the nominal arc length when there is none (the axis meets the part, or
    misses it, all along the stretch) or the crossing is within :data:`_AXIS_SNAP` of it.
    """
    w = int(np.ceil(_AXIS_SEARCH / spacing))
    lo, hi = max(nominal - w, 0), min(nominal + w, len(points) - 1)
    idx = np.arange(lo, hi + 1)
    meet = rays.meet(points[idx], axes[idx])
    inner = meet[1:] if entering else meet[:-1]
    outer = meet[:-1] if entering else meet[1:]
    steps = np.flatnonzero(inner & ~outer)  # between idx[j] and idx[j + 1]
    if not len(steps):
        return float(chord[nominal])
    j = int(steps[np.argmin(np.abs(idx[steps] + 0.5 - nominal))])
    a, b = idx[j], idx[j + 1]
    f_out, f_in = (0.0, 1.0) if entering else (1.0, 0.0)  # the fractions known to miss / meet
    for _ in range(_AXIS_BISECTIONS):
        f = 0.5 * (f_out + f_in)
        p = points[a] + f * (points[b] - points[a])
        z = axes[a] + f * (axes[b] - axes[a])
        if rays.meet(p[None], (z / np.linalg.norm(z))[None])[0]:
            f_in = f
        else:
            f_out = f
    crossing = float(chord[a] + f_in * (chord[b] - chord[a]))
    return float(chord[nominal]) if abs(crossing - chord[nominal]) <= _AXIS_SNAP else crossing


def mesh_strokes(
    part: MeshPart, brush: Brush, raster: Raster, *, spacing: float = 0.005
) -> tuple[Stroke, ...]:
    """Strokes over a mesh, from parallel plane sections (as noether's plane slicer).

    The painted faces are cut by planes perpendicular to ``across = d x normal`` of the
    principal plane, placed ``pitch`` apart ALONG the surface (on a central section across
    the strokes, :func:`~sprayplan.painting.part.surface.geodesic_offsets`; with
    ``raster.edge_offset``, the layout of :func:`stroke_offsets` along ``across``). Each cut
    is chained into polylines, ordered along ``d``, resampled every ``spacing`` along the
    surface; a piece shorter than the fan is painted as a short stroke (only a touch under
    10 mm is left out). The points are moved onto a smooth surface fitted to the mesh
    (:class:`~sprayplan.painting.part.surface.SurfaceFit`, radius half the fan width, never across
    a sharp edge) and the gun follows its normal, not the facets': the TCP is ``standoff``
    along it (smoothed along the stroke), the gun axis is ``-normal`` and the fan axis
    ``x = tangent x normal``, the tangent pointing along ``+d`` whatever the travel direction:
    computed as ``across`` projected into the tangent plane (the same vector, since the
    section is normal to ``across``, without differentiating the section's points). Each
    stroke runs on for ``overspray`` along its end tangents, the orientation turning at a
    rate that fades to zero (:func:`_extend_rotations`; between two strokes the raster turns
    the gun from the surface's end, :attr:`Stroke.edges`). The gun is on where its axis
    meets the part (:func:`_where_axis_meets`), which the smoothed TCP line and normals put
    a few millimetres beside the section's ends. Strokes on successive planes
    alternate direction (snake order); several pieces on one plane are painted one after the
    other in the plane's direction.

    Args:
        part: the mesh part.
        brush: fan width, standoff, overlap.
        raster: direction (in the principal plane) and overspray.
        spacing: distance between stroke points along the surface [m].

    Returns:
        The strokes, in the order painted.

    Raises:
        ScenarioError: ``brush.fan_width`` wider than the part across the strokes,
            ``raster.direction`` along the normal.
        PathError: no stroke is left (every cut shorter than the fan width).
    """
    if not spacing > 0.0:
        raise PathError(f"spacing must be > 0, got {spacing!r}")
    fm = part.facing_mesh
    outline = _outline_edges(fm)  # where the strokes cross it, how slanted it is
    center, normal = part.center, part.normal
    d, across = raster.axes(normal, part.up, part.right)
    proj = (fm.vertices - center) @ across
    lo, hi = float(proj.min()), float(proj.max())
    if raster.edge_offset is None:  # pitch apart along the surface, not along ``across``
        heights = geodesic_offsets(fm, center, across, d, brush.pitch, brush.fan_width).heights
    else:
        heights = 0.5 * (lo + hi) + stroke_offsets(hi - lo, brush, raster)
    # the smooth surface, not the facets; vertices thinned to radius / 8, so that a coarse mesh
    # (the door's rows are 0.1 m apart) keeps enough neighbours at the part's edge, and all
    # the vertices within the radius count (a nearest-k cut would be a hard edge: jerks)
    radius = 0.5 * brush.fan_width
    sec = _Sections(
        part=part,
        brush=brush,
        raster=raster,
        spacing=spacing,
        outline=outline,
        outline_c=tuple((end - center) @ across for end in outline),
        outline_d=tuple((end - center) @ d for end in outline),
        d=d,
        across=across,
        radius=radius,
        fit=SurfaceFit(fm, radius=radius, sample_spacing=radius / 8, max_neighbours=256),
        rays=_AxisRays(fm, brush.standoff),
    )
    # a stroke whose centre line lies beyond the part's edge (raster.edge_offset > 0) is cut
    # just inside the edge and carried out beyond it, along the surface, by the rest
    inside = min(1e-3, 0.01 * (hi - lo))
    cuts = np.clip(heights, lo + inside, hi - inside)
    beyond = heights - cuts
    lines, to_3d, face_index = mesh_multiplane(fm, center, across, cuts)
    strokes: list[Stroke] = []
    plane_number = 0
    for seg2d, transform, faces, out, height in zip(
        lines, to_3d, face_index, beyond, heights, strict=True
    ):
        if not len(seg2d):
            continue
        chains = _plane_chains(sec, seg2d, transform, faces)
        # the pieces' spans along d on this plane: a piece's reach stops halfway to the next
        spans_d = [((pts[0] - center) @ d, (pts[-1] - center) @ d) for pts, _, _ in chains]
        pieces = [
            (pts[0] @ d, _piece_stroke(sec, pts, fcs, cum, spans_d, float(out), float(height)))
            for pts, fcs, cum in chains
        ]
        if not pieces:
            continue
        pieces.sort(key=lambda item: item[0])
        if plane_number % 2:
            strokes.extend(st.reversed() for _, st in reversed(pieces))
        else:
            strokes.extend(st for _, st in pieces)
        plane_number += 1
    if not strokes:
        raise PathError(
            f"no stroke over {part.source}: every cut is shorter than the fan width "
            f"({brush.fan_width:g} m)"
        )
    return tuple(strokes)


@dataclass(frozen=True, eq=False)
class _Sections:
    """What every piece of a mesh's plane sections needs (:func:`mesh_strokes`).

    ``outline``: the outline's edges (their ends), and ``outline_c``, ``outline_d`` their
    ends' coordinates along ``across`` and ``d`` from the part's centre; ``radius``: the
    surface fit's [m]; ``rays``: the gun axis against the mesh.
    """

    part: MeshPart
    brush: Brush
    raster: Raster
    spacing: float
    outline: tuple
    outline_c: tuple
    outline_d: tuple
    d: np.ndarray
    across: np.ndarray
    radius: float
    fit: SurfaceFit
    rays: _AxisRays

    def run_on(self, length: float) -> np.ndarray:
        """Run-on distances beyond an end [m], every ``spacing``, ``length`` the last."""
        n = int(np.ceil(length / self.spacing - _COUNT_TOL)) if length > 0.0 else 0
        return np.linspace(0.0, length, n + 1)[1:]


def _plane_chains(sec: _Sections, seg2d, transform, faces) -> list:
    """One plane's cut as polylines along ``d``: (points, faces, arc length at each point).

    A corner's touch (a piece shorter than :data:`_MIN_PIECE`) is left out; a piece shorter
    than the fan is still painted.
    """
    flat = np.column_stack([seg2d.reshape(-1, 2), np.zeros(2 * len(seg2d))])
    segments = transform_points(flat, transform).reshape(-1, 2, 3)
    chains = []
    for pts, fcs in _chains(segments, np.asarray(faces)):
        if (pts[-1] - pts[0]) @ sec.d < 0.0:
            pts, fcs = pts[::-1], fcs[::-1]
        cum = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
        if cum[-1] >= _MIN_PIECE:
            chains.append((pts, fcs, cum))
    return chains


def _piece_reach(sec: _Sections, pts, spans_d, height: float) -> tuple[float, float]:
    """How far past each end along the stroke its fan band still meets the part [m]."""
    center, d = sec.part.center, sec.d
    first, last = (pts[0] - center) @ d, (pts[-1] - center) @ d
    below = [b for _, b in spans_d if b <= first + 1e-9 and b < last]
    above = [a for a, _ in spans_d if a >= last - 1e-9 and a > first]
    limit_lo = 0.5 * (first + max(below)) if below else -np.inf
    limit_hi = 0.5 * (last + min(above)) if above else np.inf
    reach_d = _band_reach(
        sec.outline_c, sec.outline_d, height, sec.radius, (first, last), (limit_lo, limit_hi)
    )
    # along d on the surface, to arc length along the stroke's end tangents
    tangents = (pts[1] - pts[0], pts[-1] - pts[-2])
    reach = tuple(
        r / max(abs(t @ d) / max(np.linalg.norm(t), 1e-300), 0.5)
        for r, t in zip(reach_d, tangents, strict=True)
    )
    return tuple(r if r > sec.spacing else 0.0 for r in reach)  # square, within a point


def _surface_frames(sec: _Sections, pts, fcs, cum, out: float):
    """The piece resampled on the fitted surface: (TCP points, gun rotations) [m]."""
    spacing, brush, across = sec.spacing, sec.brush, sec.across
    s = np.linspace(0.0, cum[-1], max(3, int(np.ceil(cum[-1] / spacing)) + 1))
    seg = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(pts) - 2)
    frac = (s - cum[seg]) / np.maximum(cum[seg + 1] - cum[seg], 1e-300)
    surface = pts[seg] + frac[:, None] * (pts[seg + 1] - pts[seg])
    face = fcs[seg]
    # on the fitted surface, along its normal (the facets' staircase of normals would
    # turn the gun in jerks); the fit never crosses a sharp edge
    local = sec.fit.fit(surface, face, iterations=2)
    surface, normals = local.points, local.normals
    # the fit's normal still steps a little as vertices enter and leave its radius:
    # smoothed like the TCP line, else joint 5's third derivative met the jerk cap along
    # every stroke (a sphere's turn rate is kept)
    normals = _smooth(normals, _POSITION_SMOOTHING / spacing)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    tcp = surface + brush.standoff * normals
    if out != 0.0:  # beyond the edge: along the surface's tangent across the stroke
        t_across = across - normals * (normals @ across)[:, None]
        tcp = tcp + out * t_across / np.linalg.norm(t_across, axis=1, keepdims=True)
    # the fan axis: ``across`` in the fitted tangent plane. The section lies in a plane
    # normal to ``across``, so its tangent t is normal to ``across`` and to the normal, and
    # this is exactly ``t x normal``; but it needs no derivative of the section's points,
    # whose facet-scale wobble turned the fan about the gun axis (and joints 4 and 6 crawled
    # paying for it)
    x = across - normals * (normals @ across)[:, None]
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    z = -normals
    frames = np.stack([x, np.cross(z, x), z], axis=2)  # columns x, y, z
    return tcp, Rotation.from_matrix(frames)


def _piece_stroke(sec: _Sections, pts, fcs, cum, spans_d, out: float, height: float) -> Stroke:
    """One piece of a plane's cut as a stroke: on the fitted surface, with its run-ons."""
    spacing = sec.spacing
    reach = _piece_reach(sec, pts, spans_d, height)
    extra = reach if sec.raster.reach else (0.0, 0.0)
    ext_lo = sec.run_on(sec.raster.overspray + extra[0])  # run-on distances before the start
    ext_hi = sec.run_on(sec.raster.overspray + extra[1])  # and after the end
    tcp, rotations = _surface_frames(sec, pts, fcs, cum, out)
    before = _run_on(tcp[::-1], ext_lo, spacing)[::-1] if len(ext_lo) else tcp[:0]
    after = _run_on(tcp, ext_hi, spacing) if len(ext_hi) else tcp[:0]
    points = np.concatenate([before, tcp, after])
    # what is left of the facets reaches the joints as jerk: smooth the TCP line (it
    # moves by about sigma^2 / 2R off the offset surface, 0.1 mm at R = 0.6 m)
    points = _smooth(points, _POSITION_SMOOTHING / spacing)
    rot = _extend_rotations(rotations, ext_lo, spacing, ext_hi)
    chord = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    # the gun goes on and off where its axis meets the part's outline: the section's ends
    # are on it, but the smoothed TCP line and normals aim beside them (outside a jagged
    # rim, where gun-on axes missed the part; inside a convex part, where the gun went off
    # early)
    n_lo = len(ext_lo)
    ends = (n_lo, n_lo + len(tcp) - 1)  # the part's edges, after smoothing
    edges = chord[list(ends)]
    paint = edges
    if out == 0.0:  # (a centre line beyond the part's edge aims beside it by design)
        axes = rot.apply([0.0, 0.0, 1.0])
        paint = [
            _where_axis_meets(sec.rays, points, axes, chord, k, k == ends[0], spacing) for k in ends
        ]
        if not paint[0] < paint[1]:
            paint = edges
    slant = (
        _outline_slant(sec.outline, pts[0], pts[1] - pts[0], sec.across),
        _outline_slant(sec.outline, pts[-1], pts[-1] - pts[-2], sec.across),
    )
    return Stroke(
        points=points,
        rotations=rot,
        paint_start=float(paint[0]),
        paint_end=float(paint[1]),
        slant=slant,
        reach=(float(reach[0]), float(reach[1])),
        edges=(float(edges[0]), float(edges[1])),
    )
