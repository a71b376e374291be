"""Worker populations and population capability (SPEC 5 "Scale"; docs/population.md).

A population is sampled per sex from stated distributions fitted to the 3DSSPP percentiles of SPEC 4.1: stature
normal, body mass three-parameter lognormal (exact at the 5th, 50th and 95th percentiles), the two correlated
through a Gaussian copula, and a lognormal strength scale. Every worker is run through the batch machinery
(``shoulder_fmu.batch``); a worker is *capable* when at every frame every muscle stays below the chosen
%-of-capacity and the GH force stays inside the stability cone — the shoulder counterpart of 3DSSPP's
"percent capable".

    >>> from shoulder_fmu.population import capability, sample_population
    >>> workers = sample_population(1000, seed=1)
    >>> result = capability(task, 1000, [50, 70], seed=1)
    >>> result.shares       # share capable and its confidence interval per threshold, overall and per sex
"""

from __future__ import annotations

import dataclasses
import math
import pathlib
from collections.abc import Sequence

import numpy as np
import pandas as pd

from shoulder_fmu.batch import SubjectRun, TaskSpec, run_batch
from shoulder_fmu.errors import InputError
from shoulder_fmu.model import Options
from shoulder_fmu.run_summary import MARGIN_TOLERANCE
from shoulder_fmu.subject import PERCENTILES, Subject

#: Standard normal score of the 95th percentile, scipy.stats.norm.ppf(0.95), as a literal: importing scipy.stats
#: (0.6-1.5 s) would otherwise be paid by every CLI command, whose parser shows this module's defaults.
Z95 = 1.6448536269514722


def fit_normal(p5: float, p50: float, p95: float) -> tuple[float, float]:
    """Least-squares normal (mean, sd) through three percentiles (z = -1.645, 0, 1.645)."""
    return (p5 + p50 + p95) / 3.0, (p95 - p5) / (2.0 * Z95)


def fit_shifted_lognormal(p5: float, p50: float, p95: float) -> tuple[float, float, float]:
    """The three-parameter lognormal X = shift + exp(mu + sigma Z) through three right-skewed percentiles, exactly:
    (p50 - shift)^2 = (p95 - shift)(p5 - shift)."""
    skew = p95 + p5 - 2.0 * p50
    if skew <= 0:
        raise InputError(
            f"percentiles {p5}, {p50}, {p95} are not right-skewed: a shifted lognormal does not fit", field="mass"
        )
    shift = (p95 * p5 - p50 * p50) / skew
    mu = math.log(p50 - shift)
    sigma = math.log((p95 - shift) / (p50 - shift)) / Z95
    return shift, mu, sigma


@dataclasses.dataclass(frozen=True)
class SexDistribution:
    """The distributions of one sex. Stature normal (m); mass = shift + exp(mu + sigma z) (kg); ``correlation``
    between the normal scores of stature and mass; strength scale lognormal with ``strength_median`` and
    ``strength_sigma`` (of its logarithm)."""

    stature_mean_m: float
    stature_sd_m: float
    mass_shift_kg: float
    mass_mu: float
    mass_sigma: float
    correlation: float
    strength_median: float
    strength_sigma: float

    def stature_quantile(self, p: float) -> float:
        from scipy import stats

        return self.stature_mean_m + self.stature_sd_m * float(stats.norm.ppf(p / 100.0))

    def mass_quantile(self, p: float) -> float:
        from scipy import stats

        return self.mass_shift_kg + math.exp(self.mass_mu + self.mass_sigma * float(stats.norm.ppf(p / 100.0)))


#: Female strength relative to male: Kritzer, Lang, Holmes & Cudlip (2024), "Sex differences in strength at the
#: shoulder: a systematic review", PeerJ 12:e16968 (63 studies): scaption 55-62 % of male strength (the most
#: consistent movement group); the midpoint.
FEMALE_STRENGTH_RATIO = 0.585
#: ESTIMATE: within-sex coefficient of variation of shoulder strength, a round value for the spread of isometric
#: strength among healthy adults of one sex; not fitted to a data set (override: strength_cv).
STRENGTH_CV = 0.25


def bmi_independent_correlation(stature: tuple[float, float], mass_percentiles: tuple[float, float, float]) -> float:
    """ESTIMATE of the stature-mass correlation: if body mass index is independent of stature (the property for
    which Keys et al. 1972 chose W/H^2), ln W = ln BMI + 2 ln H and corr(ln H, ln W) = 2 sd(ln H) / sd(ln W),
    with sd(ln H) = sd/mean of stature and sd(ln W) from the 5th-95th percentile spread of ln W."""
    mean, sd = stature
    p5, _, p95 = mass_percentiles
    return 2.0 * (sd / mean) / (math.log(p95 / p5) / (2.0 * Z95))


