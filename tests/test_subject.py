"""Subject scaling: the core's segment parameters against the published tables in data/segment_params, and
clear errors for impossible subjects."""

import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats
from support import DATA

import shoulder_fmu as sf
from shoulder_fmu import population as pop

SEGMENT_DATA = DATA / "segment_params" / "data"
SEGMENTS = ("upper_arm", "forearm", "hand")
#: Rows of the Zatsiorsky regression files (their -rows.csv names) and of the mean tables: zats-mean-*-bsp.csv lists
#: the segments in the regression files' row order (foot, shank, thigh, hand, forearm, arm, ...); zats-mean-*-comgyr.csv
#: is de Leva's (1996) table 4 (head, trunk, three trunk parts, upper arm, forearm, hand, thigh, shank, foot).
REGRESSION_ROW = {"upper_arm": "arm", "forearm": "forearm", "hand": "hand"}
BSP_ROW = {"upper_arm": 5, "forearm": 4, "hand": 3}
COMGYR_ROW = {"upper_arm": 5, "forearm": 6, "hand": 7}
#: Mean stature of Zatsiorsky's samples as de Leva (1996) gives it (m): the comgyr lengths are theirs.
SAMPLE_STATURE_M = {"male": 1.741, "female": 1.735}
#: The comgyr columns of the radii of gyration (% of length) about ISB x (sagittal axis: antero-posterior),
#: y (longitudinal) and z (transverse axis: medio-lateral).
GYRATION_COLUMN = {"x": 2, "y": 4, "z": 3}


def mean_table(sex: str, kind: str) -> np.ndarray:
    return pd.read_csv(SEGMENT_DATA / "zats-tables" / f"zats-mean-{sex}-{kind}.csv", header=None).to_numpy()


def proportional(sex: str, segment: str, mass: float, stature_m: float) -> dict:
    """de Leva's (1996) proportional parameters straight from the data files: mass fraction x body mass, length
    ratio x stature, inertia = mass x (radius ratio x length)^2."""
    bsp, comgyr = mean_table(sex, "bsp")[BSP_ROW[segment]], mean_table(sex, "comgyr")[COMGYR_ROW[segment]]
    segment_mass = bsp[2] / 100 * mass
    length = comgyr[0] / 1000 / SAMPLE_STATURE_M[sex] * stature_m
    return {"mass_kg": segment_mass, "length_m": length} | {
        f"inertia_{axis}_kgm2": segment_mass * (comgyr[column] / 100 * length) ** 2
        for axis, column in GYRATION_COLUMN.items()
    }


def zatsiorsky(sex: str, parameter: str, segment: str, mass: float, stature_m: float) -> float:
    """Evaluate a Zatsiorsky (2002) regression straight from the data files (b0 + b1 mass + b2 stature[cm])."""
    prefix = SEGMENT_DATA / "regr-mass-height" / f"zats2-{'M' if sex == 'male' else 'F'}"
    rows = pd.read_csv(f"{prefix}-rows.csv", header=None)[0].tolist()
    coefficients = pd.read_csv(f"{prefix}-{parameter}.csv", header=None).to_numpy()[rows.index(REGRESSION_ROW[segment])]
    return coefficients[0] + coefficients[1] * mass + coefficients[2] * stature_m * 100


def regression_parameters(sex: str, segment: str, mass: float, stature_m: float) -> dict:
    """The Zatsiorsky regressions' mass (kg) and inertias (kg cm^2 -> kg m^2; ap about x, si about y, ml about z)."""
    return {"mass_kg": zatsiorsky(sex, "mass", segment, mass, stature_m)} | {
        f"inertia_{axis}_kgm2": zatsiorsky(sex, f"moi-{name}", segment, mass, stature_m) * 1e-4
        for axis, name in (("x", "ap"), ("y", "si"), ("z", "ml"))
    }


