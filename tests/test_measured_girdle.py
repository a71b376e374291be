"""Measured girdle angles in the task (the five optional columns, all or none) replace the shoulder rhythm frame
by frame: the same posture gives the same results, another girdle is taken as given, its motion moves the arm,
and bad columns are errors naming them."""

import numpy as np
import pytest
from support import make_task

import shoulder_fmu as sf
from shoulder_fmu.task import GIRDLE_COLUMNS

SUBJECT = sf.Subject.percentile("50M")


def raise_task(n=101, dt=0.02):
    s = np.linspace(0.0, 1.0, n)
    return make_task(
        n,
        dt=dt,
        shoulder_plane_of_elevation_deg=20 + 50 * s,
        shoulder_elevation_deg=10 + 100 * s,
        shoulder_axial_rotation_deg=-20,
        elbow_flexion_deg=40,
        hand_force_z_N=-30,
    )


def with_girdle(task, girdle):
    task = task.copy()
    for column in GIRDLE_COLUMNS:
        task[column] = girdle[column].to_numpy()
    return task


def test_the_rhythms_own_girdle_given_as_measured_gives_the_same_results():
    """Static: the girdle the rhythm produced (after its ribcage correction), fed back as measured, is the same
    posture: every output agrees to the solver's tolerance."""
    task = raise_task()
    rhythm = sf.analyze(task, SUBJECT, sf.Options(dynamics=False))
    measured = sf.analyze(with_girdle(task, rhythm), SUBJECT, sf.Options(dynamics=False))
    columns = [c for c in rhythm.columns if c != "time_s"]
    forces = [c for c in columns if c.endswith("_N")]
    np.testing.assert_allclose(measured[forces], rhythm[forces], atol=1e-5)
    np.testing.assert_allclose(measured[list(GIRDLE_COLUMNS)], rhythm[list(GIRDLE_COLUMNS)], atol=1e-9)


def test_a_measured_girdle_is_taken_as_given_and_moves_the_joint_centres():
    task = raise_task(n=21)
    rhythm = sf.analyze(task, SUBJECT, sf.Options(dynamics=False))
    girdle = rhythm[list(GIRDLE_COLUMNS)].copy()
    girdle["scapula_lateral_rotation_deg"] += 10.0
    girdle["clavicle_elevation_deg"] -= 5.0
    measured = sf.analyze(with_girdle(task, girdle), SUBJECT, sf.Options(dynamics=False))
    np.testing.assert_allclose(measured[list(GIRDLE_COLUMNS)], girdle, atol=1e-9)  # no ribcage correction
    sc = rhythm[[f"sc_position_{a}_m" for a in "xyz"]].to_numpy()
    np.testing.assert_allclose(measured[[f"sc_position_{a}_m" for a in "xyz"]], sc, atol=1e-12)  # on the thorax
    # a lower clavicle lowers the AC joint and (the scapula hanging from it) the GH centre
    assert (measured["ac_position_z_m"] < rhythm["ac_position_z_m"] - 1e-3).all()
    moved = np.linalg.norm(
        measured[[f"gh_position_{a}_m" for a in "xyz"]].to_numpy()
        - rhythm[[f"gh_position_{a}_m" for a in "xyz"]].to_numpy(),
        axis=1,
    )
    assert (moved > 3e-3).all()  # millimetres: the clavicle lowered by 5 deg lowers AC by ~1 cm
    assert (measured["equilibrium_residual_N"] < 1e-6).all()


def test_the_girdles_motion_accelerates_the_arm():
    """A scapula that swings (upward rotation, 2 Hz) under a humerus held still in the thorax: the arm moves
    with the GH centre without turning, so the dynamic part of the shoulder force is minus the arm's mass times
    the GH centre's acceleration, computed here from the GH positions the model reports."""
    n, dt = 401, 0.005
    t = np.arange(n) * dt
    task = make_task(n, dt=dt, shoulder_plane_of_elevation_deg=60, shoulder_elevation_deg=45, elbow_flexion_deg=0)
    static = sf.analyze(task.iloc[:1], SUBJECT, sf.Options(dynamics=False))
    girdle = static[list(GIRDLE_COLUMNS)].iloc[np.zeros(n, dtype=int)].reset_index(drop=True)
    girdle["scapula_lateral_rotation_deg"] += 8.0 * np.sin(2 * np.pi * 2.0 * t)
    # no low-pass: the girdle's derivatives are the recording's central differences
    result = sf.analyze(with_girdle(task, girdle), SUBJECT, sf.Options(filter_cutoff_hz=None))
    gh = result[[f"gh_position_{a}_m" for a in "xyz"]].to_numpy()
    acceleration = (gh[2:] - 2 * gh[1:-1] + gh[:-2]) / dt**2
    arm_mass = sf.ShoulderModel(SUBJECT).segments()["mass_kg"].sum()
    dynamic = (
        result[[f"shoulder_force_{a}_N" for a in "xyz"]].to_numpy()
        - result[[f"shoulder_static_force_{a}_N" for a in "xyz"]].to_numpy()
    )[1:-1]
    inner = slice(5, -5)  # away from the recording's ends, where the differences are one-sided
    np.testing.assert_allclose(dynamic[inner], -arm_mass * acceleration[inner], atol=0.02 * np.abs(dynamic).max())
    assert np.abs(dynamic).max() > 1.0  # the test is not trivially satisfied


@pytest.mark.parametrize("problem", ["four", "range", "nan"])
def test_bad_girdle_columns_are_errors_naming_them(problem):
    task = raise_task(n=5)
    for column in GIRDLE_COLUMNS:
        task[column] = 5.0
    if problem == "four":
        task = task.drop(columns="scapula_tilt_deg")
    elif problem == "range":
        task.loc[3, "scapula_protraction_deg"] = 200.0
    else:
        task.loc[2, "clavicle_elevation_deg"] = np.nan
    with pytest.raises(sf.InputError) as info:
        sf.analyze(task, SUBJECT)
    message = str(info.value)
    expected = {"four": "scapula_tilt_deg", "range": "scapula_protraction_deg", "nan": "clavicle_elevation_deg"}
    assert expected[problem] in message


def test_the_fmu_refuses_a_task_with_a_measured_girdle(tmp_path):
    """The FMU runs the shoulder rhythm (it has no girdle inputs): a task with measured girdle angles is an error
    naming them, not a silently different result."""
    from shoulder_fmu.fmu import simulate_task

    task = raise_task(n=5)
    for column in GIRDLE_COLUMNS:
        task[column] = 5.0
    with pytest.raises(sf.InputError, match="measured girdle"):
        simulate_task(tmp_path / "absent.fmu", task, SUBJECT)
