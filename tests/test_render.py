"""Off-screen rendering: the .vtp reader, bone placement, and real pixels (where the arm is, colour by activation)."""

import dataclasses
import shutil

import numpy as np
import pytest
from support import DATA, make_task

import shoulder_fmu as sf
from shoulder_fmu import _native as nat
from shoulder_fmu import render
from shoulder_fmu.errors import InputError
from shoulder_fmu.render import bones, meshes, offscreen
from shoulder_fmu.render.scene import BACKGROUND_RGB
from shoulder_fmu.render.vtp import read_vtp

SUBJECT = sf.Subject.percentile("50M")
SIZE = (240, 180)

VTP = """<?xml version="1.0"?>
<VTKFile type="PolyData" version="0.1">
  <PolyData>
    <Piece NumberOfPoints="{n}" NumberOfPolys="2">
      <Points><DataArray type="Float32" NumberOfComponents="3" format="{fmt}">{points}</DataArray></Points>
      <Polys>
        <DataArray type="Int32" Name="connectivity" format="ascii">0 1 2 3 0 2 4</DataArray>
        <DataArray type="Int32" Name="offsets" format="ascii">4 7</DataArray>
      </Polys>
    </Piece>
  </PolyData>
</VTKFile>
"""
POINTS = "0 0 0  1 0 0  1 1 0  0 1 0  0 0 1"


def write_vtp(tmp_path, text, name="mesh.vtp"):
    path = tmp_path / name
    path.write_text(text)
    return path


# ---- .vtp reader ----------------------------------------------------------------------------------------------


def test_vtp_reads_points_and_splits_polygons_into_fans(tmp_path):
    surface = read_vtp(write_vtp(tmp_path, VTP.format(n=5, fmt="ascii", points=POINTS)))
    assert surface.vertices.shape == (5, 3)
    np.testing.assert_array_equal(surface.vertices[2], [1, 1, 0])
    # the quad 0-1-2-3 becomes two triangles sharing corner 0, then the triangle 0-2-4
    np.testing.assert_array_equal(surface.triangles, [[0, 1, 2], [0, 2, 3], [0, 2, 4]])


def test_vtp_reads_every_bone_mesh_of_the_data():
    for name in bones.BONE_BODY:
        surface = read_vtp(DATA / "bones" / name)
        assert len(surface.triangles) > 300
        assert surface.triangles.max() < len(surface.vertices)
        # metres: every bone is between 5 cm and 60 cm across
        assert 0.05 < np.ptp(surface.vertices, axis=0).max() < 0.6


@pytest.mark.parametrize(
    "text, expected",
    [
        (VTP.format(n=6, fmt="ascii", points=POINTS), "15 coordinates for NumberOfPoints=6"),
        (VTP.format(n=5, fmt="binary", points=POINTS), 'expected format="ascii"'),
        (VTP.format(n=5, fmt="ascii", points=POINTS.replace("1 1 0", "1 nan 0")), "NaN or infinite"),
        (VTP.format(n=5, fmt="ascii", points=POINTS).replace("0 2 4<", "0 2 9<"), "vertex index out of range 0..4"),
        (VTP.format(n=5, fmt="ascii", points=POINTS).replace("</Piece>", ""), "not well-formed XML"),
    ],
)
def test_vtp_bad_content_names_file_and_what_was_expected(tmp_path, text, expected):
    path = write_vtp(tmp_path, text)
    with pytest.raises(InputError, match=expected) as error:
        read_vtp(path)
    assert str(path) in str(error.value)


def test_vtp_malformed_xml_names_the_line(tmp_path):
    path = write_vtp(tmp_path, VTP.format(n=5, fmt="ascii", points=POINTS).replace("</Piece>", ""))
    with pytest.raises(InputError, match=r"line \d+"):
        read_vtp(path)


# ---- platform choice --------------------------------------------------------------------------------------------