def test_the_mean_tables_are_read_as_stated():
    # bsp: column 1 segment mass (kg), column 3 its % of body mass; each arm row gives the sample's mean body mass
    # (Zatsiorsky's 100 men 73.0 kg, 15 women 62.0 kg), and the limbs twice plus the trunk and head add up to the
    # whole body
    for sex, body_mass in (("male", 73.0), ("female", 62.0)):
        bsp = mean_table(sex, "bsp")
        arm = bsp[list(BSP_ROW.values())]
        np.testing.assert_allclose(arm[:, 0] / (arm[:, 2] / 100), body_mass, rtol=0.01)
        assert 2 * bsp[:6, 2].sum() + bsp[6:, 2].sum() == pytest.approx(100, abs=0.5)
        # de Leva's radii (comgyr columns 3-5, % of his length in column 1) are Zatsiorsky's mean moments (bsp
        # columns 4-6, kg cm^2: sagittal, transverse, longitudinal) over the mean segment mass: I = m (r L)^2
        comgyr = mean_table(sex, "comgyr")
        for segment in SEGMENTS:
            mean, de_leva = bsp[BSP_ROW[segment]], comgyr[COMGYR_ROW[segment]]
            radius_cm = np.sqrt(mean[3:6] / mean[0])
            np.testing.assert_allclose(radius_cm, de_leva[2:5] / 100 * de_leva[0] / 10, rtol=0.015)


@pytest.mark.parametrize("code", ["5F", "50F", "50M", "95M", "5M", "95F"])
def test_segment_parameters_are_de_levas_proportions(code):
    subject = sf.Subject.percentile(code)
    segments = sf.ShoulderModel(subject).segments()
    for segment in SEGMENTS:
        expected = proportional(subject.sex, segment, subject.mass_kg, subject.stature_m)
        for column, value in expected.items():
            assert segments.loc[segment, column] == pytest.approx(value, rel=1e-9), (segment, column)


def test_the_proportions_agree_with_the_zatsiorsky_regressions_inside_the_male_sample():
    # at the centre of the sample both describe (Zatsiorsky's 100 men, 73.0 kg and 1.741 m), and at the 50th
    # percentile male, the regressions the model used before (docs/subject.md): a reference the proportions are
    # not computed from
    for subject, tolerance in ((sf.Subject(1.741, 73.0, "male"), 0.015), (sf.Subject.percentile("50M"), 0.05)):
        segments = sf.ShoulderModel(subject).segments()
        for segment in SEGMENTS:
            for column, value in regression_parameters("male", segment, subject.mass_kg, subject.stature_m).items():
                assert segments.loc[segment, column] == pytest.approx(value, rel=tolerance), (subject, segment, column)


def working_population_grid(sex: str) -> tuple[np.ndarray, np.ndarray]:
    """Statures from the 1st to the 99th percentile of the sex, and body masses from the lower of BMI 16 and the
    1st percentile of mass for the shortest stature to the higher of BMI 45 and the 99th percentile of mass for
    the tallest (population.md: stature normal, mass a shifted lognormal, correlated through a Gaussian copula)."""
    d = getattr(pop.PopulationModel.default(), sex)
    z1, z99 = stats.norm.ppf([0.01, 0.99])
    low, high = d.stature_mean_m + d.stature_sd_m * z1, d.stature_mean_m + d.stature_sd_m * z99

    def mass_for_stature(z_stature: float, z: float) -> float:
        z_mass = d.correlation * z_stature + math.sqrt(1 - d.correlation**2) * z
        return d.mass_shift_kg + math.exp(d.mass_mu + d.mass_sigma * z_mass)

    lightest = min(mass_for_stature(z1, z1), 16 * low**2)
    heaviest = max(mass_for_stature(z99, z99), 45 * high**2)
    return np.linspace(low, high, 6), np.geomspace(lightest, heaviest, 8)


