"""Vicon Plug-in Gait upper body: synthetic markers placed on known postures by Plug-in Gait's rules give the
postures back exactly (the elbow centre without a medial marker, the hand from FIN, a measured shoulder offset);
the real two-player tennis serve (data/motion/kineticstoolkit_tennis_2players) converts per subject and agrees
with an independent computation written here (ISB thorax, Reed's GH centre and the elbow centre solved with
scipy's least squares on its defining conditions); other names through the mapping's [markers] section."""

import warnings

import numpy as np
import pandas as pd
import pytest
from scipy.optimize import least_squares
from support import DATA, posed_frames, thorax_landmarks

import shoulder_fmu as sf
from shoulder_fmu.errors import InputWarning
from shoulder_fmu.formats import read_task_any
from shoulder_fmu.formats.c3d import read_c3d
from shoulder_fmu.formats.markers import Markers, markers_to_task, select_subject

TENNIS = DATA / "motion" / "kineticstoolkit_tennis_2players" / "kinematics_tennis_serve_2players.c3d"
NO_HAND = "[markers]\nhand = false\n"
POSTURE = [
    "trunk_flexion_deg",
    "trunk_lateral_bend_deg",
    "trunk_axial_rotation_deg",
    "shoulder_plane_of_elevation_deg",
    "shoulder_elevation_deg",
    "shoulder_axial_rotation_deg",
    "elbow_flexion_deg",
    "forearm_pronation_deg",
    "wrist_flexion_deg",
    "wrist_deviation_deg",
]


def pig_markers(rows, offset_mm=None, prefix="", elbow_width_mm=70.0, diameter_mm=14.0):
    """Plug-in Gait's markers on a right arm in known postures (model global axes = lab axes): CLAV on IJ, STRN on
    the xiphoid, C7, T10; SHO above GH (by the shoulder offset and the marker radius along the thorax, or where
    Reed et al. put the acromion); ELB lateral of the elbow centre by half the elbow width and the marker radius on
    the flexion axis; WRA and WRB the styloids; FIN on the hand's long axis; RBAK, UPA, FRM anywhere."""
    names = ["CLAV", "STRN", "C7", "T10", "RBAK", "RSHO", "RUPA", "RELB", "RFRM", "RWRA", "RWRB", "RFIN"]
    out = np.zeros((len(rows), len(names), 3))
    for i, r in enumerate(rows):
        f = posed_frames(r)
        T, H, F, Hd = (f[k] for k in ("thorax", "humerus", "forearm", "hand"))
        ij, c7, strn, t10, gh = thorax_landmarks(T).values()
        if offset_mm is not None:
            sho = gh + (offset_mm + diameter_mm / 2) / 1000 * T[:, 1]
        else:  # Reed et al. (1999), written out here: the acromion 0.42 x depth from GH at -67 deg, reversed
            forward = (ij - c7) / np.linalg.norm(ij - c7)
            up = T[:, 1] - np.dot(T[:, 1], forward) * forward
            up /= np.linalg.norm(up)
            a = np.radians(-67.0)
            sho = gh - 0.42 * np.linalg.norm(ij - c7) * (np.cos(a) * forward + np.sin(a) * up)
        elbow = gh - 0.30 * H[:, 1]
        wrist = elbow - 0.26 * F[:, 1]
        elb = elbow + (elbow_width_mm + diameter_mm) / 2000 * H[:, 2]  # the flexion axis is the humerus z axis
        fin = wrist - 0.08 * Hd[:, 1]
        points = [
            ij,
            strn,
            c7,
            t10,
            c7 + [0.05, -0.1, -0.1],
            sho,
            gh - 0.12 * H[:, 1] + 0.04 * H[:, 2],
            elb,
            elbow - 0.1 * F[:, 1] + 0.03 * F[:, 2],
            wrist + 0.025 * F[:, 2],
            wrist - 0.025 * F[:, 2],
            fin,
        ]
        out[i] = points
    return Markers([prefix + n for n in names], np.arange(len(rows)) / 100.0, out, 100.0, "pig")


