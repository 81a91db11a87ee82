"""Matplotlib 3-D drawings of an arm at a configuration.

:func:`draw_arms` draws one or more :class:`Panel` s (an
:class:`~decoupled.visualization.scene.ArmScene` at joint positions q) side
by side into a PNG/SVG/PDF: the visual shapes, shaded; the joint axes
(dash-dotted, named); each link's centre of mass (circle, area ∝ mass) and
the whole arm's (cross); and a skeleton through the joint origins. All
shapes of a panel go into one ``Poly3DCollection`` so that matplotlib sorts
their faces by depth together. Convex shapes only (box, cylinder, sphere,
capsule, ellipsoid; meshes as their convex hull). Every face is a
quadrilateral (caps and hull faces as fans of quads with a repeated vertex):
polygons of different lengths make matplotlib pad them with uninitialised
values.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from decoupled.errors import InputError
from decoupled.plotting import closed_on_error, plt, save, set_title
from decoupled.visualization.scene import DEFAULT_RGBA, ArmScene, check_visual_extent

DEFAULT_VIEW = (22.0, -58.0)
"""(elevation, azimuth) in degrees of the camera, matplotlib's convention."""

_SEGMENTS = 28


@dataclasses.dataclass
class Panel:
    """One arm drawn at joint positions ``q`` (rad or m) under ``title``.
    ``shapes`` False draws the kinematics only (skeleton, axes, centres of mass)."""

    scene: ArmScene
    q: np.ndarray
    title: str = ""
    shapes: bool = True


# Tessellation: convex polygons (k × 3 arrays) in the shape's frame -----------



def printable(text: str) -> str:
    """``text`` with characters no font draws (controls other than the line
    break) replaced by "?": names come from the user's URDF."""
    return "".join(c if c.isprintable() or c == "\n" else "?" for c in str(text))

def _ring(radius: float, z: float, n: int = _SEGMENTS) -> np.ndarray:
    angle = np.linspace(0, 2 * math.pi, n, endpoint=False)
    return np.column_stack([radius * np.cos(angle), radius * np.sin(angle), np.full(n, z)])


def _fan(polygon: np.ndarray) -> list[np.ndarray]:
    """A convex polygon as quads (v0, vi, vi+1, vi+1)."""
    return [np.array([polygon[0], polygon[i], polygon[i + 1], polygon[i + 1]])
            for i in range(1, len(polygon) - 1)]


def _cylinder(radius: float, length: float) -> list[np.ndarray]:
    bottom, top = _ring(radius, -length / 2), _ring(radius, length / 2)
    n = len(bottom)
    sides = [np.array([bottom[i], bottom[(i + 1) % n], top[(i + 1) % n], top[i]])
             for i in range(n)]
    return sides + _fan(bottom[::-1]) + _fan(top)


def _ellipsoid(a: float, b: float, c: float, lat: int = 12, lon: int = _SEGMENTS,
               z_shift: tuple[float, float] = (0.0, 0.0)) -> list[np.ndarray]:
    """Latitude-longitude quads; ``z_shift`` moves the lower and upper
    hemispheres apart (a capsule)."""
    theta = np.linspace(0, math.pi, lat + 1)
    phi = np.linspace(0, 2 * math.pi, lon + 1)

    def point(t, p):
        z = c * math.cos(t)
        z += z_shift[1] if t < math.pi / 2 else z_shift[0]
        return np.array([a * math.sin(t) * math.cos(p), b * math.sin(t) * math.sin(p), z])

    quads = []
    for i in range(lat):
        for j in range(lon):
            quad = [point(theta[i], phi[j]), point(theta[i + 1], phi[j]),
                    point(theta[i + 1], phi[j + 1]), point(theta[i], phi[j + 1])]
            quads.append(np.array(quad))
    return quads


def _box(size) -> list[np.ndarray]:
    x, y, z = (s / 2 for s in size)
    corners = np.array([[sx * x, sy * y, sz * z] for sx in (-1, 1) for sy in (-1, 1)
                        for sz in (-1, 1)])
    faces = ((0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4),
             (1, 5, 7, 3))
    return [corners[list(face)] for face in faces]


def _hull(shape) -> list[np.ndarray]:
    hull = shape.GetConvexHull()
    vertices = np.array([hull.vertex(i) for i in range(hull.num_vertices())])
    faces, data, k = [], hull.face_data(), 0
    while k < len(data):
        count = data[k]
        faces += _fan(vertices[list(data[k + 1:k + 1 + count])])
        k += 1 + count
    return faces


def _check_size(placed, polygons) -> None:
    points = np.vstack(polygons)  # in the shape's frame
    extent = float(np.max(np.abs(points))) if np.all(np.isfinite(points)) else math.inf
    check_visual_extent(placed.name, placed.body, extent)


