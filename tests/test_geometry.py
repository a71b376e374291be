"""The geometry module through the native core: moment arms against finite differences of the path lengths,
scaling of the attachments with the subject, the rhythm on held-out measured trials, the ribcage constraint,
continuity at the onset of wrapping, mirroring, and the Python API."""

import csv

import numpy as np
import pandas as pd
import pytest
from support import DATA, REPO, make_task

from shoulder_fmu import _native as nat
from shoulder_fmu import geometry
from shoulder_fmu.authoring import geometry as authoring
from shoulder_fmu.authoring.osim import Model
from shoulder_fmu.errors import InputError
from shoulder_fmu.model import Options, ShoulderModel
from shoulder_fmu.subject import Subject

Q = {row["name"]: i for i, row in enumerate(nat.INPUTS[: nat.NQ])}
PARAMETERS = REPO / "shoulder_fmu" / "data" / "geometry_parameters.csv"


def inputs(postures, rates=None):
    """(n, NINPUT_DOUBLES) from posture dicts (rad) and optional rate dicts (rad/s)."""
    x = np.zeros((len(postures), nat.NINPUT_DOUBLES))
    for i, p in enumerate(postures):
        for name, value in p.items():
            x[i, Q[name]] = value
        for name, value in (rates[i] if rates else {}).items():
            x[i, nat.NIN + Q[name]] = value
    return x


def run(model, postures, rates=None):
    out, status, g = model.run_geometry(inputs(postures, rates))
    assert np.all(status <= nat.WARNING)
    return out, g


def sweep():
    trunk = dict(trunk_flexion=np.radians(20), trunk_lateral_bend=np.radians(-10), trunk_axial_rotation=np.radians(15))
    for plane in (-30, 0, 45, 90, 135):
        for elevation in (5, 35, 65, 95, 125, 155):
            for axial in (-40, 0, 40):
                for elbow in (10, 70, 120):
                    yield {
                        **trunk,
                        "shoulder_plane_of_elevation": np.radians(plane),
                        "shoulder_elevation": np.radians(elevation),
                        "shoulder_axial_rotation": np.radians(axial),
                        "elbow_flexion": np.radians(elbow),
                        "forearm_pronation": np.radians(20),
                    }


COORDINATES = ("shoulder_plane_of_elevation", "shoulder_elevation", "shoulder_axial_rotation", "elbow_flexion")


def test_moment_arms_are_minus_the_length_derivatives():
    """dL/dq = -sum over articulations j of (r x u)_j . (omega_{j+1} - omega_j) per unit dq/dt: the moment arm
    about each articulation against central differences of the core's own path lengths, for every element
    (those crossing the GH joint and the elbow included), over a sweep of postures. The girdle moves with the
    humerus through the rhythm; postures where the ribcage correction acts are left out (it is held constant
    within a frame), and so are paths that start or stop wrapping within the difference step or whose obstacle
    shrank to an attachment inside it."""
    model = ShoulderModel(Subject.percentile("50M"), Options(dynamics=True))
    h = 1e-5
    checked = {name: 0 for name in nat.MUSCLES}
    worst = 0.0
    for base in sweep():
        for coordinate in COORDINATES:
            plus, minus = dict(base), dict(base)
            plus[coordinate] += h
            minus[coordinate] -= h
            _, g = run(model, [base, plus, minus], [{coordinate: 1.0}, {}, {}])
            if np.any(g["ribcage_correction"] != 0):
                continue
            omega = g["body_omega"][0]
            relative = omega[1:5] - omega[0:4]  # articulation j joins body j and j + 1
            predicted = -np.einsum("mjk,jk->m", g["moment_arm"][0], relative)
            fd = (g["muscle_length"][1] - g["muscle_length"][2]) / (2 * h)
            # a path whose obstacle shrank to an attachment inside it (flag 2) has a posture-dependent obstacle; one
            # whose set of wraps changes within the step (its drawn points change in number) is left out too
            same_wrap = (
                (g["muscle_wrapped"][1] == g["muscle_wrapped"][2])
                & np.all(g["muscle_wrapped"] < 2, axis=0)
                & (g["muscle_npath"][1] == g["muscle_npath"][2])
            )
            err = np.abs(fd - predicted)[same_wrap]
            worst = max(worst, float(err.max()))
            # exact but for the ellipsoid wraps' integrated geodesics (RK4, about 1e-6 m/rad)
            assert np.all(err < 2e-6), (coordinate, base, dict(zip(np.array(nat.MUSCLES)[same_wrap], err)))
            for i in np.flatnonzero(same_wrap & (np.abs(fd) > 1e-4)):
                checked[nat.MUSCLES[i]] += 1
    print(f"\nworst |dL/dq - (-r x u . omega)| = {worst:.2e} m/rad")
    # every element crossing the elbow or the GH joint was checked with a non-trivial derivative
    g = run(model, [next(sweep())])[1]
    crosses = np.any(g["moment_arm"][0][:, 2:4] != 0, axis=(1, 2))
    assert all(checked[nat.MUSCLES[i]] > 20 for i in np.flatnonzero(crosses))


