"""The validation against measured motion (`shoulder-fmu validate`, docs/validation.md).

The conversion of a measured trial to a task is checked by an independent computation: the subject model posed
with the trial's coordinates, its landmarks' ISB frames (Wu et al. 2005) built here, and the task's angles turned
back into directions by the conventions of docs/conventions.md (scipy's rotations, not the core's). A rerun of
one held-out trial finds its numbers in docs/validation.md, so the document cannot go stale."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from support import DATA, REPO

from shoulder_fmu import validation
from shoulder_fmu.authoring.geometry import read_mot
from shoulder_fmu.authoring.osim import Model

TRIAL = "FLX03"  # held out from the rhythm fit; the flexion targets


@pytest.fixture(scope="module")
def model():
    return Model(DATA / validation.SUBJECT_MODEL)


@pytest.fixture(scope="module")
def trial(model):
    return validation.load_trial(DATA, TRIAL, model)


def unit(v):
    return v / np.linalg.norm(v)


def isb_frames(model, poses):
    """Thorax, clavicle direction, scapula and humerus of Wu et al. (2005) from the posed landmarks, OpenSim
    ground axes (x forward, y up, z right)."""
    mk = lambda name: model.marker(poses, name)  # noqa: E731
    ij, c7, px, t8 = mk("ij"), mk("c7"), mk("px"), mk("t8")
    y = unit((ij + c7) / 2 - (px + t8) / 2)
    z = unit(np.cross(c7 - ij, (px + t8) / 2 - ij))
    z = z if z[2] > 0 else -z  # to the right
    thorax = np.column_stack([np.cross(y, z), y, z])
    clavicle_body, ac_local, _, _ = model.constraints["AC"]
    clavicle = unit(poses[clavicle_body].apply(ac_local) - mk("sc"))
    aa, ts, ai = mk("aa"), mk("ts"), mk("ai")
    sz = unit(aa - ts)
    sx = unit(np.cross(ts - ai, aa - ai))
    sx = sx if sx @ thorax[:, 0] > 0 else -sx  # forward
    scapula = np.column_stack([sx, np.cross(sz, sx), sz])
    gh = poses["humerus"].p
    elbow = poses["humerus"].apply(model.joints["elbow"].parent_offset.p)
    hy = unit(gh - elbow)
    hx = unit(np.cross(hy, mk("EpL") - mk("EpM")))  # forward in the anatomical position
    humerus = np.column_stack([hx, hy, np.cross(hx, hy)])
    return thorax, clavicle, scapula, humerus


def test_the_task_is_the_posture_of_the_posed_subject_model(model, trial):
    names, data = read_mot(DATA / validation.IK_FOLDER / f"{TRIAL}.mot")
    opensim_to_task = np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0]])  # task: x right, y forward, z up
    upright_thorax = opensim_to_task  # the upright ISB thorax: x forward, y up, z right
    rad = np.radians
    for k in range(0, len(data), 10):
        q = {n: (v if n.endswith(("_tx", "_ty", "_tz")) else rad(v)) for n, v in zip(names[1:], data[k, 1:])}
        thorax, clavicle, scapula, humerus = isb_frames(model, model.body_poses(q))
        row = trial.task.iloc[k]
        trunk = (
            Rotation.from_euler(
                "XYZ", [-rad(row.trunk_flexion_deg), rad(row.trunk_lateral_bend_deg), rad(row.trunk_axial_rotation_deg)]
            ).as_matrix()
            @ upright_thorax
        )
        np.testing.assert_allclose(trunk, opensim_to_task @ thorax, atol=1e-9)
        arm = Rotation.from_euler(
            "YXY",
            [
                rad(row.shoulder_plane_of_elevation_deg),
                -rad(row.shoulder_elevation_deg),
                rad(row.shoulder_axial_rotation_deg),
            ],
        ).as_matrix()
        np.testing.assert_allclose(arm, thorax.T @ humerus, atol=1e-9)
        # the arm's direction as docs/conventions.md writes it: (sin p sin e, -cos e, cos p sin e)
        p, e = rad(row.shoulder_plane_of_elevation_deg), rad(row.shoulder_elevation_deg)
        np.testing.assert_allclose(
            [np.sin(p) * np.sin(e), -np.cos(e), np.cos(p) * np.sin(e)], -thorax.T @ humerus[:, 1], atol=1e-9
        )
        protraction, elevation = rad(row.clavicle_protraction_deg), rad(row.clavicle_elevation_deg)
        np.testing.assert_allclose(
            [np.sin(protraction) * np.cos(elevation), np.sin(elevation), np.cos(protraction) * np.cos(elevation)],
            thorax.T @ clavicle,
            atol=1e-9,
        )
        blade = Rotation.from_euler(
            "YXZ", [rad(row.scapula_protraction_deg), -rad(row.scapula_lateral_rotation_deg), rad(row.scapula_tilt_deg)]
        ).as_matrix()
        np.testing.assert_allclose(blade, thorax.T @ scapula, atol=1e-9)
        # the elbow is held straight in these trials; the forearm's 0 is mid-position, the model's 0 the palm forward
        assert row.elbow_flexion_deg == pytest.approx(np.degrees(q["elbow_flexion"]), abs=1e-9)
        assert row.forearm_pronation_deg == pytest.approx(np.degrees(q["pro_sup"]) - 90.0, abs=1e-9)


def test_the_reference_is_the_source_muscles_weighted_by_their_forces(model, trial):
    import pandas as pd

    raw = pd.read_csv(DATA / validation.REFERENCE_FOLDER / f"{TRIAL}_activations.csv")
    np.testing.assert_array_equal(trial.reference["anterior_deltoid"], raw["DeltoideusClavicle_A"])
    np.testing.assert_array_equal(trial.reference["biceps_1"], raw["BIC_long"])
    a, p = 543.2, 326.2  # max isometric forces of Supraspinatus_A and _P in the subject model (N)
    np.testing.assert_allclose(
        trial.reference["supraspinatus"],
        (a * raw["Supraspinatus_A"] + p * raw["Supraspinatus_P"]) / (a + p),
        rtol=1e-12,
    )
    # every one of the reference's 33 muscles is compared, once
    sources = [m for muscles in validation.element_sources().values() for m in muscles]
    assert sorted(sources) == sorted(raw.columns.drop("time_s"))


def test_the_document_holds_the_numbers_of_a_rerun(model, trial):
    estimate = validation.estimate_subject(model)
    runs = {g: validation.run_trial(trial, estimate.subject, g) for g in validation.GIRDLES}
    doc = (REPO / "docs/validation.md").read_text()
    lines = [
        *validation.subject_rows(estimate)[2:],
        *validation.trial_section(TRIAL, runs),
        *validation.gh_rows(list(runs.values()))[2:],
        *validation.rhythm_rows([runs["rhythm"]])[2:],
    ]
    missing = [line for line in lines if line.strip() and line not in doc]
    assert missing == [], "docs/validation.md is stale: rerun `shoulder-fmu validate`"
    for run in runs.values():
        assert run.residual_N < 1e-6  # every frame in equilibrium
    # the measured girdle is the model's girdle: what differs is the low-pass of the recording
    assert max(runs["measured"].girdle_rms_deg.values()) < 0.5
    assert min(runs["rhythm"].girdle_rms_deg.values()) > 0.5


def test_the_command_names_the_missing_data(tmp_path, capsys):
    from shoulder_fmu.cli import EXIT_BAD_INPUT, main

    assert main(["validate", "--repo", str(tmp_path)]) == EXIT_BAD_INPUT
    error = capsys.readouterr().err
    assert str(tmp_path / "data" / validation.IK_FOLDER) in error and "expected" in error
