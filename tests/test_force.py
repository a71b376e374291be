"""Muscle force prediction (seed 2.4): equilibrium, agreement of the native interior-point solution with the
reference backends on the same assembled problem, the stability cone, load and stability-multiplier trends,
capacity, and left/right symmetry."""

import dataclasses

import numpy as np
import pytest
from support import make_task

import shoulder_fmu as sf
from shoulder_fmu import _native as nat

SUBJECT = sf.Subject.percentile("50M")
MUSCLE_COLUMNS = [f"muscle_{name}_N" for name in nat.MUSCLES]


def postures():
    """A varied set: forward, diagonal and sideways reaches, overhead, hanging, with and without hand loads."""
    rows = [
        dict(shoulder_plane_of_elevation_deg=90, shoulder_elevation_deg=60, elbow_flexion_deg=20, hand_force_z_N=-20),
        dict(shoulder_plane_of_elevation_deg=45, shoulder_elevation_deg=80, elbow_flexion_deg=10, hand_force_z_N=-40),
        dict(shoulder_plane_of_elevation_deg=0, shoulder_elevation_deg=90, elbow_flexion_deg=0, hand_force_z_N=-10),
        dict(shoulder_plane_of_elevation_deg=20, shoulder_elevation_deg=30, elbow_flexion_deg=90, hand_force_y_N=25),
        dict(shoulder_plane_of_elevation_deg=100, shoulder_elevation_deg=130, elbow_flexion_deg=30, hand_force_z_N=-5),
        dict(
            shoulder_plane_of_elevation_deg=70,
            shoulder_elevation_deg=10,
            elbow_flexion_deg=80,
            shoulder_axial_rotation_deg=30,
            hand_force_z_N=-60,
            hand_moment_y_Nm=1.0,
        ),
    ]
    task = make_task(n=len(rows), dt=1.0)
    for i, row in enumerate(rows):
        for column, value in row.items():
            task.loc[i, column] = value
    return task


@pytest.fixture(scope="module")
def native():
    return sf.analyze(postures(), SUBJECT, sf.Options(dynamics=False))


def test_every_frame_is_in_equilibrium(native):
    assert (native.solver_status == 0).all()
    assert (native.equilibrium_residual_N < 1e-6).all()


def test_arm_equilibrium_recomputed_from_the_geometry(native):
    """Independent of the assembled matrix: the forces on the arm (humerus, forearm, hand) from the muscles (their
    tension times the pull of their paths on the arm, geometry output muscle_wrench), the GH contact and the
    external load balance about GH."""
    model = sf.ShoulderModel(SUBJECT, sf.Options(dynamics=False))
    from shoulder_fmu.analysis import core_inputs
    from shoulder_fmu.task import validate_task

    task = validate_task(postures())
    _, _, geometry = model.run_geometry(core_inputs(task, model.options))
    for k in range(len(task)):
        g, row = geometry[k], native.iloc[k]
        force = row[[f"shoulder_force_{a}_N" for a in "xyz"]].to_numpy(float) - row[
            [f"gh_force_{a}_N" for a in "xyz"]
        ].to_numpy(float)
        moment = row[[f"shoulder_moment_{a}_Nm" for a in "xyz"]].to_numpy(float).copy()
        tension = row[[f"muscle_{name}_N" for name in nat.MUSCLES]].to_numpy(float)
        on_arm = g["muscle_wrench"][:, 0]  # force and moment about GH of a unit tension, on the arm
        force += tension @ on_arm[:, :3]
        moment += tension @ on_arm[:, 3:]
        # a muscle that does not cross GH pulls on the arm with no net force
        crossing = np.any(g["moment_arm"][:, nat.ARTICULATIONS.index("gh")] != 0, axis=1)
        assert np.all(on_arm[~crossing] == 0)
        np.testing.assert_allclose(force, 0, atol=1e-6)
        np.testing.assert_allclose(moment, 0, atol=1e-6)


@pytest.mark.parametrize("backend", ["cvxpy", "osqp"])
def test_native_matches_the_reference_backends_on_the_same_problems(native, backend):
    reference = sf.analyze(postures(), SUBJECT, sf.Options(dynamics=False, solver=backend))
    assert (reference.solver_status == 0).all()
    np.testing.assert_allclose(native.objective, reference.objective, rtol=1e-6)
    forces_n, forces_r = native[MUSCLE_COLUMNS].to_numpy(), reference[MUSCLE_COLUMNS].to_numpy()
    # the same muscles are active: every force agrees to within 0.5 N (or 0.1 % of the largest)
    tolerance = np.maximum(0.5, 1e-3 * forces_n.max(axis=1, keepdims=True))
    assert (np.abs(forces_n - forces_r) <= tolerance).all()
    assert ((forces_n > 1.0) == (forces_r > 1.0))[np.abs(forces_n - 1.0) > tolerance].all()


def test_osqp_converges_through_a_forward_reach():
    """The frames of a reach that once ended OSQP's ADMM at its iteration limit (the costs span five orders of
    magnitude): every frame converges and agrees with native."""
    s = np.linspace(0.0, 1.0, 8)
    task = make_task(
        n=len(s),
        dt=0.1,
        shoulder_plane_of_elevation_deg=90.0,
        shoulder_elevation_deg=5 + 85 * s,
        elbow_flexion_deg=90 - 80 * s,
        hand_force_z_N=-20.0,
    )
    native = sf.analyze(task, SUBJECT, sf.Options(dynamics=False))
    reference = sf.analyze(task, SUBJECT, sf.Options(dynamics=False, solver="osqp"))
    assert (reference.solver_status == 0).all()
    np.testing.assert_allclose(reference.objective, native.objective, rtol=1e-6)