def test_elbow_and_axial_rotation_moment_arms_in_their_own_terms():
    """The two coordinates that move one body only: elbow flexion rotates the forearm about the elbow axis and
    humeral axial rotation the arm about the humerus long axis (the rhythm does not depend on it)."""
    model = ShoulderModel(Subject.percentile("50F"), Options(dynamics=False))
    h = 1e-5
    base = {
        "shoulder_plane_of_elevation": 0.6,
        "shoulder_elevation": 1.0,
        "shoulder_axial_rotation": 0.2,
        "elbow_flexion": 1.2,
    }
    for coordinate, articulation in (("elbow_flexion", 3), ("shoulder_axial_rotation", 2)):
        plus, minus = dict(base), dict(base)
        plus[coordinate] += h
        minus[coordinate] -= h
        _, g = run(model, [base, plus, minus])
        axis = g["elbow_axis"][0] if articulation == 3 else g["body_R"][0][nat.BODIES.index("humerus")][:, 1]
        fd = (g["muscle_length"][1] - g["muscle_length"][2]) / (2 * h)
        arm = g["moment_arm"][0][:, articulation] @ axis
        assert np.allclose(fd, -arm, atol=1e-7)
    # sign convention: elbow flexors shorten as the elbow flexes (positive flexion moment arm) at 90 deg
    _, g = run(model, [{**base, "elbow_flexion": np.radians(90)}])
    flexion_arm = g["moment_arm"][0][:, 3] @ g["elbow_axis"][0]
    named = dict(zip(nat.MUSCLES, flexion_arm))
    assert min(named["biceps_1"], named["biceps_2"], named["brachialis"], named["brachioradialis"]) > 0.005
    assert max(named["triceps_1"], named["triceps_2"], named["triceps_3"]) < -0.005


def local_attachments(g, bodies):
    """Attachments of every element (origin, insertion) in their body's frame: (38, 2, 3)."""
    out = np.zeros((len(nat.MUSCLES), 2, 3))
    for i in range(len(nat.MUSCLES)):
        ends = (g["muscle_path"][i, 0], g["muscle_path"][i, g["muscle_npath"][i] - 1])
        for e, p in enumerate(ends):
            out[i, e] = g["body_R"][bodies[i][e]].T @ (p - g["body_p"][bodies[i][e]])
    return out


