"""Generate test parts for painter6: curved, cornered, holed, ragged and broken meshes.

Every part is placed like the shipped door (``jobs/door.yaml``): in the base frame of a robot
at the origin facing +x, the painted side toward the robot (face normals toward -x), its
apex or centre near ``CENTER = [2.0, 0.0, 1.3]`` m, about 0.6-1.0 m wide (along y) and
0.5-0.8 m tall (along z), triangles of 10-20 mm (a few thousand faces, < 40k).

Each generator is a function returning a :class:`trimesh.Trimesh` (metres, except
:func:`plate_mm`), so tests build the parts they need in memory; ``jitter`` (a fraction of a
cell, 0 to 0.45) moves the vertices ALONG the exact surface, which keeps them on it but
makes the triangles irregular, as a CAD tessellation does (face normals then scatter).

Run ``python tools/gen_parts.py OUTDIR`` to write every part as a binary STL file.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path

import numpy as np
import trimesh

CENTER = (2.0, 0.0, 1.3)  # m: apex / centre of every part, where the door is (in reach)

__all__ = [
    "CENTER",
    "cylinder_vertical",
    "cylinder_horizontal",
    "dome",
    "dish",
    "saddle",
    "hood",
    "l_outside",
    "l_inside",
    "panel_hole",
    "panel_ragged",
    "closed_box",
    "alternating_winding",
    "flipped_patch",
    "plate_mm",
    "mobius",
    "PARTS",
]


def _grid(
    surface: Callable[[np.ndarray, np.ndarray], np.ndarray],
    u: tuple[float, float],
    v: tuple[float, float],
    cell: float,
    jitter: float = 0.0,
    seed: int = 0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vertices and faces of a parametric patch ``surface(u, v) -> (..., 3)``.

    Args:
        surface: maps parameter arrays (lengths [m] along the surface, roughly) to points.
        u: parameter range along the part's width.
        v: parameter range along its height.
        cell: largest parameter step [m].
        jitter: random parameter offset of interior vertices, a fraction of the step.
        seed: random seed of the jitter.

    Returns:
        ``(vertices (V, 3), faces (F, 3), uv (V, 2))``; faces wound counter-clockwise in (u, v).
    """
    nu = max(2, int(np.ceil((u[1] - u[0]) / cell))) + 1
    nv = max(2, int(np.ceil((v[1] - v[0]) / cell))) + 1
    uu, vv = np.meshgrid(np.linspace(*u, nu), np.linspace(*v, nv))  # rows along v
    if jitter > 0.0:
        rng = np.random.default_rng(seed)
        du, dv = (u[1] - u[0]) / (nu - 1), (v[1] - v[0]) / (nv - 1)
        inner = np.zeros_like(uu, dtype=bool)
        inner[1:-1, 1:-1] = True
        uu = uu + inner * rng.uniform(-jitter, jitter, uu.shape) * du
        vv = vv + inner * rng.uniform(-jitter, jitter, vv.shape) * dv
    vertices = surface(uu.ravel(), vv.ravel())
    i, j = np.meshgrid(np.arange(nv - 1), np.arange(nu - 1), indexing="ij")
    v00 = (i * nu + j).ravel()
    v01, v10, v11 = v00 + 1, v00 + nu, v00 + nu + 1
    if jitter > 0.0:  # alternate the diagonals too, as a mesher would
        flip = ((i + j) % 2 == 1).ravel()
        a = np.where(flip, np.column_stack([v00, v01, v10]).T, np.column_stack([v00, v01, v11]).T)
        b = np.where(flip, np.column_stack([v01, v11, v10]).T, np.column_stack([v00, v11, v10]).T)
        faces = np.concatenate([a.T, b.T])
    else:
        faces = np.concatenate([np.column_stack([v00, v01, v11]), np.column_stack([v00, v11, v10])])
    return vertices, faces, np.column_stack([uu.ravel(), vv.ravel()])


def _mesh(
    vertices: np.ndarray, faces: np.ndarray, keep: np.ndarray | None = None
) -> trimesh.Trimesh:
    """A mesh whose mean normal faces -x (the robot); ``keep`` (F,) selects faces."""
    if keep is not None:
        faces = faces[keep]
    mesh = trimesh.Trimesh(vertices=vertices, faces=faces, process=False)
    mesh.remove_unreferenced_vertices()
    if (mesh.area_faces @ mesh.face_normals)[0] > 0.0:
        # a new mesh, not ``invert()``: trimesh 5 keeps stale cached face normals there
        mesh = trimesh.Trimesh(vertices=mesh.vertices, faces=mesh.faces[:, ::-1], process=False)
    return mesh