def tessellate(shape) -> list[np.ndarray]:
    """Polygons covering a Drake shape's surface, in its own frame (m).
    Raises InputError for a shape that cannot be drawn (e.g. a half space)."""
    from pydrake.geometry import Box, Capsule, Convex, Cylinder, Ellipsoid, Mesh, Sphere

    if isinstance(shape, Box):
        return _box((shape.width(), shape.depth(), shape.height()))
    if isinstance(shape, Cylinder):
        return _cylinder(shape.radius(), shape.length())
    if isinstance(shape, Sphere):
        r = shape.radius()
        return _ellipsoid(r, r, r)
    if isinstance(shape, Ellipsoid):
        return _ellipsoid(shape.a(), shape.b(), shape.c())
    if isinstance(shape, Capsule):
        r, half = shape.radius(), shape.length() / 2
        sides = _cylinder(r, shape.length())[:_SEGMENTS]
        return sides + _ellipsoid(r, r, r, z_shift=(-half, half))
    if isinstance(shape, (Mesh, Convex)):
        try:
            return _hull(shape)
        except RuntimeError as e:
            raise InputError(f"cannot draw mesh {shape.source().description()}: "
                             f"{' '.join(str(e).split())}") from None
    raise InputError(f"cannot draw a {type(shape).__name__} shape")


# Drawing -------------------------------------------------------------------


def check_view(view) -> tuple[float, float]:
    """``view`` as (elevation, azimuth) in degrees, or InputError (--view)."""
    try:
        elevation, azimuth = (float(v) for v in view)
    except (TypeError, ValueError):
        raise InputError(f"the view (--view) must be two numbers, elevation and "
                         f"azimuth in deg; got {view!r}") from None
    if not (math.isfinite(elevation) and math.isfinite(azimuth)):
        raise InputError(f"the view (--view) must be finite, got elevation {elevation:g} "
                         f"and azimuth {azimuth:g} deg")
    if abs(elevation) > 90:
        raise InputError(f"the view's elevation (--view) must be within [-90, 90] deg, "
                         f"got {elevation:g}")
    return elevation, azimuth


def _view_direction(view) -> np.ndarray:
    elevation, azimuth = (math.radians(v) for v in view)
    return np.array([math.cos(elevation) * math.cos(azimuth),
                     math.cos(elevation) * math.sin(azimuth), math.sin(elevation)])


def _faces(scene: ArmScene, view) -> tuple[list[np.ndarray], list[tuple]]:
    """World-frame polygons facing the camera, with Lambert-shaded colours
    (every shape's quads at once, in numpy)."""
    eye = _view_direction(view)
    light = eye + np.array([0.0, 0.0, 0.8])
    light /= np.linalg.norm(light)
    polygons, colours = [], []
    for placed in scene.shapes():
        X = placed.X_WG
        R, p = X.rotation().matrix(), X.translation()
        local = np.array(tessellate(placed.shape))  # quads: k × 4 × 3
        _check_size(placed, local)
        centre = R @ np.mean(local.reshape(-1, 3), axis=0) + p
        world = local @ R.T + p
        normal = np.cross(world[:, 1] - world[:, 0], world[:, 2] - world[:, 0])
        # A fan's quad repeats a vertex: its first two edges may be parallel.
        degenerate = np.linalg.norm(normal, axis=1) == 0
        normal[degenerate] = np.cross(world[degenerate, 2] - world[degenerate, 0],
                                      world[degenerate, 3] - world[degenerate, 0])
        length = np.linalg.norm(normal, axis=1)
        keep = length > 0
        normal[keep] /= length[keep, None]
        outward = np.einsum("ij,ij->i", normal, world.mean(axis=1) - centre) >= 0
        normal[~outward] *= -1
        keep &= normal @ eye > 0  # back faces of a convex shape are hidden
        shade = 0.42 + 0.58 * np.maximum(0.0, normal[keep] @ light)
        r, g, b, a = placed.rgba
        colours += [(min(1, r * s), min(1, g * s), min(1, b * s), a) for s in shade.tolist()]
        polygons += list(world[keep])
    return polygons, colours


def set_equal_limits(ax, points: np.ndarray) -> None:
    """The same scale on x, y and z (m), covering ``points`` (k × 3)."""
    low, high = points.min(axis=0), points.max(axis=0)
    centre, half = (low + high) / 2, max(float(np.max(high - low)) / 2, 1e-3) * 1.05
    for setter, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre):
        setter(c - half, c + half)
    ax.set_box_aspect((1, 1, 1))