def test_attachments_scale_with_the_subject():
    """95th-percentile male vs 5th-percentile female: in every segment's own frame an attachment is the same
    fraction of the segment's reference length. Girdle segments scale with stature; the humerus and forearm with
    de Leva's (1996) upper arm and forearm lengths (male 281.7 and 268.9 mm over 1741 mm, female 275.1 and 264.3
    over 1735)."""
    big, small = Subject.percentile("95M"), Subject.percentile("5F")
    ratio_stature = big.stature_m / small.stature_m
    ratio = {
        "thorax": ratio_stature,
        "clavicle": ratio_stature,
        "scapula": ratio_stature,
        "humerus": (281.7 / 1741 * big.stature_m) / (275.1 / 1735 * small.stature_m),
        "forearm": (268.9 / 1741 * big.stature_m) / (264.3 / 1735 * small.stature_m),
    }
    posture = {"shoulder_plane_of_elevation": 0.4, "shoulder_elevation": 0.9, "elbow_flexion": 0.8}
    locals_ = []
    for subject in (big, small):
        model = ShoulderModel(subject, Options(dynamics=False))
        table = model.muscles()
        bodies = [
            (nat.BODIES.index(o), nat.BODIES.index(n)) for o, n in zip(table["origin_body"], table["insertion_body"])
        ]
        locals_.append(local_attachments(run(model, [posture])[1][0], bodies))
    for i, name in enumerate(nat.MUSCLES):
        for e in range(2):
            body = nat.BODIES[bodies[i][e]]
            np.testing.assert_allclose(
                locals_[0][i, e],
                ratio[body] * locals_[1][i, e],
                rtol=1e-9,
                atol=1e-12,
                err_msg=f"{name} end {e} on the {body}",
            )


def measured(trial):
    return authoring.trial_angles(Model(DATA / authoring.SUBJECT), DATA / "rmr_ik" / f"{trial}.mot", step=10)


def fit_rms():
    """The fit trials' RMS residual per (movement, angle), from the committed rhythm table."""
    rows = list(csv.DictReader((REPO / "shoulder_fmu" / "data" / "rhythm_fit.csv").open()))
    out = {}
    for r in rows:
        if r["kind"] == "residual" and r["role"] == "fit":
            key = (r["trial"].rstrip("0123456789"), r["angle"])
            out[key] = max(out.get(key, 0.0), float(r["rms_deg"]))
    return out


@pytest.mark.parametrize("trial", authoring.CHECK_TRIALS)
def test_rhythm_reproduces_the_held_out_trial(trial):
    """The core, given the measured humerothoracic plane and elevation of a trial left out of the fit, predicts
    the measured girdle angles about as well as it fits the trials it was fitted on."""
    angles = measured(trial)
    task = make_task(
        len(angles),
        shoulder_plane_of_elevation_deg=np.degrees(angles[:, 0]),
        shoulder_elevation_deg=np.degrees(angles[:, 1]),
    )
    g = geometry.compute(task, Subject.percentile("50M"), Options(dynamics=False)).girdle_angles()
    fitted = fit_rms()
    report = []
    for k, name in enumerate(nat.GIRDLE_ANGLES):
        rms = float(np.sqrt(np.mean((g[f"{name}_deg"].to_numpy() - np.degrees(angles[:, 2 + k])) ** 2)))
        bound = fitted[(trial.rstrip("0123456789"), name)]
        report.append(f"{name} {rms:.1f} deg (fit trials up to {bound:.1f})")
        assert rms < 1.3 * bound + 1.0, report[-1]
        assert rms < 10.0, report[-1]
    print(f"\n{trial} held out, RMS residual: " + "; ".join(report))


def ribcage_parameters(stature):
    values = {
        r["parameter"]: np.array([float(v) for v in r["value"].split()]) for r in csv.DictReader(PARAMETERS.open())
    }
    thorax = float(values["thorax_length_over_stature"][0]) * stature
    return (
        values["ribcage_centre"] * thorax,
        values["ribcage_axes"].reshape(3, 3),
        values["ribcage_radii"] * thorax,
        values["contact_level"].reshape(2, 2),
    )