def test_platform_is_osmesa_when_it_has_core_contexts_else_egl(monkeypatch):
    monkeypatch.delenv(offscreen.PLATFORM_VARIABLE, raising=False)
    libs = {"OSMesa": "libOSMesa.so.8", "EGL": "libEGL.so.1"}
    everything = lambda lib, symbol: lib is not None  # noqa: E731
    assert offscreen.choose_platform(libs.get, everything) == "osmesa"
    old_osmesa = lambda lib, symbol: symbol != "OSMesaCreateContextAttribs" and lib is not None  # noqa: E731
    assert offscreen.choose_platform(libs.get, old_osmesa) == "egl"
    assert offscreen.choose_platform({"EGL": "libEGL.so.1"}.get, everything) == "egl"
    with pytest.raises(offscreen.OffscreenUnavailable, match="apt-get install libosmesa6"):
        offscreen.choose_platform({}.get, everything)
    monkeypatch.setenv(offscreen.PLATFORM_VARIABLE, "egl")
    assert offscreen.choose_platform(libs.get, everything) == "egl"


# ---- bone placement ---------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def abduction():
    """Right arm abducted to the horizontal, elbow straight; the same arm hanging; and the left arm abducted."""
    task = make_task(
        2, dt=1.0, shoulder_elevation_deg=[90.0, 0.0], shoulder_plane_of_elevation_deg=0.0, hand_force_z_N=-20.0
    )
    return render.frame_states(task, SUBJECT), render.frame_states(task.assign(side="left"), SUBJECT)


@pytest.fixture(scope="module")
def renderer(abduction):
    with render.Renderer(abduction[0].fit_frame, DATA / "bones") as r:
        yield r


def test_bones_land_on_the_model_landmarks(renderer, abduction):
    """Each mesh's landmarks, placed with the fit and posed on a frame, fall on the model's joint centres."""
    state, frame = abduction[0][0], abduction[0].fit_frame
    surfaces = bones.load_bones(DATA / "bones")
    mesh = bones.mesh_landmarks(surfaces)
    poses = renderer._bone_poses(state)

    def placed(bone, point):
        return poses[bone][:3, :3] @ point + poses[bone][:3, 3]

    np.testing.assert_allclose(placed("ground_r_clavicle.vtp", mesh["sc"]), frame["sc"], atol=1e-9)
    np.testing.assert_allclose(placed("ground_r_clavicle.vtp", mesh["ac"]), frame["ac"], atol=1e-9)
    np.testing.assert_allclose(placed("arm_r_humerus.vtp", mesh["gh"] * 0), frame["gh"], atol=1e-9)
    np.testing.assert_allclose(placed("arm_r_humerus.vtp", bones.ARM26_ELBOW_IN_HUMERUS), frame["elbow"], atol=1e-9)
    np.testing.assert_allclose(placed("arm_r_radius.vtp", mesh["wrist"]), frame["wrist"], atol=1e-9)
    # the scapula is a least-squares fit of four landmarks: within 1 cm each
    assert max(renderer.fit.scapula_residual_m.values()) < 0.01
    np.testing.assert_allclose(placed("ground_r_scapula.vtp", mesh["gh"]), frame["gh"], atol=0.01)


def test_fit_similarity_recovers_a_known_transform():
    rng = np.random.default_rng(3)
    source = rng.normal(size=(5, 3))
    angle = 0.7
    rotation = np.array([[np.cos(angle), -np.sin(angle), 0], [np.sin(angle), np.cos(angle), 0], [0, 0, 1]])
    target = 1.3 * source @ rotation.T + [0.1, -0.2, 0.3]
    m, residual = bones.fit_similarity(source, target)
    np.testing.assert_allclose(m[:3, :3], 1.3 * rotation, atol=1e-12)
    np.testing.assert_allclose(residual, 0, atol=1e-12)


def test_cone_edges_match_the_dislocation_ratios():
    """Along each edge, shear over compression is the Lippitt & Matsen ratio times the multiplier."""
    glenoid = np.linalg.qr(np.random.default_rng(1).normal(size=(3, 3)))[0]
    edges = meshes.cone_edges(glenoid, multiplier=0.6)
    compression = edges @ glenoid[:, 0]
    shear = np.linalg.norm(edges - compression[:, None] * glenoid[:, 0], axis=1)
    np.testing.assert_allclose(shear / compression, 0.6 * meshes.CONE_RATIOS, rtol=1e-12)


