"""The seed's four studies (issue 8, SPEC 7): `shoulder-fmu reproduce` writes tables, figures and a write-up, and
the tables show what the seed's §3 reports (who is active, which way things move), checked here from the CSV files
the command wrote, against physics where a closed form exists."""

from __future__ import annotations

import re

import numpy as np
import pandas as pd
import pytest
from PIL import Image

import shoulder_fmu as sf
from shoulder_fmu import _native as nat
from shoulder_fmu.cli import main
from shoulder_fmu.studies import STUDIES, reaches, reproduce

MOMENT = [f"shoulder_moment_{a}_Nm" for a in "xyz"]
STATIC = [f"shoulder_static_moment_{a}_Nm" for a in "xyz"]
ACTIVATIONS = [f"activation_{m}" for m in nat.MUSCLES]
FORCES = [f"muscle_{m}_N" for m in nat.MUSCLES]
SUBJECT_ORDER = ["5F", "50F", "50M", "95M"]


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    path = tmp_path_factory.mktemp("reproduce")
    reproduce(path)
    return path


def table(out, name):
    return pd.read_csv(out / f"{name}.csv")


# --- the command's files --------------------------------------------------------------------------------------------


def test_every_study_writes_its_tables_figures_and_the_writeup(out):
    pngs = sorted(p.name for p in out.glob("*.png"))
    csvs = sorted(p.name for p in out.glob("*.csv"))
    for name in STUDIES:
        assert any(p.startswith(name) for p in pngs), name
        assert any(c.startswith(name) for c in csvs), name
    for png in pngs:
        with Image.open(out / png) as image:
            assert image.format == "PNG"
            assert image.width >= 1200 and image.height >= 500, png  # print quality: 200 dpi, 6+ inches wide
    writeup = (out / "findings.md").read_text()
    for name in pngs + csvs:
        assert f"({name})" in writeup, name  # every figure and table is linked from the write-up
    verdicts = re.findall(r"^\| [^|]+ \| [^|]+ \| [^|]+ \| (agrees|partly|\*\*differs\*\*) \|$", writeup, re.M)
    bullets = re.findall(r"^- \*\*", writeup, re.M)
    assert len(verdicts) == len(bullets) >= 12


def test_cli_reproduce_one_study_and_bad_study(tmp_path, capsys):
    assert main(["reproduce", "-o", str(tmp_path), "--study", "abduction", "--no-figures"]) == 0
    assert (tmp_path / "abduction.csv").is_file() and (tmp_path / "findings.md").is_file()
    assert not list(tmp_path.glob("*.png")) and not (tmp_path / "load_holding.csv").exists()
    assert "findings agree" in capsys.readouterr().out
    with pytest.raises(SystemExit) as exc:
        main(["reproduce", "-o", str(tmp_path), "--study", "lifting"])
    assert exc.value.code == 2


# --- study 1: load holding ------------------------------------------------------------------------------------------


def test_load_holding_postures_put_the_hand_on_the_target_with_the_elbow_beside_the_trunk(out):
    postures = table(out, "load_holding_postures")
    assert list(postures["subject"]) == SUBJECT_ORDER
    grip = postures[["grip_x_m", "grip_y_m", "grip_z_m"]].to_numpy()
    np.testing.assert_allclose(grip, np.tile([0.20, 0.235, 1.10], (4, 1)), atol=2e-4)
    # a standing worker holding a load: the upper arm hangs (elevation < 45 deg), the elbow is below the shoulder,
    # not medial of it (it would be inside the trunk), and flexed
    assert (postures["shoulder_elevation_deg"] < 45).all()
    assert (postures["elbow_z_m"] < postures["gh_z_m"] - 0.2).all()
    assert (postures["elbow_x_m"] >= postures["gh_x_m"] - 1e-6).all()
    assert postures["elbow_flexion_deg"].between(60, 150).all()
    # a shorter worker's shoulder is nearer the hand's height, so the elbow bends more
    assert np.all(np.diff(postures["elbow_flexion_deg"]) < 0)