def test_scapula_never_penetrates_the_ribcage():
    """Over a grid of arm postures the superior and inferior angles stay within their ribcage levels (computed
    here from the committed parameter table: the ellipsoid of the thoracoscapular model's scapulothoracic joint)."""
    subject = Subject.percentile("50M")
    model = ShoulderModel(subject, Options(dynamics=False))
    postures = [
        {
            "shoulder_plane_of_elevation": np.radians(p),
            "shoulder_elevation": np.radians(e),
            "trunk_flexion": np.radians(t),
        }
        for p in range(-90, 181, 15)
        for e in range(0, 181, 10)
        for t in (0, 45)
    ]
    _, g = run(model, postures)
    centre, axes, radii, band = ribcage_parameters(subject.stature_m)
    thorax = nat.BODIES.index("thorax")
    corrected = 0
    for f in g:
        T, o = f["body_R"][thorax], f["body_p"][thorax]
        for k in range(2):
            x = T.T @ (f["st_point"][k] - o)
            level = np.linalg.norm(axes @ (x - centre) / radii)
            assert band[k, 0] - 1e-7 <= level <= band[k, 1] + 1e-7
        corrected += bool(np.any(f["ribcage_correction"] != 0))
    assert corrected > 0  # the constraint did act on some postures of the grid


def test_length_and_moment_arm_are_continuous_through_the_onset_of_wrapping():
    model = ShoulderModel(Subject.percentile("50M"), Options(dynamics=False))
    elevation = np.radians(np.arange(0.0, 180.0, 0.05))
    step = elevation[1] - elevation[0]
    postures = [
        {
            "shoulder_plane_of_elevation": np.radians(30),
            "shoulder_elevation": e,
            "shoulder_axial_rotation": np.radians(20),
        }
        for e in elevation
    ]
    _, g = run(model, postures)
    onsets = 0
    for i, name in enumerate(nat.MUSCLES):
        flips = np.flatnonzero(np.diff(g["muscle_wrapped"][:, i]) != 0)
        for f in flips:
            if np.any(g["ribcage_correction"][f : f + 2] != 0):
                continue
            onsets += 1
            dL = abs(g["muscle_length"][f + 1, i] - g["muscle_length"][f, i])
            dM = np.abs(g["moment_arm"][f + 1, i] - g["moment_arm"][f, i]).max()
            assert dL < 0.1 * step, name  # |dL/de| below 10 cm per radian across the onset
            assert dM < 2e-3, name
    assert onsets >= 3


def test_left_side_is_the_mirror_image():
    posture = {
        "shoulder_plane_of_elevation": 0.5,
        "shoulder_elevation": 1.1,
        "elbow_flexion": 0.7,
        "trunk_lateral_bend": 0.1,
        "trunk_axial_rotation": 0.2,
    }
    mirrored = dict(posture, trunk_lateral_bend=-0.1, trunk_axial_rotation=-0.2)
    right = run(ShoulderModel(Subject.percentile("50M"), Options(dynamics=False)), [posture])[1][0]
    left = run(ShoulderModel(Subject.percentile("50M"), Options(side="left", dynamics=False)), [mirrored])[1][0]
    flip = np.array([-1.0, 1.0, 1.0])
    for field in ("gh", "sc", "ac", "elbow", "muscle_point", "muscle_path", "st_point", "glenoid_centre"):
        np.testing.assert_allclose(left[field], right[field] * flip, atol=1e-12, err_msg=field)
    np.testing.assert_allclose(left["moment_arm"], right["moment_arm"] * -flip, atol=1e-12)
    # the anatomical elbow flexion moment arm is the same on both sides
    np.testing.assert_allclose(
        left["moment_arm"][:, 3] @ left["elbow_axis"], right["moment_arm"][:, 3] @ right["elbow_axis"], atol=1e-12
    )
    np.testing.assert_allclose(left["muscle_length"], right["muscle_length"], atol=1e-12)
    np.testing.assert_allclose(left["girdle"], right["girdle"], atol=1e-12)


