"""The ligaments option (docs/force.md): the coracohumeral, conoid and trapezoid ligaments as tension elements of
zero cost. The equilibrium holds, ligament tensions are never negative, the native solution is the optimum of the
problem with ligaments (the reference backend on the same assembled problem agrees), freeing them can only lower
the optimum, and the arm's balance recomputed from the geometry includes the coracohumeral ligament's pull."""

import numpy as np
import pytest
from support import make_task

import shoulder_fmu as sf
from shoulder_fmu import _native as nat
from shoulder_fmu.analysis import core_inputs
from shoulder_fmu.task import validate_task

SUBJECT = sf.Subject.percentile("50M")
LIGAMENTS = [c for c in sf.analysis.OUTPUT_COLUMNS if c.startswith("ligament_")]
MUSCLE_COLUMNS = [f"muscle_{name}_N" for name in nat.MUSCLES]


def postures():
    """Hanging arm with a load (the girdle suspended: conoid and trapezoid), reaches, overhead, behind the back."""
    rows = [
        dict(shoulder_plane_of_elevation_deg=0, shoulder_elevation_deg=5, hand_force_z_N=-150),
        dict(shoulder_plane_of_elevation_deg=90, shoulder_elevation_deg=60, elbow_flexion_deg=20, hand_force_z_N=-40),
        dict(shoulder_plane_of_elevation_deg=0, shoulder_elevation_deg=90, hand_force_z_N=-20),
        dict(shoulder_plane_of_elevation_deg=30, shoulder_elevation_deg=140, elbow_flexion_deg=30, hand_force_z_N=-10),
        dict(shoulder_plane_of_elevation_deg=-60, shoulder_elevation_deg=40, elbow_flexion_deg=90, hand_force_y_N=-30),
        dict(
            shoulder_plane_of_elevation_deg=60,
            shoulder_elevation_deg=20,
            shoulder_axial_rotation_deg=-40,
            elbow_flexion_deg=90,
            hand_force_x_N=30,
        ),
    ]
    task = make_task(n=len(rows), dt=1.0)
    for i, row in enumerate(rows):
        for column, value in row.items():
            task.loc[i, column] = value
    return task


OPTIONS = sf.Options(dynamics=False, ligaments=True)


@pytest.fixture(scope="module")
def with_ligaments():
    return sf.analyze(postures(), SUBJECT, OPTIONS)


def test_equilibrium_holds_and_ligament_tensions_are_not_negative(with_ligaments):
    assert (with_ligaments.solver_status == 0).all()
    assert (with_ligaments.equilibrium_residual_N < 1e-6).all()
    assert (with_ligaments[LIGAMENTS].to_numpy() >= -1e-9).all()
    # free of cost, they carry load: the loaded hanging arm hangs the scapula from the clavicle on them
    assert with_ligaments.loc[0, ["ligament_conoid_N", "ligament_trapezoid_N"]].sum() > 1.0


def test_the_native_solution_is_the_optimum_of_the_problem_with_ligaments(with_ligaments):
    """The reference backend (Clarabel through cvxpy) on the same assembled problem, ligaments free, reaches the
    same optimum; the muscle forces, the strictly convex part, agree."""
    reference = sf.analyze(postures(), SUBJECT, sf.Options(dynamics=False, ligaments=True, solver="cvxpy"))
    assert (reference.solver_status == 0).all()
    np.testing.assert_allclose(with_ligaments.objective, reference.objective, rtol=1e-6)
    forces, expected = with_ligaments[MUSCLE_COLUMNS].to_numpy(), reference[MUSCLE_COLUMNS].to_numpy()
    assert (np.abs(forces - expected) <= np.maximum(0.5, 1e-3 * expected.max(axis=1, keepdims=True))).all()


def test_freeing_the_ligaments_never_raises_the_optimum(with_ligaments):
    without = sf.analyze(postures(), SUBJECT, sf.Options(dynamics=False))
    assert (without[LIGAMENTS].to_numpy() == 0).all()
    assert (with_ligaments.objective <= without.objective * (1 + 1e-7)).all()
    # and where they carry load the muscles are spared
    carrying = with_ligaments[LIGAMENTS].sum(axis=1).to_numpy() > 1.0
    assert carrying.any()
    assert (with_ligaments.objective[carrying] < without.objective[carrying]).all()


def test_arm_balance_recomputed_from_the_geometry_includes_the_coracohumeral_ligament(with_ligaments):
    """Independent of the assembled matrix: on the arm, the muscles' pulls (muscle_wrench), the coracohumeral
    ligament's tension along its unit pull at its humeral end, the GH contact and the external load balance."""
    model = sf.ShoulderModel(SUBJECT, OPTIONS)
    task = validate_task(postures())
    _, _, geometry = model.run_geometry(core_inputs(task, OPTIONS))
    coracohumeral = nat.LIGAMENTS.index("coracohumeral")
    used = 0
    for k in range(len(task)):
        g, row = geometry[k], with_ligaments.iloc[k]
        force = row[[f"shoulder_force_{a}_N" for a in "xyz"]].to_numpy(float) - row[
            [f"gh_force_{a}_N" for a in "xyz"]
        ].to_numpy(float)
        moment = row[[f"shoulder_moment_{a}_Nm" for a in "xyz"]].to_numpy(float).copy()
        tension = row[MUSCLE_COLUMNS].to_numpy(float)
        force += tension @ g["muscle_wrench"][:, 0, :3]
        moment += tension @ g["muscle_wrench"][:, 0, 3:]
        pull = row["ligament_coracohumeral_N"] * g["ligament_dir"][coracohumeral, 1]
        force += pull
        moment += np.cross(g["ligament_point"][coracohumeral, 1] - g["gh"], pull)
        used += row["ligament_coracohumeral_N"] > 1.0
        np.testing.assert_allclose(force, 0, atol=1e-6)
        np.testing.assert_allclose(moment, 0, atol=1e-6)
    assert used  # the check saw the ligament carry load