def test_load_holding_moments_are_the_arm_weight_plus_the_load_times_its_lever(out):
    lh = table(out, "load_holding")
    postures = table(out, "load_holding_postures").set_index("subject")
    for code in SUBJECT_ORDER:
        rows = lh[lh["subject"] == code].sort_values("hand_load_N")
        p = postures.loc[code]
        r = np.array([p[f"grip_{a}_m"] - p[f"gh_{a}_m"] for a in "xyz"])
        load = rows["hand_load_N"].to_numpy()
        m = rows[MOMENT].to_numpy()
        # the load's moment about GH, r x (0, 0, -L), added to the arm's own (the posture is the same)
        expected = m[0] + np.outer(load, np.cross(r, [0.0, 0.0, -1.0]))
        np.testing.assert_allclose(m, expected, atol=1e-6)
        magnitude = np.linalg.norm(m, axis=1)
        assert magnitude[0] > 0.1  # never zero: the arm's weight (seed 3.2)
        assert np.all(np.diff(magnitude) > 0)
        assert np.all(np.diff(rows["gh_force_N"].to_numpy()) > 0)


def test_load_holding_gh_force_and_capacity_follow_anthropometry(out):
    lh = table(out, "load_holding")
    postures = table(out, "load_holding_postures").set_index("subject")
    # the GH force grows with the load, by more for a smaller worker (whose muscles, of the same strength, hold the
    # load with a shorter arm: the hand is at the same place for everyone); unloaded, the arm hangs almost
    # vertically and the GH force is of the order of the arm's weight, which muscles crossing the joint partly
    # carry themselves
    for code in SUBJECT_ORDER:
        rows = lh[lh["subject"] == code].sort_values("hand_load_N")
        assert np.all(np.diff(rows["gh_force_N"]) > 0), code
        weight = postures.loc[code, "arm_mass_kg"] * 9.81
        assert 0.5 * weight < rows["gh_force_N"].iloc[0] < 3 * weight, code
    loaded = lh[lh["hand_load_N"] == lh["hand_load_N"].max()].set_index("subject").loc[SUBJECT_ORDER]
    assert np.all(np.diff(loaded["gh_force_N"]) < 0)
    # under load a larger worker uses less of his capacity, and reaches it later (or not at all)
    peak = pd.DataFrame({"subject": lh["subject"], "load": lh["hand_load_N"], "peak": lh[ACTIVATIONS].max(axis=1)})
    for load, rows in peak[peak["load"] >= 20].groupby("load"):
        assert np.all(np.diff(rows.set_index("subject").loc[SUBJECT_ORDER, "peak"]) < 0), load
    first = [lh[(lh["subject"] == c) & (lh["capacity_exceeded"] > 0)]["hand_load_N"].min() for c in SUBJECT_ORDER]
    first = np.nan_to_num(first, nan=np.inf)  # inf: within capacity at every load
    assert all(later >= earlier for earlier, later in zip(first, first[1:]))


# --- study 2: dynamic reaches ---------------------------------------------------------------------------------------


def test_flexion_strength_is_the_largest_load_within_capacity(out):
    strength = float(table(out, "reaches_strength")["strength_N"].iloc[0])
    subject = sf.Subject.percentile(reaches.SUBJECT)
    options = sf.Options(dynamics=False)
    held = sf.analyze(reaches.held_posture_task(strength), subject, options)
    assert held["capacity_exceeded"].iloc[0] == 0
    assert held[ACTIVATIONS].to_numpy().max() > 0.99  # some element is at its limit
    assert sf.analyze(reaches.held_posture_task(strength + 0.2), subject, options)["capacity_exceeded"].iloc[0] == 1
    rows = table(out, "reaches").groupby("load_fraction")["hand_load_N"].first()
    np.testing.assert_allclose(rows.to_numpy(), np.array([0.0, 0.25, 0.5]) * strength, rtol=1e-6)


