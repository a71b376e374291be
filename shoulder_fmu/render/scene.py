"""Off-screen rendering of one frame of the shoulder model: posed bones, the 38 lines of action as tubes coloured
by activation, the glenohumeral contact force as an arrow inside its stability cone, the hand load; front, back,
side and top views with a colour legend, as an RGB array or a PNG (docs/report.md)."""

from __future__ import annotations

import dataclasses
import pathlib

import numpy as np

from shoulder_fmu._native import BODIES
from shoulder_fmu.errors import InputError
from shoulder_fmu.render import legend, meshes
from shoulder_fmu.render.bones import BONE_BODY, fit_bones, load_bones, model_landmarks
from shoulder_fmu.render.offscreen import import_pyrender, offscreen_renderer
from shoulder_fmu.render.vtp import Surface

#: Camera axes per view in global coordinates (+x right, +y forward, +z up): (screen right, screen up, towards
#: the camera). "side" looks at the analysed arm from its own side.
VIEWS = {
    "front": ((-1, 0, 0), (0, 0, 1), (0, 1, 0)),
    "back": ((1, 0, 0), (0, 0, 1), (0, -1, 0)),
    "side": ((0, 1, 0), (0, 0, 1), (1, 0, 0)),
    "top": ((1, 0, 0), (0, 1, 0), (0, 0, 1)),
}
VIEW_TITLES = {"front": "front", "back": "back", "side": "{side} side", "top": "top (front up)"}
#: The activation scale (share of capacity -> colour): light grey at rest, through yellow and orange to dark red
#: at 100 %, darker all the way, so that it prints as light to dark in grey and an idle muscle recedes against the
#: bones while a loaded one stands out (ColorBrewer YlOrRd, Harrower & Brewer 2003, with a grey start).
ACTIVATION_COLOURS = (
    (0.0, "#e8e8e8"),
    (0.03, "#fed976"),
    (0.15, "#fd8d3c"),
    (0.35, "#e31a1c"),
    (0.6, "#bd0026"),
    (1.0, "#4a0013"),
)
OVER_CAPACITY_RGB = (0.03, 0.19, 0.42)  # dark blue: above 100 % of capacity, beyond the colour scale
NO_ACTIVATION_RGB = (0.55, 0.55, 0.6)  # activations not available
BONE_RGB = (0.90, 0.88, 0.83)
HAND_RGB = (0.80, 0.74, 0.68)
CONE_RGB = (0.15, 0.55, 0.30)
GH_ARROW_RGB = (0.05, 0.05, 0.05)
HAND_ARROW_RGB = (0.30, 0.30, 0.34)
BACKGROUND_RGB = (1.0, 1.0, 1.0)
#: Drawing sizes at the subject's size, m (estimates chosen for legibility). A line of action is a tube of
#: MUSCLE_RADIUS_M at 100 % of capacity, thinner with less load (with the square root of the load, so that
#: moderate loads read well) down to IDLE_RADIUS_SHARE of it at rest.
MUSCLE_RADIUS_M = 0.0045
IDLE_RADIUS_SHARE = 0.25
CONE_HEIGHT_M = 0.05
CONE_ALPHA = 0.25
ARROW_RADIUS_M = 0.004
#: Arrow lengths: the task's largest GH force and hand load are drawn this long (their values are written beside
#: the arrows), a small nonzero force at least ARROW_MIN_M.
GH_ARROW_MAX_M = 0.12
HAND_ARROW_MAX_M = 0.15
ARROW_MIN_M = 0.03
#: Spine kept in the picture: from this far below the ribcage's lowest point to this far above its top (mesh frame,
#: m); the lumbar and cervical spine would only widen the frame.
SPINE_BELOW_RIBS_M, SPINE_ABOVE_RIBS_M = 0.01, 0.02