def test_python_api_tables():
    task = make_task(
        3, shoulder_plane_of_elevation_deg=[0, 45, 90], shoulder_elevation_deg=[10, 60, 120], elbow_flexion_deg=90
    )
    g = geometry.compute(task, Subject.percentile("50F"))
    centres = g.joint_centres()
    assert list(centres.columns[:4]) == ["time_s", "sc_x_m", "sc_y_m", "sc_z_m"]
    assert len(g.muscle_lengths().columns) == 1 + len(nat.MUSCLES)
    arms = g.moment_arms("gh")
    assert "middle_deltoid_y_m" in arms and np.all(arms.filter(like="trapezius").to_numpy() == 0)
    paths = g.paths(1)
    assert set(paths) == set(nat.MUSCLES) and all(p.shape[1] == 3 and len(p) >= 2 for p in paths.values())
    angles = g.girdle_angles()
    # the scapula rotates upward as the arm elevates
    assert np.all(np.diff(angles["scapula_lateral_rotation_deg"]) > 5)
    with pytest.raises(InputError, match="articulation"):
        g.moment_arms("wrist")
    assert isinstance(g["gh"], np.ndarray) and g["gh"].shape == (3, 3)
    bad = make_task(2, shoulder_plane_of_elevation_deg=0, shoulder_elevation_deg=[30, 200])
    with pytest.raises(InputError, match="shoulder_elevation_deg"):
        geometry.compute(bad, Subject.percentile("50F"), source="reach.csv")
    assert isinstance(ShoulderModel(Subject.percentile("50M")).muscles(), pd.DataFrame)


def test_girdle_motion_enters_the_inertial_loads():
    """The GH centre moves with the girdle (the rhythm carried as time jets): with no hand load, the dynamic minus
    the static shoulder force is -sum(m a) of the three arm segments, their centres of mass on the core's own
    joint centres and their accelerations by central differences of those positions over time."""
    model = ShoulderModel(Subject.percentile("50M"), Options(dynamics=True))
    seg = model.segments()
    period, dt = 1.5, 1e-3
    w = 2 * np.pi / period

    def frame(t):
        q = {"shoulder_plane_of_elevation": 0.0, "shoulder_elevation": 1.2 + 0.6 * np.sin(w * t), "elbow_flexion": 0.7}
        qd = {"shoulder_elevation": 0.6 * w * np.cos(w * t)}
        qdd = {"shoulder_elevation": -0.6 * w * w * np.sin(w * t)}
        x = inputs([q], [qd])
        x[0, nat.NIN + nat.NQ + Q["shoulder_elevation"]] = qdd["shoulder_elevation"]
        return x

    column = {row["name"]: i for i, row in enumerate(nat.OUTPUTS)}
    xyz = lambda out, name: out[:, column[f"{name}_x"] : column[f"{name}_x"] + 3]  # noqa: E731
    shoulder_acceleration = []
    for t in np.linspace(0.0, period, 7):
        x = np.vstack([frame(t - dt), frame(t), frame(t + dt)])
        out, status, g = model.run_geometry(x)
        assert np.all(status == nat.OK) and np.all(g["ribcage_correction"] == 0)
        joints = {n: xyz(out, f"{n}_position") for n in ("gh", "elbow", "wrist", "grip")}
        inertial = np.zeros(3)
        for name, (a, b) in {
            "upper_arm": ("gh", "elbow"),
            "forearm": ("elbow", "wrist"),
            "hand": ("wrist", "grip"),
        }.items():
            com = joints[a] + (joints[b] - joints[a]) * seg.loc[name, "com_m"] / seg.loc[name, "length_m"]
            acc = (com[2] - 2 * com[1] + com[0]) / dt**2
            inertial -= seg.loc[name, "mass_kg"] * acc
        gh_acc = (joints["gh"][2] - 2 * joints["gh"][1] + joints["gh"][0]) / dt**2
        shoulder_acceleration.append(np.linalg.norm(gh_acc))
        dynamic_part = xyz(out, "shoulder_force")[1] - xyz(out, "shoulder_static_force")[1]
        np.testing.assert_allclose(dynamic_part, inertial, atol=2e-4 * max(1.0, np.abs(inertial).max()))
    assert max(shoulder_acceleration) > 0.2  # m/s^2: the shoulder itself accelerates with the girdle