def _margin_from_drawn_cone(force, glenoid, multiplier):
    """1 - (shear over compression) / (the drawn cone's allowed ratio in that shear direction)."""
    edges = meshes.cone_edges(glenoid, multiplier)
    normal, superior, anterior = glenoid[:, 0], glenoid[:, 1], glenoid[:, 2]
    # each edge, reversed, is a force of compression 1 and shear ratio x direction: its ratio point
    polygon = -np.column_stack([edges @ superior, edges @ anterior]) / (edges @ normal)[:, None]
    compression = -force @ normal
    ratio = np.array([force @ superior, force @ anterior]) / compression
    direction = ratio / np.linalg.norm(ratio)
    for a, b in zip(polygon, np.roll(polygon, -1, axis=0)):  # the polygon side the shear direction crosses
        weight, reach = np.linalg.solve(np.column_stack([a - b, -direction]), -b)
        if -1e-12 <= weight <= 1 + 1e-12 and reach > 0:
            return 1.0 - np.linalg.norm(ratio) / reach
    raise AssertionError("no side of the cone crossed")


@pytest.mark.parametrize("multiplier", [1.0, 0.6])
def test_drawn_stability_cone_is_the_models(multiplier):
    """The margin of the solver's GH force to the drawn cone equals the core's gh_stability_margin."""
    from shoulder_fmu import geometry

    task = make_task(
        6,
        dt=1.0,
        shoulder_plane_of_elevation_deg=np.linspace(-20, 110, 6),
        shoulder_elevation_deg=np.linspace(30, 120, 6),
        elbow_flexion_deg=30.0,
        hand_force_z_N=-40.0,
        hand_force_y_N=np.linspace(-30, 30, 6),
    )
    options = sf.Options(dynamics=False, stability_multiplier=multiplier)
    result = sf.analyze(task, SUBJECT, options)
    frames = geometry.compute(task, SUBJECT, options).frames
    for i, frame in enumerate(frames):
        force = result.loc[i, ["gh_force_x_N", "gh_force_y_N", "gh_force_z_N"]].to_numpy(dtype=float)
        drawn = _margin_from_drawn_cone(force, frame["glenoid_R"], multiplier)
        assert drawn == pytest.approx(result.loc[i, "gh_stability_margin"], abs=1e-6)


def test_tubes_follow_the_polylines():
    line = np.array([[0, 0, 0], [0.1, 0, 0], [0.1, 0.1, 0]])
    v, n, t, owner = meshes.tubes([line, line + 1], radius=0.01, sides=8)
    assert len(v) == 2 * 3 * 8 and set(owner) == {0, 1}
    # every ring vertex lies one radius from its path point, along its normal
    centres = np.repeat(np.vstack([line, line + 1]), 8, axis=0)
    np.testing.assert_allclose(np.linalg.norm(v - centres, axis=1), 0.01, rtol=1e-12)
    np.testing.assert_allclose(v - centres, 0.01 * n, atol=1e-12)
    assert t.max() < len(v)


# ---- pixels -----------------------------------------------------------------------------------------------------


def _foreground(image):
    return np.any(np.abs(image.astype(int) - np.array(BACKGROUND_RGB) * 255) > 8, axis=2)


def _centred_focus(state):
    """Frame every view on a box centred on the thorax origin (IJ), 1.9 m wide and 0.9 m high, so the image centre
    is IJ and an arm stretched to the side fits."""
    ij = state.body_p[0]
    corners = np.array([[x, y, z] for x in (-0.95, 0.95) for y in (-0.95, 0.95) for z in (-0.45, 0.45)])
    return ij + corners


def test_image_is_not_blank(renderer, abduction):
    image = renderer.render(abduction[0][0], "front", SIZE)
    assert image.shape == (SIZE[1], SIZE[0], 3) and image.dtype == np.uint8
    assert 0.05 < _foreground(image).mean() < 0.9
    assert len(np.unique(image.reshape(-1, 3), axis=0)) > 200  # shaded surfaces, not flat fills


@pytest.mark.parametrize(
    "side, view, arm_on",
    [("right", "front", "left"), ("right", "back", "right"), ("left", "front", "right"), ("left", "back", "left")],
)
def test_abducted_arm_is_on_the_expected_side_of_the_image(renderer, abduction, side, view, arm_on):
    """Seen from the front, the subject's right arm is on the viewer's left; from behind, on the viewer's right.
    The arm's pixels are those the abduction adds to the hanging-arm picture, both framed on the thorax origin."""
    states = abduction[0] if side == "right" else abduction[1]
    raised, hanging = states[0], states[1]
    focus = _centred_focus(raised)
    size = (400, 200)
    arm = _foreground(renderer.render(raised, view, size, focus)) & ~_foreground(
        renderer.render(hanging, view, size, focus)
    )
    columns = np.nonzero(arm)[1]
    assert len(columns) > 300
    centre = size[0] / 2
    if arm_on == "left":
        assert np.median(columns) < centre - 0.1 * size[0]
    else:
        assert np.median(columns) > centre + 0.1 * size[0]