def fitted_distribution(
    sex: str, strength_median: float | None = None, strength_cv: float = STRENGTH_CV
) -> SexDistribution:
    """The distribution of one sex fitted to the SPEC 4.1 percentiles (5th, 50th, 95th)."""
    letter = "M" if sex == "male" else "F"
    statures = [PERCENTILES[f"{p}{letter}"][1] for p in (5, 50, 95)]
    masses = [PERCENTILES[f"{p}{letter}"][2] for p in (5, 50, 95)]
    mean, sd = fit_normal(*statures)
    shift, mu, sigma = fit_shifted_lognormal(*masses)
    if strength_median is None:
        strength_median = 1.0 if sex == "male" else FEMALE_STRENGTH_RATIO
    if not 0 <= strength_cv < 2:
        raise InputError(f"{strength_cv:g}: expected a coefficient of variation in [0, 2)", field="strength_cv")
    return SexDistribution(
        mean,
        sd,
        shift,
        mu,
        sigma,
        bmi_independent_correlation((mean, sd), tuple(masses)),
        strength_median,
        math.sqrt(math.log1p(strength_cv**2)),
    )


@dataclasses.dataclass(frozen=True)
class PopulationModel:
    """A two-sex worker population: the distribution of each sex and the female share."""

    male: SexDistribution
    female: SexDistribution
    female_share: float = 0.5

    @classmethod
    def default(
        cls,
        female_share: float = 0.5,
        strength_cv: float = STRENGTH_CV,
        female_strength_ratio: float = FEMALE_STRENGTH_RATIO,
    ) -> PopulationModel:
        if not 0 <= female_share <= 1:
            raise InputError(f"{female_share:g}: expected a share between 0 and 1", field="female_share")
        if not 0 < female_strength_ratio <= 10:
            raise InputError(f"{female_strength_ratio:g}: expected a positive ratio", field="female_strength_ratio")
        return cls(
            fitted_distribution("male", 1.0, strength_cv),
            fitted_distribution("female", female_strength_ratio, strength_cv),
            female_share,
        )


def _sample_sex(d: SexDistribution, n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, 3) stature, mass, strength scale. Every draw is kept: one the core cannot represent (outside stature
    1.0-2.5 m, mass 20-300 kg or strength scale 0.001-10; for the default population a woman above 300 kg, about
    2 in a million) fails in the batch with its error and is counted, not replaced by a more typical worker."""
    z = rng.standard_normal((n, 3))
    z_mass = d.correlation * z[:, 0] + math.sqrt(1 - d.correlation**2) * z[:, 1]
    stature = d.stature_mean_m + d.stature_sd_m * z[:, 0]
    mass = d.mass_shift_kg + np.exp(d.mass_mu + d.mass_sigma * z_mass)
    strength = d.strength_median * np.exp(d.strength_sigma * z[:, 2])
    return np.column_stack([stature, mass, strength])


def sample_population(n: int, seed: int | None = None, model: PopulationModel | None = None) -> pd.DataFrame:
    """``n`` workers: ``worker`` (id), ``sex``, ``stature_m``, ``mass_kg``, ``strength_scale``. The number of women is
    round(n x female share) (a stratified sample); the same seed gives the same population."""
    if not isinstance(n, (int, np.integer)) or n < 1:
        raise InputError(f"{n!r}: expected a positive number of workers", field="population")
    model = model or PopulationModel.default()
    rng = np.random.default_rng(seed)
    n_female = int(round(n * model.female_share))
    parts = []
    for sex, count, dist in (("female", n_female, model.female), ("male", n - n_female, model.male)):
        if count:
            values = _sample_sex(dist, count, rng)
            parts.append(
                pd.DataFrame(
                    {"sex": sex, "stature_m": values[:, 0], "mass_kg": values[:, 1], "strength_scale": values[:, 2]}
                )
            )
    table = pd.concat(parts, ignore_index=True)
    width = len(str(n))
    table.insert(0, "worker", [f"w{i + 1:0{width}d}" for i in range(n)])
    return table


def fit_table(model: PopulationModel | None = None, sample: pd.DataFrame | None = None) -> pd.DataFrame:
    """The SPEC 4.1 percentiles (target), the fitted distribution's (fitted) and, given a sample, its empirical ones."""
    model = model or PopulationModel.default()
    rows = []
    for sex, dist in (("male", model.male), ("female", model.female)):
        letter = sex[0].upper()
        for p in (5, 50, 95):
            _, stature, mass = PERCENTILES[f"{p}{letter}"]
            for quantity, target, fitted in (
                ("stature_m", stature, dist.stature_quantile(p)),
                ("mass_kg", mass, dist.mass_quantile(p)),
            ):
                row = {"sex": sex, "quantity": quantity, "percentile": p, "target": target, "fitted": fitted}
                if sample is not None:
                    values = sample.loc[sample.sex == sex, quantity]
                    row["sample"] = float(np.percentile(values, p)) if len(values) else math.nan
                rows.append(row)
    return pd.DataFrame(rows)


def subject_runs(workers: pd.DataFrame) -> list[SubjectRun]:
    """The batch's subjects of a sampled population."""
    return [
        SubjectRun(
            w.worker, Subject(float(w.stature_m), float(w.mass_kg), w.sex, name=w.worker), float(w.strength_scale)
        )
        for w in workers.itertuples()
    ]


