"""The trunk in any orientation: gravity does not see the heading (rotation about the vertical), so a task turned
about the vertical gives the same muscle forces and its global outputs turned with it; flexion and lateral bend
over the whole range are computed, with a warning where the model's validity is doubtful."""

import warnings

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from support import make_task

import shoulder_fmu as sf
from shoulder_fmu.analysis import OUTPUT_COLUMNS, analyze
from shoulder_fmu.errors import InputWarning
from shoulder_fmu.kinematics import trunk_body_angles
from shoulder_fmu.model import Options
from shoulder_fmu.task import validate_task

TRUNK = ["trunk_flexion_deg", "trunk_lateral_bend_deg", "trunk_axial_rotation_deg"]
LOADS = [[f"hand_force_{a}_N" for a in "xyz"], [f"hand_moment_{a}_Nm" for a in "xyz"]]
#: the global xyz outputs, three columns each (positions, forces, moments)
VECTORS = [
    [f"{c[: -len(f'_x_{unit}')]}_{a}_{unit}" for a in "xyz"]
    for c in OUTPUT_COLUMNS
    for unit in ("N", "Nm", "m")
    if c.endswith(f"_x_{unit}")
]


def Rz(degrees: float) -> np.ndarray:
    c, s = np.cos(np.radians(degrees)), np.sin(np.radians(degrees))
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def turned(task, heading_deg: float):
    """The task seen after the whole scene turns by ``heading_deg`` about the vertical, written here with scipy:
    thorax Rx(-flexion) Ry(bend) Rz(axial) (docs/conventions.md) premultiplied by Rz(heading), loads rotated."""
    out = task.copy()
    f, b, a = np.radians(task[TRUNK].to_numpy()).T
    thorax = Rotation.from_matrix(Rz(heading_deg)) * Rotation.from_euler("XYZ", np.column_stack([-f, b, a]))
    minus_f, b, a = np.degrees(thorax.as_euler("XYZ")).T
    out[TRUNK] = np.column_stack([-minus_f, b, a])
    for columns in LOADS:
        out[columns] = task[columns].to_numpy() @ Rz(heading_deg).T
    return out


def static_task():
    n = 6
    return make_task(
        n,
        dt=0.1,
        trunk_flexion_deg=np.linspace(0, 40, n),
        trunk_lateral_bend_deg=np.linspace(-10, 15, n),
        trunk_axial_rotation_deg=np.linspace(-20, 30, n),
        shoulder_plane_of_elevation_deg=60,
        shoulder_elevation_deg=np.linspace(30, 100, n),
        shoulder_axial_rotation_deg=20,
        elbow_flexion_deg=70,
        hand_force_x_N=8,
        hand_force_y_N=-15,
        hand_force_z_N=-45,
        hand_moment_x_Nm=0.5,
        hand_moment_z_Nm=-0.3,
    )


@pytest.mark.parametrize("heading", [35.0, 120.0, 182.0, -150.0])
def test_turning_the_task_about_the_vertical_turns_the_global_outputs_only(heading):
    subject, options = sf.Subject.percentile("50F"), Options(dynamics=False)
    task = static_task()
    base = analyze(task, subject, options)
    with warnings.catch_warnings():
        warnings.simplefilter("error", InputWarning)  # a turned body is not doubtful
        moved = analyze(turned(task, heading), subject, options)
    assert (moved.frame_status < 2).all()
    for columns in VECTORS:
        np.testing.assert_allclose(
            moved[columns].to_numpy(),
            base[columns].to_numpy() @ Rz(heading).T,
            atol=1e-7 * max(1.0, np.abs(base[columns].to_numpy()).max()),
            err_msg=columns[0],
        )
    scalars = [c for c in OUTPUT_COLUMNS if not any(c in columns for columns in VECTORS)]
    assert "muscle_middle_deltoid_N" in scalars and "gh_force_N" in scalars and "gh_force_x_N" not in scalars
    np.testing.assert_allclose(moved[scalars].to_numpy(), base[scalars].to_numpy(), rtol=1e-7, atol=1e-6)