def _luminance(rgb):
    """Relative luminance (Rec. 709 weights) of RGB values in 0-255: what a greyscale print keeps."""
    return np.asarray(rgb, dtype=float) @ np.array([0.2126, 0.7152, 0.0722])


def test_the_colour_scale_darkens_with_the_load():
    """Printed in grey the scale still reads light (at rest) to dark (at capacity), and over capacity is dark."""
    values = np.linspace(0, 1, 101)
    grey = _luminance(255 * render.colormap_rgb(values))
    assert np.all(np.diff(grey) < 0)
    assert grey[0] > 220 and grey[-1] < 40
    assert _luminance(255 * render.colormap_rgb(np.array([1.3])))[0] < 80


def test_an_idle_muscle_is_lighter_and_thinner_than_an_active_one(renderer, abduction):
    """The middle deltoid at rest and at 80 %, everything else at rest: where the two pictures differ, the idle
    muscle's pixels are lighter, and fewer of them are muscle-coloured (a thinner line)."""
    state = abduction[0][0]
    deltoid = nat.MUSCLES.index("middle_deltoid")
    idle = np.zeros(len(nat.MUSCLES))
    active = idle.copy()
    active[deltoid] = 0.8
    size = (480, 360)
    at_rest = renderer.render(dataclasses.replace(state, activation=idle), "back", size)
    loaded = renderer.render(dataclasses.replace(state, activation=active), "back", size)
    changed = np.any(np.abs(loaded.astype(int) - at_rest.astype(int)) > 30, axis=2)
    assert changed.sum() > 30
    assert np.mean(_luminance(at_rest[changed])) > np.mean(_luminance(loaded[changed])) + 60
    reddish = lambda image: (image[:, :, 0].astype(int) - image[:, :, 2].astype(int)) > 60  # noqa: E731
    assert (reddish(loaded) & changed).sum() > 2 * (reddish(at_rest) & changed).sum()


def test_over_capacity_renders_in_the_over_colour(renderer, abduction):
    state = abduction[0][0]
    activation = np.zeros(len(nat.MUSCLES))
    activation[nat.MUSCLES.index("middle_deltoid")] = 1.3
    image = renderer.render(dataclasses.replace(state, activation=activation), "back", SIZE)
    r, g, b = (image[:, :, k].astype(int) for k in range(3))
    assert np.count_nonzero((b > r + 40) & (b > g + 20) & (b < 200)) > 15  # dark blue, beyond the red scale


def test_gh_force_arrow_is_drawn_over_the_bones_towards_the_glenoid(renderer, abduction):
    """The dark arrow appears with a GH force (it sits inside the humeral head, so it is drawn on top); its tip
    is at the glenoid, so a force pushing down into the glenoid draws it above where a force pushing up does."""
    state = abduction[0][0]
    corners = np.array([[x, y, z] for x in (-0.2, 0.2) for y in (-0.2, 0.2) for z in (-0.1, 0.1)])
    focus = state.glenoid_centre + corners  # a 40 cm wide window on the shoulder
    size = (400, 200)

    def dark_grey(image):
        rgb = image.astype(int)
        return (rgb.max(axis=2) < 110) & (rgb.max(axis=2) - rgb.min(axis=2) < 25)

    without = dark_grey(renderer.render(state, "front", size, focus))
    rows = {}
    for name, fz in (("down", -1500.0), ("up", 1500.0)):
        pushed = dataclasses.replace(state, gh_force=np.array([0.0, 0.0, fz]))
        arrow = dark_grey(renderer.render(pushed, "front", size, focus)) & ~without
        assert arrow.sum() > 20
        rows[name] = np.median(np.nonzero(arrow)[0])
    assert rows["down"] < rows["up"] - 3  # image rows grow downwards