def _height_field(h: Callable[[np.ndarray, np.ndarray], np.ndarray], center=CENTER):
    c = np.asarray(center, dtype=float)
    return lambda y, z: np.column_stack([c[0] + h(y, z), c[1] + y, c[2] + z])


def cylinder_vertical(
    radius: float = 0.6,
    width: float = 0.8,
    height: float = 0.6,
    cell: float = 0.015,
    jitter: float = 0.0,
    center=CENTER,
) -> trimesh.Trimesh:
    """A patch of a vertical cylinder, convex toward the robot, apex at ``center``.

    The axis is the vertical line ``radius`` behind the apex along +x; ``width`` is the arc
    length [m]. Analytic outward normal at ``p``: ``(p - axis point) / radius`` in the
    horizontal plane, pointing to -x at the apex.
    """
    c = np.asarray(center, dtype=float)

    def surface(s, z):
        t = s / radius
        return np.column_stack(
            [c[0] + radius * (1 - np.cos(t)), c[1] + radius * np.sin(t), c[2] + z]
        )

    v, f, _ = _grid(surface, (-width / 2, width / 2), (-height / 2, height / 2), cell, jitter)
    return _mesh(v, f)


def cylinder_horizontal(
    radius: float = 0.6,
    width: float = 0.9,
    height: float = 0.6,
    cell: float = 0.015,
    jitter: float = 0.0,
    center=CENTER,
) -> trimesh.Trimesh:
    """A patch of a cylinder with its axis along y, convex toward the robot.

    ``height`` is the arc length [m] in the x-z plane, ``width`` the length along y.
    """
    c = np.asarray(center, dtype=float)

    def surface(y, s):
        t = s / radius
        return np.column_stack(
            [c[0] + radius * (1 - np.cos(t)), c[1] + y, c[2] + radius * np.sin(t)]
        )

    v, f, _ = _grid(surface, (-width / 2, width / 2), (-height / 2, height / 2), cell, jitter)
    return _mesh(v, f)


def _sphere_cap(radius: float, rim: float, sign: float, cell: float, jitter: float, center):
    c = np.asarray(center, dtype=float)
    cap = sign * radius

    def surface(y, z):
        r2 = np.minimum(y**2 + z**2, 0.999 * radius**2)
        return np.column_stack([c[0] + cap - sign * np.sqrt(radius**2 - r2), c[1] + y, c[2] + z])

    v, f, uv = _grid(surface, (-rim, rim), (-rim, rim), cell, jitter)
    keep = np.linalg.norm(uv[f].mean(axis=1), axis=1) <= rim  # circular outline
    return _mesh(v, f, keep)


def dome(
    radius: float = 0.8, rim: float = 0.35, cell: float = 0.015, jitter: float = 0.0, center=CENTER
) -> trimesh.Trimesh:
    """A sphere cap convex toward the robot: sphere centre ``center + [radius, 0, 0]``.

    ``rim`` is the outline's radius seen from -x [m] (0.7 m across). Analytic outward normal:
    ``(p - sphere centre) / radius``.
    """
    return _sphere_cap(radius, rim, 1.0, cell, jitter, center)


def dish(
    radius: float = 1.0, rim: float = 0.38, cell: float = 0.015, jitter: float = 0.0, center=CENTER
) -> trimesh.Trimesh:
    """A concave dish, its hollow toward the robot: sphere centre ``center - [radius, 0, 0]``.

    Analytic normal (toward the robot): ``(sphere centre - p) / radius``.
    """
    return _sphere_cap(radius, rim, -1.0, cell, jitter, center)


def saddle(
    radius: float = 0.8,
    width: float = 0.8,
    height: float = 0.6,
    cell: float = 0.015,
    jitter: float = 0.0,
    center=CENTER,
) -> trimesh.Trimesh:
    """A saddle ``x = x0 + (y^2 - z^2) / (2 radius)``: convex along y, concave along z."""
    h = _height_field(lambda y, z: (y**2 - z**2) / (2 * radius), center)
    v, f, _ = _grid(h, (-width / 2, width / 2), (-height / 2, height / 2), cell, jitter)
    return _mesh(v, f)


#: Bernstein control heights [m] (rows along z from bottom, columns along y) of :func:`hood`.
HOOD_NET = np.array(
    [
        [0.22, 0.10, 0.10, 0.22],
        [0.12, 0.00, 0.00, 0.12],
        [0.10, -0.02, -0.02, 0.10],
        [0.20, 0.08, 0.08, 0.20],
    ]
)