@pytest.mark.parametrize("sex", ["female", "male"])
def test_segment_parameters_stay_physical_over_the_working_population(sex):
    statures, masses = working_population_grid(sex)
    columns = ["mass_kg", "length_m", "com_m", "inertia_x_kgm2", "inertia_y_kgm2", "inertia_z_kgm2"]
    grid = np.array(
        [
            [sf.ShoulderModel(sf.Subject(float(h), float(m), sex)).segments()[columns].to_numpy() for m in masses]
            for h in statures
        ]
    )  # stature x mass x segment x column
    assert (grid > 0).all()
    inertias = grid[..., 3:]
    assert (np.diff(grid[..., 0], axis=1) > 0).all() and (np.diff(inertias, axis=1) > 0).all()  # heavier
    assert (np.diff(inertias, axis=0) > 0).all() and (np.diff(grid[..., 1:3], axis=0) > 0).all()  # taller
    assert (np.diff(grid[..., 0], axis=0) >= 0).all()  # at one body mass, a taller worker's arm is not lighter
    # transverse inertias (about x and z) between any two workers of the sex: their ratio is that of
    # body mass x stature^2 within 30 %
    size = masses[None, :] * statures[:, None] ** 2
    ratio = inertias[..., [0, 2]].reshape(-1, 3, 2) / size.reshape(-1, 1, 1)
    spread = ratio.max(axis=0) / ratio.min(axis=0)
    assert spread.max() < 1.3
    # the grid spans a factor of 6-7 in body mass x stature^2, so a rule that does not scale so fails the 30 %
    # (the Zatsiorsky regressions: ratios off by 1.7 for men and 4.5 for women on this grid, docs/subject.md)
    assert size.max() / size.min() > 5


def test_centre_of_mass_ratios_follow_clauser_and_lengths_scale_with_stature():
    clauser = pd.read_csv(SEGMENT_DATA / "scaled-mass" / "clauser1969.csv").set_index("Claus")
    small, large = (
        sf.ShoulderModel(sf.Subject(1.6, 70, "male")).segments(),
        sf.ShoulderModel(sf.Subject(1.9, 70, "male")).segments(),
    )
    for segment in ("upper_arm", "forearm"):
        assert small.loc[segment, "com_m"] / small.loc[segment, "length_m"] == pytest.approx(
            clauser.loc[REGRESSION_ROW[segment], "COM"] / 100, rel=1e-12
        )
    # lengths are proportional to stature
    np.testing.assert_allclose(large.length_m / small.length_m, 1.9 / 1.6, rtol=1e-12)
    # de Leva's (1996) mean male upper arm is 281.7 mm at 1741 mm stature
    assert sf.ShoulderModel(sf.Subject(1.741, 73, "male")).segments().loc["upper_arm", "length_m"] == pytest.approx(
        0.2817
    )


def test_segment_masses_grow_with_body_mass():
    light = sf.ShoulderModel(sf.Subject(1.75, 60, "female")).segments()
    heavy = sf.ShoulderModel(sf.Subject(1.75, 90, "female")).segments()
    assert (heavy.mass_kg > light.mass_kg).all()


@pytest.mark.parametrize(
    "stature, mass, expected",
    [
        (17.0, 80.0, "stature = 17 m is outside"),
        (175.0, 80.0, "looks like centimetres"),
        (1.75, -5.0, "mass = -5 kg is outside"),
        (1.75, 1e4, "mass = 10000 kg is outside"),
        (float("nan"), 80.0, "not a finite number"),
    ],
)
def test_impossible_subjects_are_rejected_with_a_clear_message(stature, mass, expected):
    with pytest.raises(sf.InputError, match=expected):
        sf.ShoulderModel(sf.Subject(stature, mass, "male"))


def test_percentiles_and_unknown_codes():
    assert sf.Subject.percentile("95m").stature_m == pytest.approx(1.877)
    with pytest.raises(sf.InputError, match="unknown percentile '99M'"):
        sf.Subject.percentile("99M")
    with pytest.raises(sf.InputError, match="expected 'male' or 'female'"):
        sf.Subject(1.7, 70, "m")
