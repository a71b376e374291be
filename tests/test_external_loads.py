"""The external dynamic moment module (seed 2.3) against closed-form statics and an independent Newton-Euler
evaluation of a pendulum, plus the static/dynamic and left/right relations."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from support import make_task

import shoulder_fmu as sf
from shoulder_fmu import _native as nat

G = 9.81
SUBJECT = sf.Subject.percentile("50M")


def xyz(result, stem, unit, row=0):
    return result[[f"{stem}_{a}_{unit}" for a in "xyz"]].to_numpy()[row]


@pytest.fixture(scope="module")
def seg():
    return sf.ShoulderModel(SUBJECT).segments()


def arm_lever_sums(seg):
    """First moments of the straight arm about GH: sum of m_i * distance of the CoM from GH, and total mass."""
    lua, lfa = seg.loc["upper_arm", "length_m"], seg.loc["forearm", "length_m"]
    moment = (
        seg.loc["upper_arm", "mass_kg"] * seg.loc["upper_arm", "com_m"]
        + seg.loc["forearm", "mass_kg"] * (lua + seg.loc["forearm", "com_m"])
        + seg.loc["hand", "mass_kg"] * (lua + lfa + seg.loc["hand", "com_m"])
    )
    return moment, seg.mass_kg.sum(), lua + lfa + seg.loc["hand", "length_m"]


@pytest.mark.parametrize("load", [0.0, 49.05])
def test_horizontal_arm_abducted_gives_the_hand_calculated_shoulder_moment(seg, load):
    task = make_task(shoulder_elevation_deg=90, shoulder_plane_of_elevation_deg=0, hand_force_z_N=-load)
    result = sf.analyze(task, SUBJECT)
    first_moment, mass, reach = arm_lever_sums(seg)
    # arm along +x: r x F with F = -z gives a moment about +y
    expected = np.array([0.0, G * first_moment + load * reach, 0.0])
    np.testing.assert_allclose(xyz(result, "shoulder_moment", "Nm"), expected, atol=1e-10)
    np.testing.assert_allclose(xyz(result, "shoulder_force", "N"), [0, 0, -G * mass - load], atol=1e-10)
    # the arm points along +x from the GH centre
    np.testing.assert_allclose(
        xyz(result, "grip_position", "m") - xyz(result, "gh_position", "m"), [reach, 0, 0], atol=1e-12
    )


def test_horizontal_arm_forward_flexed_gives_a_moment_about_minus_x(seg):
    task = make_task(shoulder_elevation_deg=90, shoulder_plane_of_elevation_deg=90, hand_force_z_N=-20.0)
    result = sf.analyze(task, SUBJECT)
    first_moment, _, reach = arm_lever_sums(seg)
    np.testing.assert_allclose(
        xyz(result, "shoulder_moment", "Nm"), [-(G * first_moment + 20.0 * reach), 0, 0], atol=1e-10
    )
    # elbow: only the forearm and hand beyond it
    lfa = seg.loc["forearm", "length_m"]
    elbow_first = seg.loc["forearm", "mass_kg"] * seg.loc["forearm", "com_m"] + seg.loc["hand", "mass_kg"] * (
        lfa + seg.loc["hand", "com_m"]
    )
    assert result.elbow_moment_x_Nm[0] == pytest.approx(
        -(G * elbow_first + 20.0 * (lfa + seg.loc["hand", "length_m"])), abs=1e-10
    )


def test_hand_moment_passes_straight_to_every_joint():
    task = make_task(shoulder_elevation_deg=30, elbow_flexion_deg=40, hand_moment_x_Nm=3.0, hand_moment_z_Nm=-2.0)
    base = sf.analyze(make_task(shoulder_elevation_deg=30, elbow_flexion_deg=40), SUBJECT)
    loaded = sf.analyze(task, SUBJECT)
    for joint in ("wrist", "elbow", "shoulder"):
        np.testing.assert_allclose(
            xyz(loaded, f"{joint}_moment", "Nm") - xyz(base, f"{joint}_moment", "Nm"), [3, 0, -2], atol=1e-12
        )


def rot(axis, angle):
    return Rotation.from_euler(axis, angle).as_matrix()


def test_forearm_pendulum_matches_an_independent_newton_euler_solution(seg):
    """Arm hanging, elbow swinging theta(t) = 40 + 30 sin(2 pi 1.5 t) deg. Oracle: rigid forearm + hand about the
    fixed elbow axis (global x), centre-of-mass accelerations and angular momentum written out by hand."""
    w, t = 2 * np.pi * 1.5, np.linspace(0, 1, 11)
    theta = np.radians(40) + np.radians(30) * np.sin(w * t)
    thetad = np.radians(30) * w * np.cos(w * t)
    thetadd = -np.radians(30) * w**2 * np.sin(w * t)
    model = sf.ShoulderModel(SUBJECT, sf.Options(dynamics=True))
    x = np.zeros((len(t), nat.NINPUT_DOUBLES))
    elbow = [r["name"] for r in nat.INPUTS].index("elbow_flexion")
    x[:, elbow], x[:, nat.NIN + elbow], x[:, nat.NIN + nat.NQ + elbow] = theta, thetad, thetadd
    out, status = model.run(x)
    assert (status == 0).all()
    col = {r["name"]: i for i, r in enumerate(nat.OUTPUTS)}
    thorax = np.array([[0, 0, 1.0], [1.0, 0, 0], [0, 1.0, 0]])  # ISB thorax axes in global (upright)
    for k in range(len(t)):
        elbow = out[k, col["elbow_position_x"] : col["elbow_position_x"] + 3]
        moment = np.zeros(3)
        n = thorax @ np.array([0, 0, 1.0])  # humerus z = thorax z = global x with the arm hanging
        for name, offset in (("forearm", 0.0), ("hand", seg.loc["forearm", "length_m"])):
            m, d = seg.loc[name, "mass_kg"], offset + seg.loc[name, "com_m"]
            R = thorax @ rot("z", theta[k]) @ rot("y", np.pi / 2)  # forearm = hand frame (wrist straight)
            r = R @ np.array([0, -d, 0])  # elbow -> centre of mass
            omega, alpha = thetad[k] * n, thetadd[k] * n
            acc = np.cross(alpha, r) + np.cross(omega, np.cross(omega, r))  # elbow fixed
            inertia = (
                R @ np.diag(seg.loc[name, ["inertia_x_kgm2", "inertia_y_kgm2", "inertia_z_kgm2"]].to_numpy(float)) @ R.T
            )
            hdot = inertia @ alpha + np.cross(omega, inertia @ omega)
            moment += np.cross(r, m * (np.array([0, 0, -G]) - acc)) - hdot
        got = out[k, col["elbow_moment_x"] : col["elbow_moment_x"] + 3]
        np.testing.assert_allclose(got, moment, rtol=1e-9, atol=1e-12 * np.abs(moment).max())
        assert np.allclose(elbow, out[0, col["elbow_position_x"] : col["elbow_position_x"] + 3])


def test_static_equals_dynamic_when_the_posture_is_still():
    task = make_task(
        n=50, shoulder_elevation_deg=60, shoulder_plane_of_elevation_deg=45, elbow_flexion_deg=80, hand_force_z_N=-30.0
    )
    result = sf.analyze(task, SUBJECT, sf.Options(dynamics=True))
    for joint in ("wrist", "elbow", "shoulder"):
        for kind in ("force", "moment"):
            unit = "N" if kind == "force" else "Nm"
            dyn = result[[f"{joint}_{kind}_{a}_{unit}" for a in "xyz"]].to_numpy()
            sta = result[[f"{joint}_static_{kind}_{a}_{unit}" for a in "xyz"]].to_numpy()
            np.testing.assert_allclose(dyn, sta, atol=1e-9)


def test_a_fast_reach_changes_the_dynamic_but_not_the_static_moment():
    t = np.arange(0, 1.0, 0.01)
    elevation = 20 + 70 * (1 - np.cos(np.pi * t)) / 2  # 20 -> 90 deg in 1 s
    task = make_task(n=len(t), shoulder_elevation_deg=elevation, shoulder_plane_of_elevation_deg=90)
    result = sf.analyze(task, SUBJECT, sf.Options(filter_cutoff_hz=None))
    static = sf.analyze(task, SUBJECT, sf.Options(dynamics=False))
    np.testing.assert_allclose(result.shoulder_static_moment_x_Nm, static.shoulder_moment_x_Nm, atol=1e-9)
    launch = result.shoulder_moment_x_Nm[5] - result.shoulder_static_moment_x_Nm[5]
    # accelerating the arm upward in flexion needs extra flexion moment: the external moment about -x grows
    assert launch < -0.5


def test_the_left_arm_of_a_mirrored_task_gives_the_mirrored_answer():
    common = dict(
        n=30,
        shoulder_elevation_deg=np.linspace(20, 80, 30),
        shoulder_plane_of_elevation_deg=30,
        elbow_flexion_deg=60,
        trunk_flexion_deg=15,
    )
    right = make_task(
        **common,
        trunk_lateral_bend_deg=10,
        trunk_axial_rotation_deg=5,
        hand_force_x_N=12.0,
        hand_force_y_N=-7.0,
        hand_force_z_N=-40.0,
        hand_moment_y_Nm=1.5,
    )
    left = make_task(
        **common,
        trunk_lateral_bend_deg=-10,
        trunk_axial_rotation_deg=-5,
        hand_force_x_N=-12.0,
        hand_force_y_N=-7.0,
        hand_force_z_N=-40.0,
        hand_moment_y_Nm=-1.5,
    )
    r = sf.analyze(right, SUBJECT, sf.Options(side="right"))
    lt = sf.analyze(left, SUBJECT, sf.Options(side="left"))
    for joint in ("wrist", "elbow", "shoulder"):
        np.testing.assert_allclose(
            xyz(lt, f"{joint}_force", "N"), xyz(r, f"{joint}_force", "N") * [-1, 1, 1], atol=1e-9
        )
        np.testing.assert_allclose(
            xyz(lt, f"{joint}_moment", "Nm"), xyz(r, f"{joint}_moment", "Nm") * [1, -1, -1], atol=1e-9
        )
    np.testing.assert_allclose(xyz(lt, "grip_position", "m"), xyz(r, "grip_position", "m") * [-1, 1, 1], atol=1e-12)
    assert xyz(lt, "gh_position", "m")[0] < 0 < xyz(r, "gh_position", "m")[0]