def _bernstein(t: np.ndarray) -> np.ndarray:
    return np.stack([(1 - t) ** 3, 3 * t * (1 - t) ** 2, 3 * t**2 * (1 - t), t**3], axis=-1)


def hood(
    width: float = 0.9,
    height: float = 0.7,
    cell: float = 0.015,
    jitter: float = 0.0,
    center=CENTER,
    net: np.ndarray = HOOD_NET,
) -> trimesh.Trimesh:
    """A hood-like bicubic Bezier height field: curving away from the robot to every edge."""

    def h(y, z):
        by, bz = _bernstein(y / width + 0.5), _bernstein(z / height + 0.5)
        return np.einsum("ni,ij,nj->n", bz, net, by)

    v, f, _ = _grid(
        _height_field(h, center), (-width / 2, width / 2), (-height / 2, height / 2), cell, jitter
    )
    return _mesh(v, f)


def _corner(slope: float, leg: float, height: float, cell: float, center) -> trimesh.Trimesh:
    """Two planes ``x = x0 + slope |y|`` meeting at a vertical edge through ``center``."""
    c = np.asarray(center, dtype=float)
    half = leg / np.sqrt(1 + slope**2)  # y extent of a leg ``leg`` long

    def surface(y, z):
        return np.column_stack([c[0] + slope * np.abs(y), c[1] + y, c[2] + z])

    n = 2 * int(np.ceil(half / cell))  # even: a vertex column on the edge y = 0
    v, f, _ = _grid(surface, (-half, half), (-height / 2, height / 2), 2 * half / n, 0.0)
    return _mesh(v, f)


def l_outside(leg: float = 0.45, height: float = 0.6, cell: float = 0.015, center=CENTER):
    """An L with an outside 90 deg corner toward the robot: ``x = x0 + |y|``.

    Face normals ``[-1, +-1, 0] / sqrt 2`` (90 deg apart); the edge is the vertical line
    through ``center``; each leg is ``leg`` long on the surface.
    """
    return _corner(1.0, leg, height, cell, center)


def l_inside(leg: float = 0.45, height: float = 0.6, cell: float = 0.015, center=CENTER):
    """An L with an inside corner of 120 deg (concave toward the robot), normals 60 deg apart.

    ``x = x0 - tan(30 deg) |y|``: each leg is tilted 30 deg from the y axis, toward the robot.
    """
    return _corner(-np.tan(np.radians(30.0)), leg, height, cell, center)


def _flat(width: float, height: float, cell: float, jitter: float, center):
    c = np.asarray(center, dtype=float)

    def surface(y, z):
        return np.column_stack([np.full_like(y, c[0]), c[1] + y, c[2] + z])

    return _grid(surface, (-width / 2, width / 2), (-height / 2, height / 2), cell, jitter)


def panel_hole(
    width: float = 0.8, height: float = 0.6, hole: float = 0.12, cell: float = 0.015, center=CENTER
) -> trimesh.Trimesh:
    """A flat panel at ``x = center[0]`` with a round hole of radius ``hole`` at its centre."""
    v, f, uv = _flat(width, height, cell, 0.0, center)
    keep = np.linalg.norm(uv[f].mean(axis=1), axis=1) > hole
    return _mesh(v, f, keep)


def panel_ragged(
    width: float = 0.9, height: float = 0.7, cell: float = 0.015, seed: int = 3, center=CENTER
) -> trimesh.Trimesh:
    """A flat panel whose outline is a wavy, ragged closed curve (about 0.75 x 0.6 m)."""
    v, f, uv = _flat(width, height, cell, 0.0, center)
    rng = np.random.default_rng(seed)
    m = uv[f].mean(axis=1)
    theta = np.arctan2(m[:, 1] / (0.5 * height), m[:, 0] / (0.5 * width))
    wave = 0.85 + sum(
        rng.uniform(0.02, 0.06) * np.sin(k * theta + rng.uniform(0, 2 * np.pi))
        for k in (3, 5, 8, 13)
    )
    r = np.hypot(m[:, 0] / (0.5 * width), m[:, 1] / (0.5 * height))
    return _mesh(v, f, r <= wave)