def random_rows(n=10, seed=3):
    rng = np.random.default_rng(seed)
    half = [
        dict(
            trunk_flexion_deg=rng.uniform(-10, 40),
            trunk_lateral_bend_deg=rng.uniform(-15, 15),
            trunk_axial_rotation_deg=rng.uniform(-30, 30),
            shoulder_plane_of_elevation_deg=rng.uniform(-30, 120),
            shoulder_elevation_deg=rng.uniform(20, 140),
            shoulder_axial_rotation_deg=rng.uniform(-50, 50),
            elbow_flexion_deg=rng.uniform(0, 130),
            forearm_pronation_deg=rng.uniform(-60, 60),
            wrist_flexion_deg=rng.uniform(-40, 40),
            wrist_deviation_deg=rng.uniform(-20, 20),
        )
        for _ in range(n)
    ]
    # mirror-symmetric trunk pairs: the mean heading straight ahead, as the pipeline takes the lab's forward
    return half + [
        {
            **r,
            "trunk_lateral_bend_deg": -r["trunk_lateral_bend_deg"],
            "trunk_axial_rotation_deg": -r["trunk_axial_rotation_deg"],
        }
        for r in half
    ]


@pytest.mark.parametrize("offset_mm", [None, 52.0])
def test_plug_in_gait_markers_on_known_postures_give_them_back(offset_mm):
    rows = random_rows()
    measurements = {"shoulder_offset_mm": offset_mm} if offset_mm else {}
    read = markers_to_task(pig_markers(rows, offset_mm), measurements=measurements)
    expected = pd.DataFrame(rows)
    # exact: the elbow centre solves the conditions the markers were placed by, even with the elbow straight
    pd.testing.assert_frame_equal(read.task[POSTURE], expected[POSTURE], atol=1e-6, check_exact=False)
    assert any("elbow centre 42 mm medial" in n for n in read.notes)
    assert any(("59 mm below the shoulder marker" if offset_mm else "Reed et al. 1999") in n for n in read.notes)


def test_strn_is_the_xiphoid_and_clav_the_sternal_notch():
    """Issue 13: with prefixes stripped, STRN was taken for IJ ahead of CLAV (elevation peaks of 163 deg); the
    postures above come back exactly only with CLAV as IJ and STRN as PX."""
    markers = pig_markers(random_rows(1))
    assert [markers.find_name(role) for role in ("IJ", "PX", "C7", "T8")] == ["CLAV", "STRN", "C7", "T10"]
    assert [markers.find_name(role, "right") for role in ("AC", "EL", "EM", "RS", "US", "FIN")] == [
        "RSHO",
        "RELB",
        None,
        "RWRA",
        "RWRB",
        "RFIN",
    ]


def test_subject_prefixes():
    markers = pig_markers(random_rows(2), prefix="Derrick:")
    both = Markers(
        markers.names + [n.replace("Derrick", "Viktor") for n in markers.names],
        markers.time,
        np.concatenate([markers.positions, markers.positions + 1.0], axis=1),
        100.0,
        "two.c3d",
    )
    with pytest.raises(
        sf.InputError,
        match=r"two.c3d, field subject prefix: the labels name 2 subjects \(Derrick, "
        r"Viktor\): choose one with --subject-prefix",
    ):
        select_subject(both)
    with pytest.raises(sf.InputError, match="no marker labels start with 'Bob': the subjects are Derrick, Viktor"):
        select_subject(both, "Bob")
    viktor, notes = select_subject(both, "viktor:")
    assert viktor.names[0] == "CLAV" and np.allclose(viktor.positions, markers.positions + 1.0)
    assert notes == ["markers of subject 'Viktor' (also in the file: Derrick)"]
    only, notes = select_subject(markers)  # the only subject, without being named
    assert only.names[5] == "RSHO" and notes == ["markers of subject 'Derrick'"]