def test_views_picture_has_legend_and_titles(renderer, abduction):
    image = renderer.figure(abduction[0][0], ("front", "side", "top"), (480, 360)).image
    assert image.shape == (360, 480, 3)
    rows = np.flatnonzero(_foreground(image).any(axis=1))
    assert rows[-1] > 0.5 * 360  # the legend under the views


# ---- framing of the report's pictures ----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def analysed():
    """Frames of analysed tasks, as a report draws them: the example's load holding at 100 N, a 20 N raise at
    its start and its top, and the arm hanging with a light forward pull."""
    from shoulder_fmu.posture import load_holding_task

    holding = load_holding_task(SUBJECT)
    n = 41
    lift = make_task(
        n,
        dt=0.05,
        shoulder_plane_of_elevation_deg=45.0,
        shoulder_elevation_deg=np.linspace(5, 90, n),
        elbow_flexion_deg=15.0,
        hand_force_z_N=-20.0,
    )
    hang = make_task(2, dt=0.05, shoulder_elevation_deg=5.0, hand_force_y_N=15.0)
    states = {}
    for name, task, frames in (("holding", holding, (5,)), ("raise", lift, (0, n - 1)), ("hanging", hang, (0,))):
        drawn = render.frame_states(task, SUBJECT, sf.Options(), sf.analyze(task, SUBJECT))
        states.update({f"{name} frame {k}": drawn[k] for k in frames})
    return states


@pytest.mark.parametrize("size", [(700, 525), (1000, 450)])
@pytest.mark.parametrize("name", ["holding frame 5", "raise frame 0", "raise frame 40", "hanging frame 0"])
def test_every_view_keeps_the_drawing_inside_a_margin_and_fills_it(renderer, analysed, name, size):
    """No drawn pixel touches a view's border, and the drawing spans at least 60 % of the view's width or height."""
    figure = renderer.figure(analysed[name], ("front", "side", "top"), size, caption="a caption")
    for view, (x, y, w, h), drawn, _ in figure.cells:
        assert drawn.shape == (h, w)
        border = np.concatenate([drawn[:2].ravel(), drawn[-2:].ravel(), drawn[:, :2].ravel(), drawn[:, -2:].ravel()])
        assert not border.any(), view
        rows, columns = np.flatnonzero(drawn.any(axis=1)), np.flatnonzero(drawn.any(axis=0))
        spans = ((columns[-1] - columns[0] + 1) / w, (rows[-1] - rows[0] + 1) / h)
        assert max(spans) >= 0.6, (view, spans)
        assert 0 <= x and x + w <= size[0] and 0 <= y and y + h <= size[1]


@pytest.mark.parametrize("name", ["holding frame 5", "raise frame 40"])
def test_all_views_of_a_picture_have_one_scale(renderer, analysed, name):
    """Front and side views share the vertical (up), side and top the forward axis: at one scale the front and
    side drawings are as many pixels tall, and the side drawing is as wide as the top one is tall."""
    cells = {
        view: drawn for view, _, drawn, _ in renderer.figure(analysed[name], ("front", "side", "top"), (900, 675)).cells
    }

    def extent(mask, axis):
        filled = np.flatnonzero(mask.any(axis=axis))
        return filled[-1] - filled[0] + 1

    assert abs(extent(cells["front"], 1) - extent(cells["side"], 1)) <= 2
    assert abs(extent(cells["side"], 0) - extent(cells["top"], 1)) <= 2


@pytest.mark.parametrize("name", ["holding frame 5", "raise frame 40"])
def test_arrow_values_are_written_where_nothing_is_drawn(renderer, analysed, name):
    state = analysed[name]
    figure = renderer.figure(state, ("front", "side", "top"), (900, 675))
    for view, (x, y, _, _), drawn, labels in figure.cells:
        assert sorted(text for text, _ in labels) == sorted(
            [f"GH {np.linalg.norm(state.gh_force):.0f} N", f"hand {np.linalg.norm(state.hand_force):.0f} N"]
        )
        for text, (x0, y0, x1, y1) in labels:
            inside = drawn[max(0, y0 - y) : max(0, y1 - y), max(0, x0 - x) : max(0, x1 - x)]
            assert not inside.any(), (view, text)
            assert figure.image[y0:y1, x0:x1].min() < 100  # the text is there