def closed_box(extents=(0.4, 0.8, 0.6), max_edge: float = 0.04, center=CENTER) -> trimesh.Trimesh:
    """A closed (watertight) box, front face at ``x = center[0]``, outward normals."""
    c = np.asarray(center, dtype=float)
    box = trimesh.creation.box(extents=extents)
    box.apply_translation(c + [0.5 * extents[0], 0.0, 0.0])
    v, f = trimesh.remesh.subdivide_to_size(box.vertices, box.faces, max_edge=max_edge)
    mesh = trimesh.Trimesh(vertices=v, faces=f, process=True)  # merge the split edges' vertices
    trimesh.repair.fix_normals(mesh)
    return mesh


def alternating_winding(cell: float = 0.015) -> trimesh.Trimesh:
    """The vertical cylinder with every other face wound the other way (a broken export)."""
    mesh = cylinder_vertical(cell=cell)
    faces = mesh.faces.copy()
    faces[::2] = faces[::2, ::-1]
    return trimesh.Trimesh(vertices=mesh.vertices, faces=faces, process=False)


def flipped_patch(radius: float = 0.1, cell: float = 0.015) -> trimesh.Trimesh:
    """The dome with the faces within ``radius`` [m] of a point off its centre flipped."""
    mesh = dome(cell=cell)
    faces = mesh.faces.copy()
    spot = np.array(CENTER) + [0.0, 0.12, 0.08]
    near = np.linalg.norm((mesh.triangles_center - spot)[:, 1:], axis=1) < radius
    faces[near] = faces[near, ::-1]
    return trimesh.Trimesh(vertices=mesh.vertices, faces=faces, process=False)


def plate_mm(width: float = 90.0, height: float = 60.0, cell: float = 5.0) -> trimesh.Trimesh:
    """A 90 x 60 mm flat plate written in MILLIMETRES, at [2000, 0, 1300] mm, facing -x."""
    c = 1000.0 * np.asarray(CENTER)
    v, f, _ = _flat(width, height, cell, 0.0, c)
    return _mesh(v, f)


def mobius(radius: float = 0.3, half_width: float = 0.1, segments: int = 96) -> trimesh.Trimesh:
    """A Moebius strip (non-orientable: no consistent normals exist) around ``CENTER``."""
    c = np.asarray(CENTER)
    u = np.linspace(0.0, 2 * np.pi, segments, endpoint=False)
    v = np.linspace(-half_width, half_width, 9)
    uu, vv = np.meshgrid(u, v, indexing="ij")  # rows along u
    r = radius + vv * np.cos(uu / 2)
    pts = np.column_stack(
        [
            c[0] + (vv * np.sin(uu / 2)).ravel(),
            c[1] + (r * np.cos(uu)).ravel(),
            c[2] + (r * np.sin(uu)).ravel(),
        ]
    )
    nv = len(v)
    faces = []
    for i in range(segments):
        for j in range(nv - 1):
            a, b = i * nv + j, i * nv + j + 1
            if i + 1 < segments:
                c0, d0 = (i + 1) * nv + j, (i + 1) * nv + j + 1
            else:  # the seam joins the first row reversed: the half twist
                c0, d0 = nv - 1 - j, nv - 2 - j
            faces += [[a, c0, d0], [a, d0, b]]
    return trimesh.Trimesh(vertices=pts, faces=np.array(faces), process=False)


#: Every generator with its default arguments, by file stem.
PARTS: dict[str, Callable[[], trimesh.Trimesh]] = {
    "cylinder_vertical": cylinder_vertical,
    "cylinder_horizontal": cylinder_horizontal,
    "dome": dome,
    "dish": dish,
    "saddle": saddle,
    "hood": hood,
    "l_outside": l_outside,
    "l_inside": l_inside,
    "panel_hole": panel_hole,
    "panel_ragged": panel_ragged,
    "closed_box": closed_box,
    "bad_alternating_winding": alternating_winding,
    "bad_flipped_patch": flipped_patch,
    "bad_plate_mm": plate_mm,
    "bad_mobius": mobius,
}


def main(argv: list[str] | None = None) -> None:
    """Write the parts as binary STL files into a folder."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("outdir", type=Path, help="folder for the STL files")
    parser.add_argument("--only", nargs="*", choices=sorted(PARTS), help="parts to write")
    args = parser.parse_args(argv)
    args.outdir.mkdir(parents=True, exist_ok=True)
    for name in args.only or PARTS:
        mesh = PARTS[name]()
        out = args.outdir / f"{name}.stl"
        out.write_bytes(mesh.export(file_type="stl"))
        print(f"{out}: {len(mesh.faces)} faces, {out.stat().st_size / 1e3:.1f} kB")


if __name__ == "__main__":
    main()
