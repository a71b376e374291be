"""Worker populations: the fit to the SPEC 4.1 percentiles, reproducible sampling, and the capability share
(docs/population.md)."""

import dataclasses
import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats
from support import make_task

import shoulder_fmu as sf
from shoulder_fmu import population as pop
from shoulder_fmu.cli import main
from shoulder_fmu.errors import InputError
from shoulder_fmu.run_summary import MARGIN_TOLERANCE
from shoulder_fmu.subject import PERCENTILES


def test_the_95th_percentile_score_is_scipys():
    assert pop.Z95 == float(stats.norm.ppf(0.95))  # a literal, so that importing the module needs no scipy.stats


def test_the_fitted_distributions_reproduce_the_percentiles():
    table = pop.fit_table()
    mass, stature = table[table.quantity == "mass_kg"], table[table.quantity == "stature_m"]
    np.testing.assert_allclose(mass.fitted, mass.target, rtol=1e-12)  # three parameters through three points
    assert (stature.fitted - stature.target).abs().max() < 0.001  # least squares: within the table's millimetre
    assert len(table) == 12 and set(table.percentile) == {5, 50, 95}


def test_a_large_sample_reproduces_the_percentiles_and_the_stated_spreads():
    model = pop.PopulationModel.default()
    workers = pop.sample_population(100_000, seed=7, model=model)
    table = pop.fit_table(model, workers)
    mass, stature = table[table.quantity == "mass_kg"], table[table.quantity == "stature_m"]
    assert (stature["sample"] - stature.target).abs().max() < 0.002  # m
    assert ((mass["sample"] - mass.target).abs() / mass.target).max() < 0.015
    for sex, dist in (("male", model.male), ("female", model.female)):
        part = workers[workers.sex == sex]
        assert len(part) == 50_000
        z_stature = stats.norm.ppf(stats.rankdata(part.stature_m) / (len(part) + 1))
        z_mass = stats.norm.ppf(stats.rankdata(part.mass_kg) / (len(part) + 1))
        assert np.corrcoef(z_stature, z_mass)[0, 1] == pytest.approx(dist.correlation, abs=0.015)
        strength = part.strength_scale
        assert strength.median() == pytest.approx(dist.strength_median, rel=0.01)
        assert strength.std() / strength.mean() == pytest.approx(pop.STRENGTH_CV, rel=0.03)
    ratio = (
        workers[workers.sex == "female"].strength_scale.median()
        / workers[workers.sex == "male"].strength_scale.median()
    )
    assert ratio == pytest.approx(pop.FEMALE_STRENGTH_RATIO, rel=0.02)


def test_the_stature_mass_correlation_follows_from_bmi_independent_of_stature():
    # simulate H and BMI independent with the fitted stature spread and the BMI spread that gives the mass spread:
    # the correlation of ln H and ln W must be the estimate's
    male = pop.PopulationModel.default().male
    rng = np.random.default_rng(3)
    h = rng.normal(male.stature_mean_m, male.stature_sd_m, 400_000)
    sd_ln_w = math.log(PERCENTILES["95M"][2] / PERCENTILES["5M"][2]) / (2 * pop.Z95)
    sd_ln_bmi = math.sqrt(sd_ln_w**2 - (2 * male.stature_sd_m / male.stature_mean_m) ** 2)
    w = np.exp(rng.normal(0, sd_ln_bmi, h.size)) * h**2
    assert np.corrcoef(np.log(h), np.log(w))[0, 1] == pytest.approx(male.correlation, abs=0.01)


def test_sampling_is_reproducible_with_a_seed():
    a, b, c = (pop.sample_population(50, seed=s) for s in (1, 1, 2))
    pd.testing.assert_frame_equal(a, b)
    assert not np.allclose(a.stature_m, c.stature_m)
    assert list(a.worker[:2]) == ["w01", "w02"] and (a.sex == "female").sum() == 25
    three = pop.sample_population(9, seed=1, model=pop.PopulationModel.default(female_share=1 / 3))
    assert (three.sex == "female").sum() == 3
    with pytest.raises(InputError, match="female_share: 1.5: expected a share between 0 and 1"):
        pop.PopulationModel.default(female_share=1.5)
    with pytest.raises(InputError, match="population: 0: expected a positive number of workers"):
        pop.sample_population(0)