def test_reach_dynamics_matter_in_launch_and_return_not_in_the_hold(out):
    phases = table(out, "reaches_phases").set_index(["load_fraction", "phase"])
    for fraction in (0.0, 0.25, 0.5):
        hold = phases.loc[(fraction, "hold"), "mean_difference_Nm"]
        for moving in ("launch", "return"):
            assert phases.loc[(fraction, moving), "mean_difference_Nm"] > 1.0
            assert phases.loc[(fraction, moving), "mean_difference_Nm"] > 100 * hold
    # relative share larger for light loads (seed 3.1)
    for phase in ("launch", "return", "all"):
        shares = [phases.loc[(f, phase), "dynamic_share_pct"] for f in (0.0, 0.25, 0.5)]
        assert shares[0] > shares[1] > shares[2], phase
    # with the held mass's own inertia at the hand the ordering reverses: a mass at the end of the lever has more
    # inertia per weight moment than the arm (docs/studies.md); without load nothing changes
    with_mass = [phases.loc[(f, "all"), "dynamic_share_load_inertia_pct"] for f in (0.0, 0.25, 0.5)]
    assert with_mass[0] == pytest.approx(phases.loc[(0.0, "all"), "dynamic_share_pct"], rel=1e-9)
    assert with_mass[0] < with_mass[1] < with_mass[2]
    # figure 3 caption: the integrated moment is the same (inertial terms integrate to the change of momentum)
    for f in (0.0, 0.25, 0.5):
        d, s = phases.loc[(f, "all"), "integral_dynamic_x_Nms"], phases.loc[(f, "all"), "integral_static_x_Nms"]
        assert abs(d - s) < 0.01 * abs(s)


def test_reach_hold_is_carried_by_the_flexors_prime_mover(out):
    # holding the arm forward, the anterior deltoid (the prime mover of shoulder flexion) works at every load and
    # more with more load; before the muscle paths followed their source models it was silent (~1e-10 N)
    rs = table(out, "reaches")
    hold = rs[rs["phase"] == "hold"].groupby("load_fraction")["activation_anterior_deltoid"].mean()
    assert (hold >= 0.05).all()
    assert hold.is_monotonic_increasing and hold.iloc[-1] > hold.iloc[0]


def test_reach_inertial_moment_is_the_arm_inertia_times_its_acceleration(out):
    rs = table(out, "reaches")
    difference = {f: rows[MOMENT].to_numpy() - rows[STATIC].to_numpy() for f, rows in rs.groupby("load_fraction")}
    # the load enters as a force: the inertial part does not depend on it
    np.testing.assert_allclose(difference[0.5], difference[0.0], atol=1e-6)
    trial = rs[rs["load_fraction"] == 0.0]
    t, dx = trial["time_s"].to_numpy(), -difference[0.0][:, 0]
    launch = trial["phase"].to_numpy() == "launch"
    t0, duration = t[launch][0], dict(reaches.PHASES)["launch"]
    early = launch & (t < t0 + 0.2 * duration)
    late = launch & (t > t0 + 0.8 * duration)
    assert (dx[early][1:] > 0).all() and (dx[late] < 0).all()  # accelerating up, then braking
    # closed form: about the GH centre the straight arm's inertia (parallel axes) times the minimum-jerk peak
    # angular acceleration 10/sqrt(3) * theta / T^2; the GH centre's own motion (rhythm) adds a few per cent
    seg = sf.ShoulderModel(sf.Subject.percentile(reaches.SUBJECT)).segments()
    start = np.concatenate([[0.0], np.cumsum(seg["length_m"].to_numpy())[:-1]])
    # the lateral axis is the humerus z axis and, at mid-pronation, the forearm's and hand's x axis
    # (docs/conventions.md: R_F = R_H Rz(elbow) Ry(pronation + 90 deg))
    own = np.array(
        [
            seg.loc["upper_arm", "inertia_z_kgm2"],
            seg.loc["forearm", "inertia_x_kgm2"],
            seg.loc["hand", "inertia_x_kgm2"],
        ]
    )
    inertia = float((own + seg["mass_kg"] * (start + seg["com_m"]) ** 2).sum())
    peak_alpha = 10 / np.sqrt(3) * np.radians(reaches.ELEVATION_DEG) / duration**2
    assert dx[launch].max() == pytest.approx(inertia * peak_alpha, rel=0.1)
    hold = trial["phase"].to_numpy() == "hold"
    np.testing.assert_allclose(difference[0.0][hold][5:-5], 0.0, atol=1e-6)  # still: dynamic = static