def test_other_names_through_the_mapping(tmp_path):
    markers = pig_markers(random_rows(2))
    renamed = {"CLAV": "Jugulum", "RSHO": "RightAcromion", "RELB": "R_Epi", "RWRA": "RRadius"}
    odd = Markers([renamed.get(n, n) for n in markers.names], markers.time, markers.positions, 100.0, "odd.trc")
    mapping = tmp_path / "names.toml"
    mapping.write_text(
        '[markers]\nIJ = "Jugulum"\nAC = { right = "RightAcromion" }\nEL = ["Lat_epi", "Epi"]\n'
        'RS = "Radius"\nelbow_width_mm = 70\n'
    )
    from shoulder_fmu.adapters.jack import load_mapping

    names = load_mapping(mapping)
    got = markers_to_task(odd, marker_names=names.markers, measurements=names.measurements).task
    pd.testing.assert_frame_equal(got[POSTURE], markers_to_task(markers).task[POSTURE], atol=1e-9)
    with pytest.raises(sf.InputError, match="field AC .Reed|missing marker"):
        markers_to_task(odd)
    for text, message in [
        ('[markers]\nXX = "a"\n', "field markers.XX: unknown marker role or measurement"),
        ("[markers]\nelbow_width_mm = -3\n", "field markers.elbow_width_mm: expected a length in mm"),
        ("[markers]\nAC = { middle = 'x' }\n", r"field markers.AC: \['middle'\]: expected right and left"),
        ("[markers]\nhand = true\n", "field markers.hand: expected false"),
    ]:
        mapping.write_text(text)
        with pytest.raises(sf.InputError, match=message):
            load_mapping(mapping)


# ---- the real recording -----------------------------------------------------------------------------------


def independent_angles(markers: Markers, who: str, side: str, frames: np.ndarray) -> dict:
    """Humerothoracic elevation and elbow flexion (deg) written here from the raw markers in the lab (no mirroring):
    the ISB thorax (CLAV, STRN, C7, T10), Reed et al.'s GH centre, the elbow centre J solving |J - ELB| = d with
    J - ELB perpendicular to GH - J and to W - J by least squares (scipy), the wrist centre mid(WRA, WRB)."""
    s = side[0].upper()
    p = lambda n: markers.positions[frames, markers.names.index(f"{who}:{n}")]
    ij, c7, px, t8 = p("CLAV"), p("C7"), p("STRN"), p("T10")
    up = (ij + c7) / 2 - (px + t8) / 2
    up /= np.linalg.norm(up, axis=1, keepdims=True)
    forward = (ij - c7) / np.linalg.norm(ij - c7, axis=1, keepdims=True)
    depth = np.mean(
        np.linalg.norm(
            markers.positions[:, markers.names.index(f"{who}:CLAV")]
            - markers.positions[:, markers.names.index(f"{who}:C7")],
            axis=1,
        )
    )
    in_plane_up = up - np.sum(up * forward, axis=1, keepdims=True) * forward
    in_plane_up /= np.linalg.norm(in_plane_up, axis=1, keepdims=True)
    a = np.radians(-67.0)
    gh = p(f"{s}SHO") + 0.42 * depth * (np.cos(a) * forward + np.sin(a) * in_plane_up)
    elb, wrist, d = p(f"{s}ELB"), (p(f"{s}WRA") + p(f"{s}WRB")) / 2, 0.042
    elevation, flexion = [], []
    for k in range(len(frames)):

        def conditions(j, k=k):
            e = elb[k] - j
            return [np.linalg.norm(e) - d, np.dot(e, gh[k] - j) / 0.3, np.dot(e, wrist[k] - j) / 0.3]

        normal = np.cross(gh[k] - elb[k], wrist[k] - elb[k])
        start = elb[k] + d * normal / np.linalg.norm(normal)
        solutions = [least_squares(conditions, x0, xtol=1e-14, ftol=1e-14).x for x0 in (start, 2 * elb[k] - start)]
        # the two roots mirror each other through the plane of ELB, GH and W; the elbow flexes the forearm forward
        # of the upper arm: a = (ELB - J) / d lateral, (GH - J) x (W - J) medial for a right arm (lateral, left)
        sign = 1 if side == "right" else -1
        j = min(solutions, key=lambda x: sign * np.dot(elb[k] - x, np.cross(gh[k] - x, wrist[k] - x)))
        humerus = (gh[k] - j) / np.linalg.norm(gh[k] - j)  # elbow -> shoulder
        fore = (wrist[k] - j) / np.linalg.norm(wrist[k] - j)
        elevation.append(np.degrees(np.arccos(np.clip(np.dot(humerus, up[k]), -1, 1))))
        flexion.append(np.degrees(np.arccos(np.clip(np.dot(-humerus, fore), -1, 1))))
    return {"shoulder_elevation_deg": np.array(elevation), "elbow_flexion_deg": np.array(flexion)}