def draw_arm(ax, panel: Panel, *, view=DEFAULT_VIEW) -> list[np.ndarray]:
    """Draws ``panel`` into a 3-D axes; returns the points it covers (m)."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    scene = panel.scene
    scene.set_positions(panel.q)
    size = scene.characteristic_length()
    points = []
    if panel.shapes:
        polygons, colours = _faces(scene, view)
        if polygons:
            # Limits are set from every panel's points afterwards (autoscaling
            # a 3-D collection can overflow in matplotlib).
            ax.add_collection3d(Poly3DCollection(polygons, facecolors=colours,
                                                 edgecolors=colours, linewidths=0.3),
                                autolim=False)
            points += [np.vstack(polygons)]
    for start, end in scene.skeleton():
        ax.plot(*np.array([start, end]).T, color="0.1", lw=1.4 if panel.shapes else 3.0,
                zorder=5, solid_capstyle="round")
        points.append(np.array([start, end]))
    for axis in scene.joint_axes():
        half = 0.36 * size
        ends = np.array([axis.origin - half * axis.direction, axis.origin + half * axis.direction])
        ax.plot(*ends.T, color="black", lw=1.0, ls="-.", zorder=6)
        # Named at the negative end: the positive one often lands on the next joint.
        ax.text(*(ends[0] - 0.03 * size * axis.direction), printable(axis.name), fontsize=7,
                zorder=7,
                ha="center", va="center")
        points.append(ends)
    coms = scene.centres_of_mass()
    if coms:
        largest = max(c.mass for c in coms if c.body)
        for c in coms:
            if c.body is None:
                ax.scatter(*c.position, marker="X", s=90, color="crimson", edgecolors="white",
                           linewidths=0.8, zorder=9, depthshade=False)
            else:
                ax.scatter(*c.position, marker="o", s=25 + 90 * c.mass / largest,
                           facecolors="white", edgecolors="black", linewidths=1.2, zorder=8,
                           depthshade=False)
        points.append(np.array([c.position for c in coms]))
    ax.view_init(*view)
    ax.set_xlabel("x (m)", fontsize=8, labelpad=-4)
    ax.set_ylabel("y (m)", fontsize=8, labelpad=-4)
    ax.set_zlabel("z (m)", fontsize=8, labelpad=-4)
    ax.tick_params(labelsize=6, pad=-2)
    if panel.title:
        set_title(ax, printable(panel.title), fontsize=9)
    return points


ORIGINAL_ELSEWHERE = "the structure as designed"
"""The legend's words for the bundled palette's orange on a model that is not
one of the bundled (paper) models: the URDF's own links, not the paper's."""


def legend_handles(panels) -> list:
    """Legend entries: the colours of the bundled palette that ``panels``
    show (what each colour means), then the markers. The orange structure is
    "the paper's parts" only if every panel showing it is a bundled model."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    from decoupled.models import visuals
    from decoupled.models.bundled import is_bundled

    palette = {m.rgba: m for m in (visuals.ORIGINAL, visuals.ADDED_MASS, visuals.MOTOR,
                                   visuals.TRANSMISSION, visuals.BASE)}
    shown = {}  # rgba -> whether only bundled models show it, in order of appearance
    for panel in panels:
        if not panel.shapes:
            continue
        bundled = is_bundled(panel.scene.model.path)
        for placed in panel.scene.shapes():
            rgba = tuple(round(c, 6) for c in placed.rgba)
            shown[rgba] = shown.get(rgba, True) and bundled
    handles = []
    for rgba, only_bundled in shown.items():
        material = palette.get(rgba)
        if material is None:
            continue
        label = material.meaning.split(": ", 1)[1]
        if material is visuals.ORIGINAL and not only_bundled:
            label = ORIGINAL_ELSEWHERE
        handles.append(Patch(color=rgba, label=label))
    if len(shown) > len(handles):
        handles.append(Patch(color=DEFAULT_RGBA, label="the URDF's own colours"))
    handles += [
        Line2D([], [], color="black", ls="-.", lw=1.0, label="joint axis"),
        Line2D([], [], marker="o", ls="", markerfacecolor="white", markeredgecolor="black",
               label="link centre of mass (area ∝ mass)"),
        Line2D([], [], marker="X", ls="", color="crimson", label="centre of mass of the arm"),
    ]
    return handles



def draw_arms(panels, *, path, title: str | None = None, view=DEFAULT_VIEW,
              panel_size: float = 4.6, note: str | None = None):
    """Draws ``panels`` side by side, with a shared legend, into ``path``
    (written atomically; the format follows the suffix)."""
    panels = list(panels)
    if not panels:
        raise InputError("nothing to draw")
    view = check_view(view)
    width = max(panel_size * len(panels), 7.2)
    fig = plt.figure(figsize=(width, panel_size + 1.1))
    with closed_on_error(fig):
        all_points = []
        axes = []
        for i, panel in enumerate(panels):
            ax = fig.add_subplot(1, len(panels), i + 1, projection="3d", computed_zorder=False)
            all_points += draw_arm(ax, panel, view=view)
            axes.append(ax)
        # One scale for every panel, so that sizes compare.
        points = np.vstack(all_points)
        for ax in axes:
            set_equal_limits(ax, points)
        handles = legend_handles(panels)
        fig.legend(handles=handles, loc="lower center", ncol=min(4 if len(panels) > 1 else 2,
                                                                  len(handles)),
                   fontsize=7.5, frameon=False)
        if title:
            fig.suptitle(printable(title), fontsize=10.5)
        if note:
            fig.text(0.01, 0.005, printable(note), fontsize=6.5, color="0.35", ha="left",
                     va="bottom")
        fig.subplots_adjust(left=0.0, right=1.0, top=0.86, bottom=0.14, wspace=0.02)
    save(fig, path)
    return path