def test_rhythm_is_continuous_at_zero_elevation_and_across_the_plane_wrap():
    """With the arm hanging the plane of elevation is undefined: every plane must give the same girdle and GH
    centre, and nearby postures nearby ones; the plane is periodic, so -180 and +180 deg are the same posture."""
    model = ShoulderModel(Subject.percentile("50M"), Options(dynamics=False))
    planes = np.radians(np.arange(-180.0, 181.0, 30.0))
    at_zero = run(model, [{"shoulder_plane_of_elevation": p, "shoulder_elevation": 0.0} for p in planes])[1]
    np.testing.assert_allclose(at_zero["girdle"], at_zero["girdle"][:1].repeat(len(planes), 0), atol=1e-12)
    np.testing.assert_allclose(at_zero["gh"], at_zero["gh"][:1].repeat(len(planes), 0), atol=1e-12)
    e = np.radians(0.01)
    near = run(model, [{"shoulder_plane_of_elevation": p, "shoulder_elevation": e} for p in planes])[1]
    assert np.abs(near["girdle"] - at_zero["girdle"]).max() < 2 * e  # |d girdle / d elevation| below 2
    assert np.isfinite(near["muscle_length"]).all() and np.isfinite(near["moment_arm"]).all()
    wrap = run(
        model,
        [
            {"shoulder_plane_of_elevation": np.radians(p), "shoulder_elevation": 1.0}
            for p in (-180.0, 180.0, -179.99, 179.99)
        ],
    )[1]
    np.testing.assert_allclose(wrap["girdle"][0], wrap["girdle"][1], atol=1e-12)
    np.testing.assert_allclose(wrap["muscle_length"][0], wrap["muscle_length"][1], atol=1e-12)
    assert np.abs(wrap["girdle"][2] - wrap["girdle"][3]).max() < 1e-3


def test_geometry_is_finite_over_the_whole_supported_input_range():
    """Random postures, rates and loads across every input's supported range (and at its ends), half of them
    with random measured girdle angles, for the smallest and the largest subject: every output and every geometry
    field is finite and no frame fails."""
    rng = np.random.default_rng(5)
    n = 5000
    x = np.zeros((n, nat.NINPUT_DOUBLES))
    for i, row in enumerate(nat.INPUTS):
        x[:, i] = rng.uniform(row["min"], row["max"], n)
        if i < nat.NQ:
            x[:500, i] = rng.choice([row["min"], row["max"], 0.0], 500)
    x[:, nat.NIN : nat.GIRDLE_INPUT] = rng.normal(0.0, 3.0, (n, 2 * nat.NQ))
    # the second half with measured girdle angles (within +-60 deg) and their rates
    half = slice(n // 2, n)
    g0, k = nat.GIRDLE_INPUT, nat.NGIRDLE
    x[half, g0 : g0 + k] = rng.uniform(-np.pi / 3, np.pi / 3, (n - n // 2, k))
    x[half, g0 + k : g0 + 3 * k] = rng.normal(0.0, 3.0, (n - n // 2, 2 * k))
    x[half, nat.GIRDLE_MEASURED] = 1.0
    for subject in ("5F", "95M"):
        out, status, g = ShoulderModel(Subject.percentile(subject), Options(dynamics=True)).run_geometry(x)
        assert np.all(status <= nat.WARNING)
        assert np.isfinite(out).all()
        assert all(np.isfinite(g[field]).all() for field in g.dtype.names)
        assert np.all(g["muscle_length"][: n // 2] > 0.005)  # (a random girdle may fold a muscle up)
        assert np.all(g["muscle_length"] > 0)