def test_an_inaccurate_reference_solution_is_a_warning_status_not_a_crash(monkeypatch):
    from shoulder_fmu import solvers

    solve = solvers.solve
    monkeypatch.setattr(
        solvers, "solve", lambda problem, backend: dataclasses.replace(solve(problem, backend), status="inaccurate")
    )
    result = sf.analyze(postures().iloc[:2], SUBJECT, sf.Options(dynamics=False, solver="cvxpy"))
    assert (result.solver_status == 1).all()
    assert (result.equilibrium_residual_N < 1e-6).all()


def reach(plane_deg, loads=(0, 20, 40)):
    """A reach held at 90 deg elevation with a straight arm, in the given plane, holding downward loads."""
    return make_task(
        n=len(loads),
        dt=1.0,
        shoulder_plane_of_elevation_deg=plane_deg,
        shoulder_elevation_deg=80,
        elbow_flexion_deg=10,
        hand_force_z_N=-np.asarray(loads, float),
    )


@pytest.mark.parametrize("plane", [90, 45], ids=["forward", "diagonal"])
def test_gh_force_is_inside_the_cone_and_a_lower_multiplier_never_lowers_muscle_stress(plane):
    objective = []
    for theta in (1.0, 0.8, 0.6, 0.4):
        result = sf.analyze(reach(plane), SUBJECT, sf.Options(dynamics=False, stability_multiplier=theta))
        assert (result.gh_stability_margin >= -1e-9).all()
        assert (result.gh_compression_N > 0).all()
        objective.append(result.objective.to_numpy())
    objective = np.array(objective)
    assert (np.diff(objective, axis=0) >= -1e-6 * objective[:-1]).all()


def test_abduction_agonists_grow_with_the_hand_load():
    loads = np.arange(0, 61, 10)
    task = make_task(
        n=len(loads), dt=1.0, shoulder_plane_of_elevation_deg=0, shoulder_elevation_deg=70, hand_force_z_N=-loads
    )
    result = sf.analyze(task, SUBJECT, sf.Options(dynamics=False))
    for muscle in ("middle_deltoid", "supraspinatus"):
        force = result[f"muscle_{muscle}_N"].to_numpy()
        assert force[-1] > force[0] + 10, muscle
        assert (np.diff(force) >= -1e-6).all(), muscle


def test_a_load_beyond_capacity_is_flagged_with_finite_numbers():
    task = make_task(
        n=2, dt=1.0, shoulder_plane_of_elevation_deg=90, shoulder_elevation_deg=90, hand_force_z_N=[-20, -900]
    )
    result = sf.analyze(task, SUBJECT, sf.Options(dynamics=False))
    assert result.capacity_exceeded.tolist() == [0, 1]
    assert np.isfinite(result.drop(columns="time_s").to_numpy()).all()
    activations = result[[f"activation_{m}" for m in nat.MUSCLES]].to_numpy()
    assert activations[0].max() <= 1 + 1e-9 < activations[1].max()
    assert result.equilibrium_residual_N[1] < 1e-6


def test_the_left_arm_of_a_mirrored_task_gives_the_mirrored_answer():
    right = postures()
    left = right.copy()
    left["hand_force_x_N"] = -right["hand_force_x_N"]
    for axis in "yz":
        left[f"hand_moment_{axis}_Nm"] = -right[f"hand_moment_{axis}_Nm"]
    r = sf.analyze(right, SUBJECT, sf.Options(dynamics=False, side="right"))
    lt = sf.analyze(left, SUBJECT, sf.Options(dynamics=False, side="left"))
    np.testing.assert_allclose(lt[MUSCLE_COLUMNS], r[MUSCLE_COLUMNS], atol=1e-6)
    for joint in ("sc", "ac", "gh"):
        np.testing.assert_allclose(lt[f"{joint}_force_x_N"], -r[f"{joint}_force_x_N"], atol=1e-6)
        np.testing.assert_allclose(lt[f"{joint}_force_z_N"], r[f"{joint}_force_z_N"], atol=1e-6)


def test_stability_coefficients_rebuild_the_gh_force_from_the_cone_edges(native):
    """The reported c_i are non-negative and sum the cone edges S_i = -n + theta r_i d_i to the GH force."""
    from shoulder_fmu.analysis import core_inputs
    from shoulder_fmu.task import validate_task

    ratios = np.array([0.51, 0.33, 0.29, 0.40, 0.56, 0.43, 0.30, 0.35])  # Lippitt & Matsen 1993, seed fig. 2
    model = sf.ShoulderModel(SUBJECT, sf.Options(dynamics=False))
    _, _, geometry = model.run_geometry(core_inputs(validate_task(postures()), model.options))
    for k in range(len(native)):
        G = geometry[k]["glenoid_R"]
        normal, superior, anterior = G[:, 0], G[:, 1], G[:, 2]
        a = np.radians(45.0 * np.arange(8))
        edges = -normal + ratios[:, None] * (np.cos(a)[:, None] * superior + np.sin(a)[:, None] * anterior)
        c = native.loc[k, [f"stability_coefficient_{i}_N" for i in range(1, 9)]].to_numpy(float)
        assert (c >= -1e-9).all()
        np.testing.assert_allclose(
            c @ edges, native.loc[k, [f"gh_force_{a}_N" for a in "xyz"]].to_numpy(float), atol=1e-6
        )