@dataclasses.dataclass(frozen=True)
class FrameState:
    """Everything drawn for one frame, global frame, SI units.

    ``body_R`` (6, 3, 3) and ``body_p`` (6, 3) are the segment frames of ``shoulder_fmu.geometry`` (SM_BODY_*
    order); ``muscle_paths`` the 38 lines of action as (k, 3) polylines; ``activation`` (38,) force over capacity
    (1 = 100 %; None: not computed); ``gh_force`` the force of the humerus on the glenoid, N (None: not
    computed); ``glenoid_R`` columns normal (towards the head), superior, anterior; ``hand_force`` the force of the
    environment on the hand acting at ``grip``; ``stability_multiplier`` scales the cone's ratios (the paper's
    2.5.4); ``gh_arrow_m_per_N`` and ``hand_arrow_m_per_N`` the arrows' drawing scales (``frame_states`` sets
    them for the whole task)."""

    body_R: np.ndarray
    body_p: np.ndarray
    muscle_paths: tuple
    glenoid_R: np.ndarray
    glenoid_centre: np.ndarray
    grip: np.ndarray
    hand_force: np.ndarray
    activation: np.ndarray | None = None
    gh_force: np.ndarray | None = None
    stability_multiplier: float = 1.0
    side: str = "right"
    gh_arrow_m_per_N: float = GH_ARROW_MAX_M / 1000.0
    hand_arrow_m_per_N: float = HAND_ARROW_MAX_M / 100.0

    def __post_init__(self):
        for name in ("body_R", "body_p", "glenoid_R", "glenoid_centre", "grip", "hand_force", "activation", "gh_force"):
            value = getattr(self, name)
            if value is not None and not np.all(np.isfinite(value)):
                raise InputError("NaN or infinite value: expected a finite frame", field=name)
        if any(not np.all(np.isfinite(p)) for p in self.muscle_paths):
            raise InputError("NaN or infinite value: expected finite muscle paths", field="muscle_paths")


def arrow_scale(largest_N: float, longest_m: float) -> float:
    """Metres of arrow per newton that draw a force of ``largest_N`` ``longest_m`` long."""
    return longest_m / max(largest_N, 1.0)


def colormap_rgb(values: np.ndarray) -> np.ndarray:
    """RGB (n, 3) in [0, 1] of activations on the report's colour scale: 0-1 (0-100 % of capacity) along
    ACTIVATION_COLOURS, above 1 the over-capacity colour."""
    from matplotlib.colors import LinearSegmentedColormap

    scale = LinearSegmentedColormap.from_list("activation", list(ACTIVATION_COLOURS))
    values = np.asarray(values, dtype=float)
    rgb = scale(np.clip(values, 0.0, 1.0))[:, :3]
    rgb[values > 1.0 + 1e-9] = OVER_CAPACITY_RGB
    return rgb