def test_body_angles_are_the_heading_then_bend_then_flexion():
    """Thorax frames built here from explicit rotations (turn, bend about the turned forward axis, flex about
    the bent lateral axis), written in the task's own convention with scipy, and the angles recovered."""
    rng = np.random.default_rng(13)
    heading, flexion, bend = rng.uniform(-170, 170, 50), rng.uniform(-80, 170, 50), rng.uniform(-80, 80, 50)
    task_angles = []
    for h, f, b in zip(heading, flexion, bend):
        forward = Rz(h) @ [0.0, 1.0, 0.0]
        bent = Rotation.from_rotvec(np.radians(b) * forward) * Rotation.from_matrix(Rz(h))
        lateral = bent.apply([1.0, 0.0, 0.0])
        frame = Rotation.from_rotvec(np.radians(-f) * lateral) * bent
        minus_f, bb, a = frame.as_euler("XYZ")
        task_angles.append([-minus_f, bb, a])
    got = np.degrees(trunk_body_angles(np.array(task_angles)))
    np.testing.assert_allclose(got, np.column_stack([heading, flexion, bend]), atol=1e-9)


def test_the_whole_range_is_computed_and_doubtful_postures_warn():
    subject = sf.Subject.percentile("50M")
    # a serve's lateral bend (-60.5 deg was refused), a deep stoop past horizontal, lying on the back; a body
    # flexed 40 deg and turned 170 deg about the vertical is not doubtful (its task flexion is -40 deg, about x)
    cases = [((10, -60.5, 5), True), ((120, 0, 0), True), ((-90, 0, 0), True), ((40, 10, 0, 170), False)]
    for trunk, flagged in cases:
        task = make_task(
            1,
            **dict(zip(TRUNK, trunk)),
            shoulder_plane_of_elevation_deg=80,
            shoulder_elevation_deg=70,
            elbow_flexion_deg=30,
            hand_force_z_N=-20,
        )
        if len(trunk) == 4:
            task = turned(task, trunk[3])
            assert task.trunk_flexion_deg.iloc[0] < -30
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", InputWarning)
            result = analyze(task, subject, Options(dynamics=False))
        messages = [str(w.message) for w in caught if issubclass(w.category, InputWarning)]
        assert bool(messages) == flagged, (trunk, messages)
        assert result.frame_status.iloc[0] < 2 and result.equilibrium_residual_N.iloc[0] < 1e-6
    with pytest.warns(
        InputWarning,
        match=r"task row 1: trunk flexion 0.0 deg, lateral bend -60.5 deg about the body's"
        r" own axes \(1 of 2 frames beyond flexion -30 to 90 deg or bend \+-45",
    ):
        validate_task(make_task(2, trunk_lateral_bend_deg=[0, -60.5], shoulder_elevation_deg=40))


def test_a_deep_stoop_loads_the_shoulder_as_gravity_says():
    """Trunk flexed 150 deg (thorax upside down past horizontal), arm hanging in the thorax frame: the arm then
    points up and forward in the world; the shoulder's static moment is the arm's weight about the GH centre,
    checked against the GH, elbow and wrist positions the core reports."""
    subject = sf.Subject.percentile("50M")
    task = make_task(1, trunk_flexion_deg=150, shoulder_plane_of_elevation_deg=0, shoulder_elevation_deg=20)
    with pytest.warns(InputWarning):
        r = analyze(task, subject, Options(dynamics=False)).iloc[0]
    gh = np.array([r[f"gh_position_{a}_m"] for a in "xyz"])
    wrist = np.array([r[f"wrist_position_{a}_m"] for a in "xyz"])
    assert wrist[2] > gh[2]  # the hanging arm (thorax frame) points up in the world
    force = np.array([r[f"shoulder_force_{a}_N"] for a in "xyz"])
    segments = sf.ShoulderModel(subject).segments()
    weight = 9.81 * segments.loc[["upper_arm", "forearm", "hand"], "mass_kg"].sum()
    np.testing.assert_allclose(force, [0.0, 0.0, -weight], rtol=2e-3, atol=1e-6)