def marker_error_frames(markers: Markers, who: str, side: str) -> np.ndarray:
    """Frames (and their two neighbours each way) where a distance of markers on one rigid segment is more than
    20 % off its median: marker errors of the real file, which the conversion fills."""
    s = side[0].upper()
    p = lambda n: markers.positions[:, markers.names.index(f"{who}:{n}")]
    bad = np.zeros(len(markers.time), bool)
    for a, b in (("SHO", "ELB"), ("ELB", "WRA"), ("ELB", "WRB"), ("WRA", "WRB"), ("WRA", "FIN")):
        length = np.linalg.norm(p(s + a) - p(s + b), axis=1)
        bad |= np.abs(length / np.median(length) - 1) > 0.2
    return np.flatnonzero(np.convolve(bad, np.ones(5), mode="same") > 0)


@pytest.fixture(scope="module")
def tennis_markers():
    return read_c3d(TENNIS)


@pytest.fixture(scope="module")
def no_hand(tmp_path_factory):
    path = tmp_path_factory.mktemp("mapping") / "no_hand.toml"
    path.write_text(NO_HAND)
    return path


@pytest.mark.parametrize("who, side", [("Derrick", "left"), ("Viktor", "right"), ("Viktor", "left")])
def test_the_tennis_serve_agrees_with_an_independent_computation(tennis_markers, who, side):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InputWarning)  # the serve's trunk leaves the trusted range
        read = read_task_any(TENNIS, subject_prefix=who, side=side)
    task = read.task
    assert len(task) == 599 and (task.side == side).all()
    filled = [n for n in read.notes if "filled by linear interpolation" in n]
    assert 1 <= len(filled) <= 4  # a few frames of marker errors in the real file, each named
    # every fifth frame away from the marker errors
    frames = np.setdiff1d(np.arange(0, 599, 5), marker_error_frames(tennis_markers, who, side))
    assert len(frames) > 100
    for column, expected in independent_angles(tennis_markers, who, side, frames).items():
        np.testing.assert_allclose(
            task[column].to_numpy()[frames], expected, atol=1e-6, err_msg=f"{who} {side} {column}"
        )
    # a serve: the arm goes overhead, but not to the 163 deg that STRN taken for IJ gave
    assert 100 < task.shoulder_elevation_deg.max() < 140
    assert task.elbow_flexion_deg.max() > 100 and task.elbow_flexion_deg.min() < 25


def test_the_serving_arm_needs_its_hand_left_out(no_hand):
    """Derrick's right hand markers are wrong around the ball impact (wrist flexion -120 deg there): a clear error
    that says how to go on, and with hand = false the arm converts."""
    with pytest.raises(
        sf.InputError,
        match=r"field wrist_flexion_deg: the hand markers give a wrist flexion of "
        r"-1\d\d.\d deg at 2.9 s \(frame 145; .*hand = false in the \[markers\]",
    ):
        read_task_any(TENNIS, subject_prefix="Derrick", side="right")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InputWarning)
        read = read_task_any(TENNIS, subject_prefix="Derrick", side="right", mapping=no_hand)
    assert (read.task.wrist_flexion_deg == 0).all() and any("hand = false" in n for n in read.notes)
    assert 100 < read.task.shoulder_elevation_deg.max() < 125


def test_the_serve_runs_through_the_model_with_a_trunk_warning(no_hand):
    """The serve's thorax leans and turns far (it was refused at a lateral bend of -60.5 deg): computed, every
    frame in equilibrium, and the doubtful frames named in a warning."""
    with pytest.warns(InputWarning, match=r"frames beyond flexion -30 to 90 deg or bend \+-45 deg"):
        read = read_task_any(TENNIS, subject_prefix="Viktor", side="right")
        result = sf.analyze(read.task, sf.Subject.percentile("50M"), sf.Options(dynamics=False))
    assert len(result) == 599 and (result.frame_status <= 1).all()
    assert (result.equilibrium_residual_N < 1e-6).all()