def test_clopper_pearson_intervals():
    assert pop.clopper_pearson(0, 10) == (0.0, pytest.approx(1 - 0.025 ** (1 / 10)))
    assert pop.clopper_pearson(10, 10) == (pytest.approx(0.025 ** (1 / 10)), 1.0)
    low, high = pop.clopper_pearson(5, 10)
    assert low == pytest.approx(0.1871, abs=1e-4) and high == pytest.approx(0.8129, abs=1e-4)  # tabulated values


def lift(load_N: float) -> pd.DataFrame:
    """A slow forward reach to shoulder height holding a load (dynamic effects small)."""
    s = np.linspace(0, 1, 25)
    return make_task(
        25,
        dt=0.04,
        shoulder_plane_of_elevation_deg=80,
        shoulder_elevation_deg=20 + 60 * s,
        elbow_flexion_deg=30,
        hand_force_z_N=-load_N,
    )


def test_the_share_capable_is_monotone_in_the_threshold_and_matches_the_result_tables(tmp_path):
    thresholds = [10, 20, 30, 40, 50, 60, 70, 80, 90, 100, 150]
    result = pop.capability(lift(40), 40, thresholds, seed=5, output=tmp_path / "out", workers=2)
    everyone = result.shares[result.shares.group == "all"].set_index("threshold_pct")
    assert everyone.share.is_monotonic_increasing
    assert everyone.share.iloc[0] < 0.5 < everyone.share.iloc[-1]  # the range of thresholds spans the population
    assert ((everyone.low <= everyone.share) & (everyone.share <= everyone.high)).all()
    # the oracle: each worker's full result table
    from shoulder_fmu.batch import read_results

    tables = read_results(tmp_path / "out")
    activation = tables[[c for c in tables.columns if c.startswith("activation_")]].max(axis=1)
    per_worker = (
        pd.DataFrame(
            {
                "worker": tables.subject,
                "peak": activation,
                "margin_ok": tables.gh_stability_margin >= -MARGIN_TOLERANCE,
                "solved": tables.solver_status == 0,
            }
        )
        .groupby("worker")
        .agg(peak=("peak", "max"), margin_ok=("margin_ok", "all"), solved=("solved", "all"))
    )
    workers = result.workers.set_index("worker")
    ok = workers.status == "ok"
    assert set(per_worker.index) == set(workers.index[ok])
    for t in thresholds:
        expected = (per_worker.peak < t / 100) & per_worker.margin_ok & per_worker.solved
        got = pop.is_capable(workers[ok], t)
        assert (got.loc[expected.index] == expected).all()
        assert everyone.loc[t, "capable"] == expected.sum()
    # women are weaker in the model population (Kritzer et al. 2024): fewer of them are capable, at the threshold
    # that splits the population most evenly
    by = result.shares.set_index(["threshold_pct", "group"]).share
    middle = (everyone.share - 0.5).abs().idxmin()
    assert by[(middle, "female")] < by[(middle, "male")]


def test_a_heavier_load_leaves_fewer_workers_capable():
    workers = pop.sample_population(30, seed=2)
    light = pop.capability(lift(10), workers, 50, workers=2).shares
    heavy = pop.capability(lift(50), workers, 50, workers=2).shares
    assert heavy.set_index("group").share["all"] < light.set_index("group").share["all"]