# --------------------------------------------------------------------------------------------------- capability


def clopper_pearson(k: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Exact (Clopper-Pearson) two-sided confidence interval of a binomial share k/n."""
    if n == 0:
        return math.nan, math.nan
    from scipy import stats

    alpha = 1.0 - confidence
    low = 0.0 if k == 0 else float(stats.beta.ppf(alpha / 2, k, n - k + 1))
    high = 1.0 if k == n else float(stats.beta.ppf(1 - alpha / 2, k + 1, n - k))
    return low, high


def is_capable(workers: pd.DataFrame, threshold_pct: float) -> pd.Series:
    """Per worker (rows of a batch index): every muscle below ``threshold_pct`` % of capacity at every frame,
    GH force inside the stability cone at every frame (margin >= -MARGIN_TOLERANCE), every frame solved."""
    return (
        (workers.status == "ok")
        & (workers.peak_activation < threshold_pct / 100.0)
        & (workers.min_stability_margin >= -MARGIN_TOLERANCE)
        & (workers.unsolved_frames == 0)
    )


def shares(workers: pd.DataFrame, thresholds_pct: Sequence[float], confidence: float = 0.95) -> pd.DataFrame:
    """Share capable with its Clopper-Pearson interval per threshold, for all workers and per sex (failed runs
    are left out and counted in ``failed``)."""
    rows = []
    for threshold in thresholds_pct:
        for group, part in [("all", workers)] + [(s, workers[workers.sex == s]) for s in ("female", "male")]:
            assessed = part[part.status == "ok"]
            if group != "all" and len(part) == 0:
                continue
            k, n = int(is_capable(assessed, threshold).sum()), len(assessed)
            low, high = clopper_pearson(k, n, confidence)
            rows.append(
                {
                    "threshold_pct": float(threshold),
                    "group": group,
                    "workers": n,
                    "capable": k,
                    "share": k / n if n else math.nan,
                    "low": low,
                    "high": high,
                    "over_threshold": int((assessed.peak_activation >= threshold / 100.0).sum()),
                    "outside_cone": int((assessed.min_stability_margin < -MARGIN_TOLERANCE).sum()),
                    "unsolved": int((assessed.unsolved_frames > 0).sum()),
                    "failed": len(part) - n,
                }
            )
    return pd.DataFrame(rows)


@dataclasses.dataclass
class CapabilityResult:
    """``workers``: one row per worker (its sample values and its batch summary: peak activation and muscle,
    minimum stability margin, ...); ``shares``: per threshold and group (all, female, male)."""

    workers: pd.DataFrame
    shares: pd.DataFrame
    confidence: float
    seed: int | None
    model: PopulationModel


def capability(
    task: pd.DataFrame | str | pathlib.Path,
    population: int | pd.DataFrame = 1000,
    thresholds_pct: float | Sequence[float] = 50.0,
    seed: int | None = None,
    options: Options | None = None,
    model: PopulationModel | None = None,
    confidence: float = 0.95,
    *,
    output: str | pathlib.Path | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    client=None,
    progress: bool = False,
    format: str | None = None,
    side: str | None = None,
    mapping=None,
    connect_timeout_s: float = 30.0,
) -> CapabilityResult:
    """Sample ``population`` workers (or take a table of ``sample_population``'s columns), run ``task`` (a task
    table or file) for each through ``run_batch`` and return the share capable per threshold (% of capacity).

    ``output``: a batch folder for the per-worker result tables (resumable); without it only the summaries come
    back from the workers. Raises InputError when the task itself is bad (every worker fails with its error).
    """
    if not 0 < confidence < 1:
        raise InputError(f"{confidence:g}: expected a confidence level between 0 and 1", field="confidence")
    thresholds = [float(thresholds_pct)] if np.isscalar(thresholds_pct) else [float(t) for t in thresholds_pct]
    if not thresholds or any(not (0 < t <= 1000) for t in thresholds):
        raise InputError(f"{thresholds}: expected thresholds in % of capacity, above 0", field="threshold")
    model = model or PopulationModel.default()
    sample = population if isinstance(population, pd.DataFrame) else sample_population(population, seed, model)
    if isinstance(task, pd.DataFrame):
        spec = TaskSpec("task", table=task)
    else:
        path = pathlib.Path(task)
        spec = TaskSpec(path.name, path=path, format=format, side=side, mapping=mapping)
    result = run_batch(
        [spec],
        subject_runs(sample),
        options,
        output,
        workers=workers,
        scheduler=scheduler,
        client=client,
        keep_tables=False,
        progress=progress,
        connect_timeout_s=connect_timeout_s,
    )
    index = result.index
    if (index.status != "ok").all():
        raise InputError(index.error.iloc[0])  # the task's own error line (file, line, field)
    table = sample.merge(
        index.drop(columns=["sex", "stature_m", "mass_kg", "strength_scale"]).rename(columns={"subject": "worker"}),
        on="worker",
    )
    return CapabilityResult(table, shares(table, thresholds, confidence), confidence, seed, model)