# --- study 3: abduction ---------------------------------------------------------------------------------------------


def test_abduction_agonists_and_inactive_muscles(out):
    ab = table(out, "abduction")
    assert list(ab["abduction_from_horizontal_deg"]) == list(range(-90, 61, 10))
    peak = ab[FORCES].max().sort_values(ascending=False)
    top5 = [c.removeprefix("muscle_").removesuffix("_N") for c in peak.index[:5]]
    assert "middle_deltoid" in top5
    assert {"trapezius_1", "trapezius_2"} & set(top5)  # the upper trapezius
    for inactive in ("posterior_deltoid", "pectoralis_major_2"):
        assert ab[f"activation_{inactive}"].max() < 0.01
    # the deltoid works hardest near the horizontal, where the arm's weight has its longest lever
    at_peak = ab.loc[ab["muscle_middle_deltoid_N"].idxmax(), "abduction_from_horizontal_deg"]
    assert -30 <= at_peak <= 30
    assert (ab["capacity_exceeded"] == 0).all()


def test_abduction_moment_is_the_arm_weight_times_sine_elevation(out):
    ab = table(out, "abduction")
    moment = np.linalg.norm(ab[MOMENT].to_numpy(), axis=1)
    e = np.radians(ab["shoulder_elevation_deg"].to_numpy())
    ratio = moment[1:] / np.sin(e[1:])  # straight arm: weight x (CoM distance from GH) x sin(elevation)
    np.testing.assert_allclose(ratio, ratio[0], rtol=1e-6)
    seg = sf.ShoulderModel(sf.Subject(1.78, 80.0, "male")).segments()
    start = np.concatenate([[0.0], np.cumsum(seg["length_m"].to_numpy())[:-1]])
    assert ratio[0] == pytest.approx(9.81 * float((seg["mass_kg"] * (start + seg["com_m"])).sum()), rel=1e-6)
    gh = ab["gh_force_N"].to_numpy()
    assert -30 <= ab["abduction_from_horizontal_deg"].iloc[int(np.argmax(gh))] <= 30
    assert gh[0] < 0.2 * gh.max()


# --- study 4: stability multiplier ----------------------------------------------------------------------------------


def test_lower_stability_multiplier_raises_muscle_loads_and_switches_muscles(out):
    st = table(out, "stability")
    strength = float(table(out, "reaches_strength")["strength_N"].iloc[0])
    np.testing.assert_allclose(st["hand_load_N"], 0.25 * strength, rtol=1e-6)
    switched, growth = {}, {}
    for reach, rows in st.groupby("reach"):
        rows = rows.sort_values("stability_multiplier")
        assert list(rows["stability_multiplier"]) == [0.4, 0.6, 0.8, 1.0]
        # a smaller cone only removes solutions: the optimum's cost cannot fall as theta falls
        objective = rows["objective"].to_numpy()
        assert np.all(np.diff(objective) <= 1e-7 * objective[1:])
        total = rows[FORCES].sum(axis=1).to_numpy()
        assert np.all(np.diff(total) < 0)
        growth[reach] = total[0] / total[-1]
        # the GH force stays inside the cone scaled by theta: shear / compression <= theta x the largest ratio
        shear = np.hypot(rows["gh_shear_superior_N"], rows["gh_shear_anterior_N"])
        assert (shear / rows["gh_compression_N"] <= rows["stability_multiplier"] * 0.56 + 1e-6).all()
        assert (rows["gh_stability_margin"] >= -1e-6).all()
        # only the tightest cone may ask more than the worker's muscles have (then reported, activations above 1)
        assert (rows.loc[rows["stability_multiplier"] > 0.4, "capacity_exceeded"] == 0).all()
        on = rows[ACTIVATIONS].to_numpy() >= 0.01
        switched[reach] = {m for k, m in enumerate(nat.MUSCLES) if on[:, k].any() and not on[:, k].all()}
    assert switched["forward"] and switched["diagonal"] and switched["forward"] != switched["diagonal"]
    assert growth["forward"] > growth["diagonal"] > 1.0  # more pronounced for the forward reach (figure 6)
