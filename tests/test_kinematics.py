"""Rotation conventions: the core's sequences against scipy, round trips, the Y-X-Y singularity, and the
segment-vector conversion used by the adapters against the core's own forward kinematics."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from support import make_task

import shoulder_fmu as sf
from shoulder_fmu import kinematics as kin

RNG = np.random.default_rng(7)


def random_angles(n, middle_range):
    a = RNG.uniform(-np.pi, np.pi, (n, 3))
    a[:, 1] = RNG.uniform(*middle_range, n)
    return a


def test_seed_321_is_the_global_to_local_matrix_of_intrinsic_zyx():
    angles = random_angles(200, (-np.pi / 2, np.pi / 2))
    expected = Rotation.from_euler("ZYX", angles).as_matrix().transpose(0, 2, 1)
    np.testing.assert_allclose(kin.angles_to_matrix("321", angles), expected, atol=1e-14)
    # first row of the seed's eq. 3: (cos psi cos theta, sin psi cos theta, -sin theta)
    psi, theta, phi = angles[0]
    np.testing.assert_allclose(
        kin.angles_to_matrix("321", angles[0])[0],
        [np.cos(psi) * np.cos(theta), np.sin(psi) * np.cos(theta), -np.sin(theta)],
        atol=1e-14,
    )


def test_seed_231_is_the_global_to_local_matrix_of_intrinsic_yzx():
    angles = random_angles(200, (-np.pi / 2, np.pi / 2))
    expected = Rotation.from_euler("YZX", angles).as_matrix().transpose(0, 2, 1)
    np.testing.assert_allclose(kin.angles_to_matrix("231", angles), expected, atol=1e-14)
    psi, theta, phi = angles[0]
    np.testing.assert_allclose(
        kin.angles_to_matrix("231", angles[0])[0],
        [np.cos(psi) * np.cos(theta), np.sin(theta), -np.sin(psi) * np.cos(theta)],
        atol=1e-14,
    )


def test_isb_yxy_with_negative_elevation_matches_scipy():
    angles = random_angles(200, (0, np.pi))
    scipy_angles = angles * [1, -1, 1]
    expected = Rotation.from_euler("YXY", scipy_angles).as_matrix()
    np.testing.assert_allclose(kin.angles_to_matrix("yxy", angles), expected, atol=1e-14)


@pytest.mark.parametrize(
    "sequence, middle", [("321", (-1.5, 1.5)), ("231", (-1.5, 1.5)), ("yxy", (0.05, np.pi - 0.05))]
)
def test_round_trips_over_random_orientations(sequence, middle):
    angles = random_angles(500, middle)
    back = kin.matrix_to_angles(sequence, kin.angles_to_matrix(sequence, angles), hint=0.0)
    np.testing.assert_allclose(back, angles, atol=1e-9)
    # and through random matrices from scipy
    R = Rotation.random(300, random_state=3).as_matrix()
    np.testing.assert_allclose(
        kin.angles_to_matrix(sequence, kin.matrix_to_angles(sequence, R, hint=0.0)), R, atol=1e-12
    )


def test_yxy_stays_finite_and_continuous_through_the_hanging_arm():
    # the arm swings forward through elevation 0 in the sagittal plane: plane +90 deg before, -90 deg after
    s = np.linspace(-0.3, 0.3, 61)
    R = np.array([kin.angles_to_matrix("yxy", [np.pi / 2 if v >= 0 else -np.pi / 2, np.abs(v), 0.0]) for v in s])
    angles = kin.matrix_to_angles("yxy", R)
    assert np.isfinite(angles).all()
    np.testing.assert_allclose(kin.angles_to_matrix("yxy", angles), R, atol=1e-12)
    exactly_hanging = kin.matrix_to_angles("yxy", np.eye(3), hint=0.7)
    np.testing.assert_allclose(exactly_hanging, [0.7, 0.0, -0.7], atol=1e-12)


def test_the_core_is_continuous_at_elevation_zero():
    plane = np.linspace(-180, 180, 37)
    result = sf.analyze(
        make_task(n=len(plane), shoulder_plane_of_elevation_deg=plane, shoulder_elevation_deg=0, elbow_flexion_deg=0),
        sf.Subject.percentile("50M"),
        sf.Options(dynamics=False),
    )
    grips = result[["grip_position_x_m", "grip_position_y_m", "grip_position_z_m"]].to_numpy()
    np.testing.assert_allclose(
        grips, np.broadcast_to(grips[0], grips.shape), atol=1e-12
    )  # the hanging straight arm does not depend on the plane


def test_posture_from_segment_vectors_reproduces_the_core_posture():
    subject = sf.Subject.percentile("50F")
    n = 40
    task = make_task(
        n=n,
        shoulder_plane_of_elevation_deg=RNG.uniform(-60, 150, n),
        shoulder_elevation_deg=RNG.uniform(5, 150, n),
        shoulder_axial_rotation_deg=RNG.uniform(-80, 80, n),
        elbow_flexion_deg=RNG.uniform(5, 140, n),
        trunk_flexion_deg=RNG.uniform(-10, 40, n),
        trunk_lateral_bend_deg=RNG.uniform(-20, 20, n),
        trunk_axial_rotation_deg=RNG.uniform(-30, 30, n),
    )
    result = sf.analyze(task, subject, sf.Options(dynamics=False))
    p = {j: result[[f"{j}_position_{a}_m" for a in "xyz"]].to_numpy() for j in ("gh", "elbow", "wrist")}
    for k in range(n):
        thorax = kin.thorax_matrix(
            *np.radians(
                task.loc[k, ["trunk_flexion_deg", "trunk_lateral_bend_deg", "trunk_axial_rotation_deg"]].to_numpy(float)
            )
        )
        got = kin.humerothoracic_from_vectors(p["elbow"][k] - p["gh"][k], p["wrist"][k] - p["elbow"][k], thorax)
        expected = np.radians(
            task.loc[
                k,
                [
                    "shoulder_plane_of_elevation_deg",
                    "shoulder_elevation_deg",
                    "shoulder_axial_rotation_deg",
                    "elbow_flexion_deg",
                ],
            ].to_numpy(float)
        )
        np.testing.assert_allclose(got, expected, atol=1e-9)