def test_a_bad_task_is_an_input_error(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("time_s,shoulder_plane_of_elevation_deg,shoulder_elevation_deg\n0,10,200\n")
    with pytest.raises(InputError, match=r"bad.csv, line 2, field shoulder_elevation_deg: 200 deg is outside"):
        pop.capability(bad, 5, 50, seed=1, workers=1)


def test_every_sampled_worker_has_physical_segment_parameters():
    workers = pop.sample_population(100_000, seed=11)
    workers["bmi"] = workers.mass_kg / workers.stature_m**2
    extremes = pd.concat(
        [
            workers.loc[workers[workers.sex == sex][q].agg(["idxmin", "idxmax"])]
            for sex in ("female", "male")
            for q in ("stature_m", "mass_kg", "bmi")
        ]
    )
    assert extremes.bmi.min() < 15 and extremes.bmi.max() > 60 and extremes.stature_m.min() < 1.35
    for w in extremes.itertuples():
        segments = sf.ShoulderModel(sf.Subject(w.stature_m, w.mass_kg, w.sex)).segments()
        assert (segments > 0).all().all(), w


def test_the_workers_the_regressions_refused_are_assessed():
    # five women of `capable --population 1000 --seed 1` the Zatsiorsky regressions gave a non-positive upper-arm
    # inertia (docs/population.md)
    workers = pd.DataFrame(
        {
            "worker": ["w0009", "w0177", "w0235", "w0429", "w0480"],
            "sex": "female",
            "stature_m": [1.4303, 1.5151, 1.3725, 1.5170, 1.4477],
            "mass_kg": [41.52, 43.25, 39.85, 41.56, 45.92],
            "strength_scale": 0.585,
        }
    )
    result = pop.capability(lift(20), workers, 50, workers=1)
    assert (result.workers.status == "ok").all()
    assert result.shares.set_index("group").loc["all", ["workers", "failed"]].tolist() == [5, 0]


def test_a_worker_outside_the_model_is_kept_counted_and_left_out_of_the_share(monkeypatch, tmp_path, capsys):
    # the sampler keeps the draws the core cannot represent: women of median body mass 330 kg
    model = pop.PopulationModel.default(female_share=1.0)
    heavy = dataclasses.replace(model, female=dataclasses.replace(model.female, mass_mu=math.log(300)))
    drawn = pop.sample_population(20, seed=1, model=heavy)
    assert len(drawn) == 20 and (drawn.mass_kg > 300).any() and (drawn.mass_kg <= 300).any()

    sample = pop.sample_population

    def with_a_giant(n, seed=None, model=None):
        workers = sample(n, seed, model)
        workers.loc[0, "mass_kg"] = 320.0  # above the supported 300 kg
        return workers

    monkeypatch.setattr(pop, "sample_population", with_a_giant)
    task = tmp_path / "lift.csv"
    lift(20).to_csv(task, index=False)
    assert (
        main(
            [
                "capable",
                str(task),
                "--population",
                "6",
                "--seed",
                "2",
                "-j",
                "1",
                "--no-progress",
                "-o",
                str(tmp_path / "w.csv"),
            ]
        )
        == 0
    )
    captured = capsys.readouterr()
    assert "of 5 workers capable" in captured.out
    assert (
        "note: 1 worker(s) left out" in captured.err and "mass = 320 kg is outside the supported range" in captured.err
    )
    workers = pd.read_csv(tmp_path / "w.csv")
    assert len(workers) == 6 and (workers.status != "ok").sum() == 1


def test_capable_and_population_commands(tmp_path, capsys):
    task = tmp_path / "lift.csv"
    lift(30).to_csv(task, index=False)
    args = [
        "capable",
        str(task),
        "--population",
        "24",
        "--threshold",
        "50",
        "--threshold",
        "80",
        "--seed",
        "3",
        "-j",
        "2",
        "--no-progress",
    ]
    assert main(args + ["-o", str(tmp_path / "a.csv")]) == 0
    out = capsys.readouterr().out
    assert "24 workers (12 female, 12 male), seed 3" in out
    assert "below 50 % of capacity:" in out and "below 80 % of capacity:" in out and "CI, Clopper-Pearson" in out
    assert main(args + ["-o", str(tmp_path / "b.csv")]) == 0
    a, b = pd.read_csv(tmp_path / "a.csv"), pd.read_csv(tmp_path / "b.csv")
    columns = ["worker", "sex", "stature_m", "mass_kg", "strength_scale", "peak_activation", "peak_muscle"]
    pd.testing.assert_frame_equal(a[columns], b[columns])  # the same seed, the same workers and results

    capsys.readouterr()
    assert main(["population", "-n", "2000", "--seed", "1", "-o", str(tmp_path / "workers.csv")]) == 0
    out = capsys.readouterr().out
    assert "2000 workers (1000 female), seed 1" in out and "target" in out and "fitted" in out and "sample" in out
    workers = pd.read_csv(tmp_path / "workers.csv")
    assert list(workers.columns) == ["subject", "sex", "stature_m", "mass_kg", "strength_scale"]
    from shoulder_fmu.batch import read_subjects_csv

    runs = read_subjects_csv(tmp_path / "workers.csv")  # the table batch --subjects-csv reads
    assert (
        len(runs) == 2000
        and runs[0].id == "w0001"
        and runs[0].strength_scale == pytest.approx(workers.strength_scale[0])
    )