def test_pictures_of_many_frames_keep_one_gl_context_per_size(renderer, analysed):
    """Cells change size from frame to frame; the GL contexts (and the bones uploaded to each) must not."""
    before = set(renderer._contexts)
    for state in analysed.values():
        renderer.figure(state, ("front", "side", "top"), (640, 480))
    assert set(renderer._contexts) - before == {(640, 480)}


def test_arrows_are_long_enough_to_see():
    """The task's largest hand load is drawn HAND_ARROW_MAX_M long (and a small force at least ARROW_MIN_M): a
    20 N load is not a 2 cm stub."""
    from shoulder_fmu.render import scene

    task = make_task(3, dt=0.05, shoulder_elevation_deg=30.0, hand_force_z_N=[-5.0, -20.0, -2.0])
    states = render.frame_states(task, SUBJECT)
    assert states[1].hand_arrow_m_per_N * 20.0 == pytest.approx(scene.HAND_ARROW_MAX_M)
    assert scene.ARROW_MIN_M >= 0.03 and scene.HAND_ARROW_MAX_M >= 0.1


def test_egl_fallback_draws_the_same_picture(renderer, abduction, tmp_path):
    """The same frame drawn through EGL in a fresh process (the platform is fixed at PyOpenGL's first import)
    matches this process' picture (OSMesa unless PYOPENGL_PLATFORM says otherwise): the same pixels, apart from
    the edges, which EGL's multisampled framebuffer smooths."""
    import os
    import subprocess
    import sys

    script = f"""
import numpy as np, pandas as pd, shoulder_fmu as sf
from shoulder_fmu import render
task = pd.DataFrame({{"time_s": [0.0], "shoulder_plane_of_elevation_deg": [0.0], "shoulder_elevation_deg": [90.0],
                      "hand_force_z_N": [-20.0]}})
states = render.frame_states(task, sf.Subject.percentile("50M"))
with render.Renderer(states.fit_frame) as r:
    np.save({str(tmp_path / "egl.npy")!r}, r.render(states[0], "front", {SIZE!r}))
"""
    env = {**os.environ, "PYOPENGL_PLATFORM": "egl"}
    done = subprocess.run(
        [sys.executable, "-c", script], env=env, cwd=tmp_path, capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr
    egl = np.load(tmp_path / "egl.npy")
    here = renderer.render(abduction[0][0], "front", SIZE)
    assert np.mean(np.abs(egl.astype(int) - here.astype(int))) < 3.0
    assert np.mean(_foreground(egl) != _foreground(here)) < 0.05


# ---- bad input --------------------------------------------------------------------------------------------------


def test_missing_bone_file_is_named(tmp_path, abduction):
    for name in bones.BONE_BODY:
        shutil.copy(DATA / "bones" / name, tmp_path / name)
    (tmp_path / "arm_r_humerus.vtp").unlink()
    with pytest.raises(InputError, match="arm_r_humerus.vtp: bone mesh file not found"):
        render.Renderer(abduction[0].fit_frame, tmp_path)


def test_nan_in_a_frame_is_refused(abduction):
    state = abduction[0][0]
    with pytest.raises(InputError, match="gh_force"):
        dataclasses.replace(state, gh_force=np.array([np.nan, 0.0, 0.0]))
    with pytest.raises(InputError, match="results row 1.*activation_biceps_1"):
        result = make_task(2)
        for m in nat.MUSCLES:
            result[f"activation_{m}"] = 0.1
        result.loc[1, "activation_biceps_1"] = np.nan
        render.frame_states(make_task(2, shoulder_elevation_deg=30.0), SUBJECT, result=result)


def test_bad_view_and_size_are_refused(renderer, abduction):
    with pytest.raises(InputError, match="unknown view 'left'"):
        renderer.render(abduction[0][0], "left", SIZE)
    with pytest.raises(InputError, match="image size 4x4"):
        renderer.render(abduction[0][0], "front", (4, 4))
    with pytest.raises(InputError, match="image size 120x60: no room for 3 view"):
        renderer.figure(abduction[0][0], ("front", "side", "top"), (120, 60))


def test_installed_bones_are_the_data_files():
    for name in bones.BONE_BODY:
        assert (bones.default_bones_dir() / name).read_bytes() == (DATA / "bones" / name).read_bytes()