def view_axes(view: str, side: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(screen right, screen up, towards the camera) of a view, global."""
    right, up, back = (np.array(a, dtype=float) for a in VIEWS[view])
    if side == "left" and view == "side":
        right, back = -right, -back
    return right, up, back


def _pose(view: str, side: str, centre: np.ndarray, distance: float) -> np.ndarray:
    right, up, back = view_axes(view, side)
    pose = np.eye(4)
    pose[:3, :3] = np.column_stack([right, up, back])
    pose[:3, 3] = centre + distance * back
    return pose


@dataclasses.dataclass(frozen=True)
class ViewFrame:
    """How a view is framed: the drawing's box in screen axes (``u`` right, ``w`` up, m) and its depth centre."""

    u: tuple[float, float]
    w: tuple[float, float]
    depth: float

    @classmethod
    def of(cls, points: np.ndarray, view: str, side: str) -> ViewFrame:
        right, up, back = view_axes(view, side)
        u, w, d = points @ right, points @ up, points @ back
        return cls((float(u.min()), float(u.max())), (float(w.min()), float(w.max())), float(d.mean()))

    @property
    def size(self) -> tuple[float, float]:
        return self.u[1] - self.u[0], self.w[1] - self.w[0]

    def centre(self, view: str, side: str) -> np.ndarray:
        right, up, back = view_axes(view, side)
        return 0.5 * sum(self.u) * right + 0.5 * sum(self.w) * up + self.depth * back

    def to_pixels(self, points: np.ndarray, view: str, side: str, size, metres_per_pixel: float) -> np.ndarray:
        """(k, 2) pixel positions (x right, y down) of points in an image of ``size`` drawn at this framing."""
        right, up, _ = view_axes(view, side)
        x = size[0] / 2 + (points @ right - 0.5 * sum(self.u)) / metres_per_pixel
        y = size[1] / 2 - (points @ up - 0.5 * sum(self.w)) / metres_per_pixel
        return np.column_stack([x, y])


@dataclasses.dataclass
class _Content:
    """What is drawn for one frame: meshes as (vertices, normals, triangles, rgb, per-vertex colours, alpha,
    over the bones), the bones' poses, every drawn point (for framing) and the labels (text, anchor point)."""

    meshes: list
    bone_poses: dict
    points: np.ndarray
    labels: list


@dataclasses.dataclass(frozen=True)
class Figure:
    """A composed picture: ``image`` (height, width, 3) uint8 and, per view, its ``cells`` entry (view, the
    drawing's rectangle (x, y, width, height) in the image, the mask of drawn geometry in that rectangle, and the
    labels placed there as (text, box (x0, y0, x1, y1) in the image))."""

    image: np.ndarray
    cells: list


class Renderer:
    """Renders frames of one subject's model. The bones are read and fitted once (``fit_frame`` is any geometry
    record of that subject: the landmarks are fixed in the segment frames); GL contexts are kept per image size.
    Raises InputError for a missing or bad bone mesh, OffscreenUnavailable when no off-screen GL exists."""

    def __init__(self, fit_frame, bones_dir: str | pathlib.Path | None = None):
        self._pyrender = import_pyrender()
        bones = load_bones(bones_dir)
        self.fit = fit_bones(bones, model_landmarks(fit_frame))
        ribs_y = bones["ground_ribs.vtp"].vertices[:, 1]
        bones["ground_spine.vtp"] = _clip(
            bones["ground_spine.vtp"], 1, ribs_y.min() - SPINE_BELOW_RIBS_M, ribs_y.max() + SPINE_ABOVE_RIBS_M
        )
        self._bones = {
            name: (surface, _vertex_normals(surface.vertices, surface.triangles)) for name, surface in bones.items()
        }
        # per image size: the GL context and the bone meshes uploaded to it (a mesh lives in one context)
        self._contexts: dict[tuple[int, int], tuple[object, dict]] = {}

    def close(self) -> None:
        for context, _ in self._contexts.values():
            context.delete()
        self._contexts.clear()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # ---- scene content --------------------------------------------------------------------------------------
    def _bone_poses(self, state: FrameState) -> dict[str, np.ndarray]:
        poses = {}
        for name, body in BONE_BODY.items():
            i = BODIES.index(body)
            body_pose = np.eye(4)
            body_pose[:3, :3], body_pose[:3, 3] = state.body_R[i], state.body_p[i]
            poses[name] = body_pose @ self.fit.placement[name]
        return poses

    def _size_scale(self) -> float:
        """Subject size relative to the meshes (the clavicle's scale): keeps tube and arrow widths proportionate."""
        return float(np.cbrt(abs(np.linalg.det(self.fit.placement["ground_r_clavicle.vtp"][:3, :3]))))

    def _content(self, state: FrameState) -> _Content:
        s = self._size_scale()
        drawn = []
        # the hand as an ellipsoid from the wrist to beyond the grip centre (data/bones has no hand mesh)
        sphere_vertices, sphere_triangles = _unit_sphere()
        R, wrist = state.body_R[BODIES.index("hand")], state.body_p[BODIES.index("hand")]
        length = float(np.linalg.norm(state.grip - wrist))
        semi = np.array([0.012 * s, 0.55 * length, 0.032 * s])  # hand x (palm normal), y (long), z (breadth)
        v = wrist + 0.55 * (state.grip - wrist) + (sphere_vertices * semi) @ R.T
        n = (sphere_vertices / semi) @ R.T
        drawn.append((v, n / np.linalg.norm(n, axis=1, keepdims=True), sphere_triangles, HAND_RGB, None, 1.0, False))
        # lines of action: colour and thickness by activation
        count = len(state.muscle_paths)
        if state.activation is None:
            rgb, radius = np.tile(NO_ACTIVATION_RGB, (count, 1)), np.full(count, 0.6 * MUSCLE_RADIUS_M * s)
        else:
            rgb = colormap_rgb(state.activation)
            share = IDLE_RADIUS_SHARE + (1 - IDLE_RADIUS_SHARE) * np.sqrt(np.clip(state.activation, 0.0, 1.2))
            radius = MUSCLE_RADIUS_M * s * share
        v, n, t, owner = meshes.tubes(state.muscle_paths, radius)
        drawn.append((v, n, t, (1.0, 1.0, 1.0), np.column_stack([rgb[owner], np.ones(len(owner))]), 1.0, False))
        # over the bones (they sit inside the humeral head): the translucent stability cone, its outline, arrows
        edges = meshes.cone_edges(state.glenoid_R, state.stability_multiplier)
        apex = state.glenoid_centre
        cone = meshes.stability_cone(apex, edges, CONE_HEIGHT_M * s)
        drawn.append((*cone, CONE_RGB, None, CONE_ALPHA, True))
        drawn.append(
            (
                *meshes.tubes(meshes.cone_rim(apex, edges, CONE_HEIGHT_M * s), 0.0006 * s, sides=6)[:3],
                CONE_RGB,
                None,
                1.0,
                True,
            )
        )
        labels = []
        gh = 0.0 if state.gh_force is None else float(np.linalg.norm(state.gh_force))
        if gh > 1.0:
            tail = apex - max(ARROW_MIN_M, gh * state.gh_arrow_m_per_N) * state.gh_force / gh
            drawn.append((*meshes.arrow(tail, apex, ARROW_RADIUS_M * s), GH_ARROW_RGB, None, 1.0, True))
            labels.append((f"GH {gh:.0f} N", tail))
        load = float(np.linalg.norm(state.hand_force))
        if load > 1.0:
            tip = state.grip + max(ARROW_MIN_M, load * state.hand_arrow_m_per_N) * state.hand_force / load
            drawn.append((*meshes.arrow(state.grip, tip, ARROW_RADIUS_M * s), HAND_ARROW_RGB, None, 1.0, True))
            labels.append((f"hand {load:.0f} N", tip))
        poses = self._bone_poses(state)
        points = [mesh[0] for mesh in drawn]
        points += [self._bones[name][0].vertices @ pose[:3, :3].T + pose[:3, 3] for name, pose in poses.items()]
        return _Content(drawn, poses, np.vstack(points), labels)

    # ---- framing and rendering ---------------------------------------------------------------------------
    def render(
        self,
        state: FrameState,
        view: str = "front",
        size: tuple[int, int] = (800, 600),
        focus: np.ndarray | None = None,
    ) -> np.ndarray:
        """One view as an (height, width, 3) uint8 RGB array (no legend), everything drawn inside a margin.
        ``focus`` (k, 3): points to frame instead (e.g. those of a whole task, to keep the framing fixed)."""
        check_views([view])
        width, height = _check_size(size)
        content = self._content(state)
        frame = ViewFrame.of(content.points if focus is None else np.asarray(focus, dtype=float), view, state.side)
        margin = legend.MARGIN_SHARE * min(width, height)
        extent_u, extent_w = frame.size
        metres_per_pixel = max(extent_u / (width - 2 * margin), extent_w / (height - 2 * margin), 1e-5)
        return self._draw(content, state, view, frame, (width, height), metres_per_pixel)

    def _draw(self, content: _Content, state: FrameState, view: str, frame: ViewFrame, size, metres_per_pixel):
        pr = self._pyrender
        width, height = size
        centre = frame.centre(view, state.side)
        # the camera stands back beyond everything along its axis (orthographic: distance only clips)
        ymag = 0.5 * height * metres_per_pixel
        camera = pr.OrthographicCamera(xmag=ymag * width / height, ymag=ymag, znear=0.01, zfar=4.0)
        context, bone_meshes = self._context(width, height)
        scene = pr.Scene(bg_color=(*BACKGROUND_RGB, 1.0), ambient_light=(0.45, 0.45, 0.45))
        for name, pose_bone in content.bone_poses.items():
            scene.add(bone_meshes[name], pose=pose_bone)
        pose = _pose(view, state.side, centre, 2.0)
        scene.add(camera, pose=pose)
        scene.add(pr.DirectionalLight(color=np.ones(3), intensity=2.0), pose=pose)
        scene.add(pr.DirectionalLight(color=np.ones(3), intensity=0.9), pose=_pose("top", state.side, centre, 2.0))
        for vertices, normals, triangles, rgb, colours, alpha, on_top in content.meshes:
            # matte, so the lights do not wash the activation colours out
            material = pr.MetallicRoughnessMaterial(
                baseColorFactor=(*rgb, alpha),
                metallicFactor=0.0,
                roughnessFactor=1.0,
                doubleSided=True,
                alphaMode="BLEND" if alpha < 1 else "OPAQUE",
            )
            primitive = pr.Primitive(
                positions=vertices.astype(np.float32),
                normals=normals.astype(np.float32),
                indices=triangles,
                material=material,
                color_0=None if colours is None else colours.astype(np.float32),
            )
            scene.add(pr.Mesh([primitive], always_on_top=on_top))
        colour, _ = context.render(scene)
        return colour[:, :, :3].copy()

    def figure(
        self,
        state: FrameState,
        views=("front", "side", "top"),
        size: tuple[int, int] = (800, 600),
        focus: np.ndarray | None = None,
        caption: str | None = None,
    ) -> Figure:
        """Several views at one scale, each cell sized to its drawing and framed with a margin, titled, the
        arrows' values written beside them where nothing is drawn, with the legend (and ``caption`` above)."""
        width, height = _check_size(size)
        views = check_views(views)
        content = self._content(state)
        points = content.points if focus is None else np.asarray(focus, dtype=float)
        frames = [ViewFrame.of(points, v, state.side) for v in views]
        sizes = legend.Sizes.of(width, height, bool(caption))
        cells, metres_per_pixel = legend.fit_layout([f.size for f in frames], width, height, sizes)
        drawings = []
        for view, frame, (x, y, w, h) in zip(views, frames, cells):
            # drawn at the picture's size and cut to the cell: one GL context per picture size (OSMesa cannot
            # resize one, and a context per cell size would be made anew for nearly every frame)
            full = self._draw(content, state, view, frame, (width, height), metres_per_pixel)
            left, top = (width - w) // 2, (height - h) // 2
            pixels = np.ascontiguousarray(full[top : top + h, left : left + w])
            anchors = [
                (
                    text,
                    frame.to_pixels(point[None], view, state.side, (width, height), metres_per_pixel)[0] - (left, top),
                )
                for text, point in content.labels
            ]
            drawings.append((VIEW_TITLES[view].format(side=state.side), (x, y, w, h), pixels, anchors))
        activation_known = state.activation is not None
        key = legend.legend_strip(
            width,
            sizes.legend,
            OVER_CAPACITY_RGB,
            colormap_rgb(np.linspace(0, 1, 256)),
            symbols=([("GH contact force (humerus on glenoid), N", GH_ARROW_RGB)] if state.gh_force is not None else [])
            + [("GH stability cone: the force must stay inside", CONE_RGB), ("hand load, N", HAND_ARROW_RGB)],
            title="muscle load, % of capacity (line width grows with it)"
            if activation_known
            else "muscle activation: not computed (grey lines)",
        )
        image, placed = legend.compose(drawings, width, height, sizes, key, caption)
        return Figure(image, [(view, cell, mask, labels) for view, (cell, mask, labels) in zip(views, placed)])

    def _context(self, width: int, height: int):
        if (width, height) not in self._contexts:
            pr = self._pyrender
            meshes_here = {}
            for name, (surface, normals) in self._bones.items():
                material = pr.MetallicRoughnessMaterial(
                    baseColorFactor=(*BONE_RGB, 1.0), metallicFactor=0.0, roughnessFactor=0.8, doubleSided=True
                )
                meshes_here[name] = pr.Mesh(
                    [
                        pr.Primitive(
                            positions=surface.vertices.astype(np.float32),
                            normals=normals,
                            indices=surface.triangles,
                            material=material,
                        )
                    ]
                )
            self._contexts[(width, height)] = (offscreen_renderer(width, height), meshes_here)
        return self._contexts[(width, height)]


def _clip(surface: Surface, axis: int, low: float, high: float) -> Surface:
    """The triangles of ``surface`` whose corners all lie within [low, high] along ``axis``, reindexed."""
    inside = (surface.vertices[:, axis] >= low) & (surface.vertices[:, axis] <= high)
    triangles = surface.triangles[inside[surface.triangles].all(axis=1)]
    used = np.unique(triangles)
    index = np.full(len(surface.vertices), -1, dtype=np.int64)
    index[used] = np.arange(len(used))
    return Surface(surface.vertices[used], index[triangles].astype(np.uint32))


def check_views(views) -> list[str]:
    """The views as a list; an unknown or empty one raises InputError."""
    views = list(views)
    unknown = [v for v in views if v not in VIEWS]
    if unknown or not views:
        raise InputError(
            f"unknown view {unknown[0]!r}: expected one or more of {', '.join(VIEWS)}"
            if unknown
            else f"no view given: expected one or more of {', '.join(VIEWS)}",
            field="views",
        )
    return views


def _check_size(size) -> tuple[int, int]:
    try:
        width, height = (int(v) for v in size)
    except (TypeError, ValueError):
        raise InputError(f"image size {size!r}: expected (width, height) in pixels", field="size") from None
    if not (16 <= width <= 8192 and 16 <= height <= 8192):
        raise InputError(f"image size {width}x{height}: expected 16-8192 pixels each way", field="size")
    return width, height


def _vertex_normals(vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Area-weighted vertex normals (outward for counter-clockwise triangles)."""
    a, b, c = (vertices[triangles[:, k]] for k in range(3))
    face = np.cross(b - a, c - a)
    normals = np.zeros_like(vertices)
    for k in range(3):
        np.add.at(normals, triangles[:, k], face)
    return (normals / np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)).astype(np.float32)


def _unit_sphere(rings: int = 10, sectors: int = 16):
    """(vertices, triangles) of a UV unit sphere."""
    theta = np.linspace(0, np.pi, rings + 1)
    phi = np.linspace(0, 2 * np.pi, sectors, endpoint=False)
    t, p = np.meshgrid(theta, phi, indexing="ij")
    v = np.column_stack([(np.sin(t) * np.cos(p)).ravel(), np.cos(t).ravel(), (np.sin(t) * np.sin(p)).ravel()])
    i, j = np.meshgrid(np.arange(rings), np.arange(sectors), indexing="ij")
    a = (i * sectors + j).ravel()
    b = (i * sectors + (j + 1) % sectors).ravel()
    tri = np.column_stack([a, b, b + sectors, a, b + sectors, a + sectors]).reshape(-1, 3)
    return v, tri.astype(np.uint32)
