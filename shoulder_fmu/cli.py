"""The ``shoulder-fmu`` command line. Errors give one line on stderr; the exit code follows the error's type: 2 for
bad input (InputError), 1 for any other failure (``exit_code``)."""

from __future__ import annotations

import argparse
import pathlib
import sys
import warnings
from collections.abc import Iterable, Iterator

import pandas as pd

from shoulder_fmu._native import SIDES
from shoulder_fmu.errors import BatchError, BatchWarning, InputError, InputWarning
from shoulder_fmu.model import SOLVERS, Options
from shoulder_fmu.progress import Progress
from shoulder_fmu.subject import PERCENTILES, SEXES, Subject
from shoulder_fmu.writers import TableWriter, write_table

EXIT_OK, EXIT_FAILURE, EXIT_BAD_INPUT = 0, 1, 2
#: The model options' defaults (the core's, shoulder_fmu.model.Options).
DEFAULTS = Options()


def exit_code(error: type[BaseException]) -> int:
    """The exit code of an error of this type: 2 for bad input, 1 for the others (a batch that could not run, a
    run lost with its worker, an error in shoulder-fmu itself)."""
    return EXIT_BAD_INPUT if issubclass(error, InputError) else EXIT_FAILURE


def _add_subject_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("subject (a percentile, or stature, mass and sex)")
    g.add_argument("--subject", metavar="CODE", help=f"3DSSPP percentile: {', '.join(PERCENTILES)} (default 50M)")
    g.add_argument("--stature-m", type=float, metavar="M", help="stature in metres")
    g.add_argument("--mass-kg", type=float, metavar="KG", help="body mass in kilograms")
    g.add_argument("--sex", choices=SEXES, help="sex, for the body segment proportions (default male)")


def _subject(args) -> Subject:
    explicit = args.stature_m is not None or args.mass_kg is not None
    if args.subject and explicit:
        raise InputError("give either --subject or --stature-m/--mass-kg, not both", field="subject")
    if explicit:
        if args.stature_m is None or args.mass_kg is None:
            raise InputError("--stature-m and --mass-kg go together", field="subject")
        return Subject(args.stature_m, args.mass_kg, args.sex or "male")
    return Subject.percentile(args.subject or "50M")


def _add_model_options(p: argparse.ArgumentParser):
    """The model options in their own group, returned for a command's extra model options."""
    g = p.add_argument_group("model")
    g.add_argument("--side", choices=SIDES, help="arm to analyse (default: the task's side column, else right)")
    g.add_argument("--static", action="store_true", help="leave out the inertial terms")
    g.add_argument(
        "--specific-tension",
        type=float,
        default=DEFAULTS.specific_tension_N_per_cm2,
        metavar="N_PER_CM2",
        help=f"muscle specific tension in N/cm^2 (default {DEFAULTS.specific_tension_N_per_cm2:g}, as in "
        "Dickerson, Chaffin & Hughes 2007)",
    )
    g.add_argument(
        "--stability-multiplier",
        type=float,
        default=DEFAULTS.stability_multiplier,
        metavar="THETA",
        help=f"multiplier of the glenoid dislocation ratios (default {DEFAULTS.stability_multiplier:g})",
    )
    g.add_argument(
        "--filter-cutoff",
        type=float,
        default=DEFAULTS.filter_cutoff_hz,
        metavar="HZ",
        help=f"low-pass cut-off for recorded motions in Hz (default {DEFAULTS.filter_cutoff_hz:g}, as in "
        "Dickerson, Chaffin & Hughes 2007; 0: no filter)",
    )
    g.add_argument(
        "--solver",
        choices=SOLVERS,
        default=DEFAULTS.solver,
        help="load-sharing solver: the native interior-point method (default) or a Python reference "
        "backend on the same problem (osqp, cvxpy; much slower)",
    )
    return g


def _options(args, side_default: str | None = None):
    from shoulder_fmu.model import Options

    return Options(
        side=args.side or side_default or "right",
        dynamics=not args.static,
        specific_tension_N_per_cm2=args.specific_tension,
        stability_multiplier=args.stability_multiplier,
        filter_cutoff_hz=args.filter_cutoff,
        solver=args.solver,
    )


def _write_parts(parts, path: pathlib.Path, frames: int, label: str) -> TableWriter:
    """Write table parts as they come (shoulder_fmu.writers), with a progress bar on a terminal when there are
    more frames than a part. When an error (or Ctrl-C) stops it, the frames written so far are kept in a partial
    file and a note says where."""
    from shoulder_fmu.task import PART_ROWS

    bar = Progress(frames, label, enabled=sys.stderr.isatty() and frames > PART_ROWS, unit="frames")
    out = TableWriter(path)
    try:
        with out:
            for part in parts:
                out.write(part)
                bar.update(len(part))
        bar.finish()
    finally:
        bar.stop()
        if out.kept:
            print(
                f"shoulder-fmu: note: the {out.rows:,} frames done before it stopped are in {out.kept}", file=sys.stderr
            )
    return out


class _PassBars:
    """Progress bars, on a terminal, of the passes a command makes over a long table (more frames than a part), one
    at a time: a pass read beside another (the task's times beside the results) shows no bar of its own."""

    def __init__(self, frames: int):
        from shoulder_fmu.task import PART_ROWS

        self.frames, self.enabled, self.busy = frames, sys.stderr.isatty() and frames > PART_ROWS, False
        self.shown: dict[str, int] = {}  # passes shown, by label

    def over(self, parts: Iterable[pd.DataFrame], label: str) -> Iterator[pd.DataFrame]:
        """``parts``, one pass, shown as '``label``, pass K' (K counts the passes shown with that label)."""
        if self.busy or not self.enabled:
            yield from parts
            return
        self.busy = True
        self.shown[label] = self.shown.get(label, 0) + 1
        bar = Progress(self.frames, f"{label}, pass {self.shown[label]}", unit="frames")
        try:
            for part in parts:
                yield part
                bar.update(len(part))
            bar.finish()
        finally:
            bar.stop()
            self.busy = False

    def each(self, read, label: str):
        """``read`` (columns -> a table's parts, anew at each call) with every pass shown."""
        return lambda columns: self.over(read(columns), label)


def _add_input_options(p: argparse.ArgumentParser) -> None:
    from shoulder_fmu.formats import FORMATS

    g = p.add_argument_group("input")
    g.add_argument("--format", choices=FORMATS, help="input format (default: detected from the content)")
    g.add_argument(
        "--mapping",
        type=pathlib.Path,
        metavar="FILE",
        help="joint mapping for Jack/Process Simulate, BVH and OpenSim coordinates (docs/adapters.md)",
    )
    g.add_argument(
        "--subject-prefix",
        metavar="NAME",
        help="the subject of a marker file whose labels are prefixed by subject (Derrick for Derrick:RSHO; "
        "default: the only one)",
    )
    g.add_argument(
        "--ignore-extra-columns",
        action="store_true",
        help="leave out table columns that are not task columns (by default they are an error: a "
        "misspelt load column must not be dropped silently)",
    )


def _read_input(args, path: pathlib.Path | None = None, parts: bool = False):
    """The task file (``path``, default ``args.task``) of any format, whole or (``parts``) a part at a time; its
    notes (assumptions made in converting it) go to stderr."""
    from shoulder_fmu.formats import open_task, read_task_any

    read = (open_task if parts else read_task_any)(
        path or args.task,
        args.format,
        args.side,
        args.mapping,
        ignore_extra_columns=args.ignore_extra_columns,
        subject_prefix=args.subject_prefix,
    )
    for note in read.notes:
        print(f"shoulder-fmu: note: {note}", file=sys.stderr)
    return read


def _subject_for(args, read, source) -> Subject:
    """The subject of the options, else the one the file names, else 50M. A file of several tasks with their own
    subjects (several 3DSSPP ANT records) needs the subject given, or the batch command."""
    given = args.subject or args.stature_m is not None or args.mass_kg is not None
    if read.tasks and not given:
        raise InputError(
            f"the file holds {len(read.tasks)} tasks with their own subjects "
            f"({', '.join(t.name for t in read.tasks)}): run `shoulder-fmu batch {source} -o DIR` to "
            "analyse each with its subject, or give one subject for all (--subject)",
            source=str(source),
        )
    return _subject(args) if given or read.subject is None else read.subject


def cmd_analyze(args) -> int:
    from shoulder_fmu.analysis import analyze_chunks
    from shoulder_fmu.run_summary import RunSummary

    read = _read_input(args, parts=True)
    subject = _subject_for(args, read, args.task)
    summary = None

    def summarised(results):
        nonlocal summary
        for part in results:
            summary = RunSummary.adding(summary, part)
            yield part

    results = analyze_chunks(
        read, subject, _options(args), str(args.task), read.header_lines, args.ignore_extra_columns
    )
    out = _write_parts(summarised(results), args.output, read.frames, "analyze")
    print(f"wrote {out.rows} frame{'s' * (out.rows != 1)} x {out.columns} columns to {args.output} ({subject.label})")
    _print_summary(summary)
    return EXIT_OK


def _print_summary(summary) -> None:
    """A run's summary on stdout, indented under the line that names the output; its warnings on stderr."""
    for line in summary.lines():
        print(f"  {line}")
    for line in summary.warnings():
        print(f"shoulder-fmu: warning: {line}", file=sys.stderr)


def cmd_convert(args) -> int:
    suffix = args.output.suffix.lower()
    if suffix in (".txt", ".bvh"):
        read = _read_input(args)
        if suffix == ".txt":
            from shoulder_fmu.adapters.threedsspp import write_batch

            write_batch(read.task, args.output, _subject_for(args, read, args.task), units=args.units)
        else:
            from shoulder_fmu.adapters.jack import write_bvh_task

            write_bvh_task(read.task, args.output, _subject_for(args, read, args.task))
        print(f"wrote {len(read.task)} frames to {args.output}")
        return EXIT_OK
    from shoulder_fmu.task import validate_chunks

    read = _read_input(args, parts=True)
    parts = validate_chunks(read, str(args.task), read.header_lines, args.ignore_extra_columns)
    out = _write_parts(parts, args.output, read.frames, "convert")
    print(f"wrote {out.rows} frames to {args.output}")
    return EXIT_OK


def cmd_subject(args) -> int:
    from shoulder_fmu.model import ShoulderModel

    subjects = [Subject.percentile(c) for c in args.codes] if args.codes else [_subject(args)]
    for subject in subjects:
        print(f"{subject.label}")
        print(ShoulderModel(subject).segments().to_string(float_format=lambda v: f"{v:.4g}"))
    return EXIT_OK


def cmd_example(args) -> int:
    from shoulder_fmu.analysis import analyze
    from shoulder_fmu.posture import load_holding_task

    subject = Subject.percentile("50M")
    task = load_holding_task(subject)
    result = analyze(task, subject)
    out = pathlib.Path(args.output_dir)
    out.mkdir(parents=True, exist_ok=True)
    write_table(task, out / "load_holding_task.csv")
    write_table(result, out / "load_holding_results.csv")
    summary = pd.DataFrame(
        {
            "hand load (N)": -task["hand_force_z_N"],
            "shoulder Mx (N m)": result["shoulder_moment_x_Nm"],
            "shoulder My (N m)": result["shoulder_moment_y_Nm"],
            "shoulder Mz (N m)": result["shoulder_moment_z_Nm"],
            "elbow Mx (N m)": result["elbow_moment_x_Nm"],
            "GH force (N)": result["gh_force_N"],
            "stability margin": result["gh_stability_margin"],
            "capacity exceeded": result["capacity_exceeded"].astype(int),
        }
    )
    print(
        f"Load holding task (Dickerson, Chaffin & Hughes 2007, §2.5.1), {subject.label}: hand 23.5 cm forward, 110 cm up, 20 cm right"
    )
    print(
        f"posture: plane {task.shoulder_plane_of_elevation_deg[0]:.1f} deg, elevation {task.shoulder_elevation_deg[0]:.1f} deg, "
        f"axial {task.shoulder_axial_rotation_deg[0]:.1f} deg, elbow {task.elbow_flexion_deg[0]:.1f} deg"
    )
    print(summary.to_string(index=False, float_format=lambda v: f"{v:8.2f}"))
    forces = result[[c for c in result.columns if c.startswith("muscle_")]]
    strongest = forces.max().sort_values(ascending=False).index[:8]
    muscles = forces[strongest].T
    muscles.index = [c.removeprefix("muscle_").removesuffix("_N") for c in strongest]
    muscles.columns = [f"{-f:.0f} N" for f in task["hand_force_z_N"]]
    print("muscle forces (N) of the eight most loaded elements, by hand load:")
    print(muscles.to_string(float_format=lambda v: f"{v:7.1f}"))

    from shoulder_fmu.fmu import FMUBuildError, build_fmu, simulate_task

    fmu = out / "ShoulderModel.fmu"
    try:
        build_fmu(fmu)
    except FMUBuildError as exc:
        print(f"shoulder-fmu: error: {exc}", file=sys.stderr)
        return EXIT_FAILURE
    cosimulated = simulate_task(fmu, task, subject)
    write_table(cosimulated, out / "load_holding_fmu_results.csv")
    difference = (cosimulated - result).abs().to_numpy().max()
    print(
        f"FMU {fmu}: the same task co-simulated through it with fmpy; largest difference from the Python API "
        f"{difference:.1e} (units of each column)"
    )

    from shoulder_fmu.model import Options
    from shoulder_fmu.render import OffscreenUnavailable
    from shoulder_fmu.report import ReportInfo, build_report

    try:
        pdf = build_report(
            task,
            result,
            subject,
            Options(),
            out / "load_holding_report.pdf",
            ReportInfo(task_name="load holding, 0-100 N"),
            png_path=out / "load_holding_report.png",
        )
    except OffscreenUnavailable as exc:
        print(f"shoulder-fmu: error: {exc}", file=sys.stderr)
        return EXIT_FAILURE
    print(f"job report {pdf} (picture of the critical frame: {pdf.with_suffix('.png')})")
    print(f"tables written to {out}/")
    return EXIT_OK


def _size(text: str) -> tuple[int, int]:
    try:
        width, height = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise InputError(f"{text!r}: expected WIDTHxHEIGHT in pixels, e.g. 800x600", field="--size") from None
    return width, height


def cmd_report(args) -> int:
    import dataclasses
    import tempfile

    from shoulder_fmu.analysis import analyze_chunks
    from shoulder_fmu.render import OffscreenUnavailable, write_png
    from shoulder_fmu.report import (
        PICTURE_SIZE,
        RESULT_COLUMNS,
        ReportInfo,
        Thresholds,
        build_report,
        pick_frames,
        picture_caption,
        render_frame,
    )
    from shoulder_fmu.report.result import open_result, summarise
    from shoulder_fmu.report.task_table import spool
    from shoulder_fmu.task import validate_chunks
    from shoulder_fmu.writers import TableWriter

    result = open_result(args.input, RESULT_COLUMNS)
    if result is not None and args.task is None:
        raise InputError(
            "a result table has no posture to draw: give its task with --task TASK", source=str(args.input)
        )
    task_path = args.task if result is not None else args.input
    read = _read_input(args, task_path, parts=True)
    subject = _subject_for(args, read, task_path)
    output = args.output or pathlib.Path("renders") / f"{args.input.stem}.pdf"
    views = [v.strip() for v in args.views.split(",") if v.strip()]
    thresholds = Thresholds(args.peak_caution, args.peak_high, args.median_caution, args.median_high)
    scratch = tempfile.TemporaryDirectory(prefix="shoulder-fmu-report-")
    try:
        # the task validated a part at a time and kept in a scratch file, read in parts as often as needed; on a
        # terminal every pass over a long task or result shows its progress
        bars = _PassBars(read.frames)
        shown = bars.over(read, "report: the task")
        parts = validate_chunks(shown, str(task_path), read.header_lines, args.ignore_extra_columns)
        task = spool(parts, pathlib.Path(scratch.name) / "task.arrow", str(task_path))
        task = dataclasses.replace(task, read=bars.each(task.read, "report: the task"))
        options = _options(args, task.survey.side)
        if result is None:  # analysed a part at a time, the report's columns kept in a file read in parts
            with TableWriter(pathlib.Path(scratch.name) / "result.parquet") as table:
                parts = (part for _, part in task.parts())
                for part in analyze_chunks(parts, subject, options, source=str(args.input)):
                    table.write(part[RESULT_COLUMNS])
            result = dataclasses.replace(open_result(table.path, RESULT_COLUMNS), source=str(args.input))
        result = dataclasses.replace(result, read=bars.each(result.read, "report: the results"))
        if output.suffix.lower() == ".png":
            stats = summarise(result, task, task.survey.axis(), args.critical, args.frame)
            axis, frames = pick_frames(task, stats, options)
            caption = picture_caption(stats, axis, args.frame is not None)
            write_png(
                output,
                render_frame(frames, stats, subject, options, views, _size(args.size or "800x600"), caption=caption),
            )
            print(f"wrote {output} ({caption})")
            return EXIT_OK
        info = ReportInfo(
            task_name=args.name or args.input.stem,
            analyst=args.analyst,
            company=args.company,
            comments=args.comments,
            work_period_h=args.work_period_h,
        )
        png = output.with_suffix(".png") if args.png else None
        picture = _size(args.size) if args.size else PICTURE_SIZE
        build_report(
            task,
            result,
            subject,
            options,
            output,
            info,
            thresholds,
            views,
            png_path=png,
            picture_size=picture,
            frame=args.frame,
            critical=args.critical,
            source=str(args.input),
        )
    except OffscreenUnavailable as exc:
        print(f"shoulder-fmu: error: {exc}", file=sys.stderr)
        return EXIT_FAILURE
    finally:
        scratch.cleanup()
    print(f"wrote {output}" + (f" and {png}" if png else "") + f" ({task.frames} frames, {subject.label})")
    return EXIT_OK


def cmd_reproduce(args) -> int:
    from shoulder_fmu import studies

    done = studies.reproduce(
        args.output_dir, args.study or None, figures=not args.no_figures, log=lambda message: print(message, flush=True)
    )
    verdicts = [f.verdict for f in done.findings]
    print(
        f"{verdicts.count('agrees')} of {len(verdicts)} findings agree with the paper, {verdicts.count('partly')} "
        f"partly, {verdicts.count('differs')} differ; write-up {done.files['writeup'][0]}, tables and figures in "
        f"{done.output_dir}/"
    )
    return EXIT_OK


def cmd_validate(args) -> int:
    from shoulder_fmu import validation

    repo = args.repo.resolve()
    for folder in (validation.IK_FOLDER, validation.REFERENCE_FOLDER):
        if not (repo / "data" / folder).is_dir():
            raise InputError(
                f"folder not found: expected the measured trials and reference activations of the "
                f"repository's data/ ({validation.IK_FOLDER}, {validation.REFERENCE_FOLDER})",
                source=str(repo / "data" / folder),
            )
    done = validation.validate(repo, figures=not args.no_figures, log=lambda message: print(message, flush=True))
    for name, group in done.targets.items():
        print(f"targets, {name}: {sum(t.met for t in group)} of {len(group)} met")
    print(f"wrote {done.document}" + (f" and {len(done.figures)} figures" if done.figures else ""))
    return EXIT_OK


def cmd_build_fmu(args) -> int:
    from shoulder_fmu.fmu import FMUBuildError, build_fmu

    try:
        fmu = build_fmu(args.output, cross=not args.host_only)
    except FMUBuildError as exc:
        print(f"shoulder-fmu: error: {exc}", file=sys.stderr)
        return EXIT_FAILURE
    print(f"wrote {fmu}")
    return EXIT_OK


def _add_run_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("running (docs/batch.md)")
    g.add_argument(
        "-j", "--workers", type=int, metavar="N", help="local worker processes (default: the machine's cores)"
    )
    g.add_argument(
        "--scheduler",
        metavar="tcp://HOST:PORT",
        help="run on this Dask distributed scheduler instead; its workers need the same shoulder-fmu version",
    )
    g.add_argument(
        "--connect-timeout",
        type=float,
        default=30.0,
        metavar="S",
        help="seconds to wait for the scheduler (default 30)",
    )
    g.add_argument("--no-progress", action="store_true", help="no progress display on stderr")


def _check_workers(args) -> None:
    if args.workers is not None and args.workers < 1:
        raise InputError(f"{args.workers}: expected at least 1 worker process", field="--workers")


def _batch_failures(result, where: str) -> int:
    """Print the failed runs of a ``BatchResult`` (one line per task and error, the first 20) and return the exit
    code of the batch: 1 if a run failed for another reason than its input, else 2 (``exit_code``)."""
    failed = result.index[result.index.status != "ok"]
    if len(failed) == 0:
        return EXIT_OK
    groups = list(failed.groupby(["task", "error"], sort=False).subject)
    for (task, error), subjects in groups[:20]:
        who = f"subject {subjects.iloc[0]}" if len(subjects) == 1 else f"{len(subjects)} subjects"
        print(f"shoulder-fmu: failed: task {task}, {who}: {error}", file=sys.stderr)
    if len(groups) > 20:
        print(f"shoulder-fmu: ... and {len(groups) - 20} more failures ({where})", file=sys.stderr)
    codes = {exit_code(error) for error in result.error_types.values()}
    return EXIT_FAILURE if EXIT_FAILURE in codes else EXIT_BAD_INPUT


#: The batch's model options that a job file may set, with the CLI's defaults (a CLI value that differs wins).
_JOB_DEFAULTS = {
    "side": None,
    "static": not DEFAULTS.dynamics,
    "specific_tension": DEFAULTS.specific_tension_N_per_cm2,
    "stability_multiplier": DEFAULTS.stability_multiplier,
    "filter_cutoff": DEFAULTS.filter_cutoff_hz,
    "solver": DEFAULTS.solver,
    "strength_scale": DEFAULTS.strength_scale,
}


def cmd_batch(args) -> int:
    import dataclasses

    from shoulder_fmu.batch import collect_tasks, parse_subjects, read_job_file, run_batch, unique_runs
    from shoulder_fmu.run_summary import batch_lines

    _check_workers(args)
    inputs, subjects = [], []
    for item in args.inputs:
        if item.suffix.lower() == ".toml":
            job = read_job_file(item)
            inputs += job.tasks
            subjects += job.subjects
            for key, value in job.options.items():
                if getattr(args, key) == _JOB_DEFAULTS[key]:
                    setattr(args, key, value)
            args.format = args.format or job.format
            args.mapping = args.mapping or job.mapping
        else:
            inputs.append(item)
    explicit = [_subject(args)] if (args.stature_m is not None or args.mass_kg is not None) else []
    subjects += parse_subjects(args.subject or [], args.subjects_csv, explicit)
    tasks = collect_tasks(
        inputs,
        args.format,
        args.side,
        args.mapping,
        exclude=args.output,
        ignore_extra_columns=args.ignore_extra_columns,
        subject_prefix=args.subject_prefix,
    )
    options = dataclasses.replace(_options(args), strength_scale=args.strength_scale)
    subjects = unique_runs(subjects)  # the job file's and the command line's together
    result = run_batch(
        tasks,
        subjects,
        options,
        args.output,
        workers=args.workers,
        scheduler=args.scheduler,
        progress=not args.no_progress,
        connect_timeout_s=args.connect_timeout,
    )
    n = result.counts()
    where = {"local": " on local processes", "dask": f" on Dask {args.scheduler}"}.get(result.executor, "")
    print(
        f"{n['runs']} runs ({len(tasks)} tasks x {len(subjects) or 'own'} subjects): {n['ok'] - n['reused']} done, "
        f"{n['reused']} reused, {n['failed']} failed, in {result.seconds:.1f} s{where}"
    )
    print(
        f"results {args.output / 'results'}/task=*/subject=*/result.parquet, index {args.output / 'index.parquet'} "
        f"and {args.output / 'index.csv'}"
    )
    for line in batch_lines(result.index):
        print(f"  {line}")
    return _batch_failures(result, str(args.output / "index.csv"))


def _population_model(args):
    from shoulder_fmu.population import PopulationModel

    return PopulationModel.default(args.female_share, args.strength_cv, args.female_strength)


def _add_population_options(p: argparse.ArgumentParser) -> None:
    from shoulder_fmu.population import FEMALE_STRENGTH_RATIO, STRENGTH_CV

    g = p.add_argument_group("population (docs/population.md)")
    g.add_argument("--seed", type=int, help="random seed: the same seed gives the same workers")
    g.add_argument("--female-share", type=float, default=0.5, metavar="F", help="share of women (default 0.5)")
    g.add_argument(
        "--female-strength",
        type=float,
        default=FEMALE_STRENGTH_RATIO,
        metavar="RATIO",
        help=f"median female strength relative to male (default {FEMALE_STRENGTH_RATIO}, Kritzer et al. 2024)",
    )
    g.add_argument(
        "--strength-cv",
        type=float,
        default=STRENGTH_CV,
        metavar="CV",
        help=f"within-sex coefficient of variation of strength (default {STRENGTH_CV}, an estimate)",
    )


def cmd_population(args) -> int:
    from shoulder_fmu.population import fit_table, sample_population

    workers = sample_population(args.population, args.seed, _population_model(args))
    table = fit_table(_population_model(args), workers)
    print(
        f"{len(workers)} workers ({(workers.sex == 'female').sum()} female), seed {args.seed}: percentiles of "
        "3DSSPP's population (target), of the fitted distributions and of the sample"
    )
    print(table.to_string(index=False, float_format=lambda v: f"{v:.4f}"))
    if args.output:
        write_table(workers.rename(columns={"worker": "subject"}), args.output)
        print(f"wrote {len(workers)} subjects to {args.output} (for shoulder-fmu batch --subjects-csv)")
    return EXIT_OK


def cmd_capable(args) -> int:
    from shoulder_fmu.population import capability

    _check_workers(args)
    read = _read_input(args)
    from shoulder_fmu.task import task_side

    result = capability(
        read.task,
        args.population,
        args.threshold or [50.0],
        args.seed,
        _options(args, task_side(read.task)),
        _population_model(args),
        args.confidence,
        output=args.results,
        workers=args.workers,
        scheduler=args.scheduler,
        progress=not args.no_progress,
        connect_timeout_s=args.connect_timeout,
    )
    w = result.workers
    print(
        f"{args.task}: {len(w)} workers ({(w.sex == 'female').sum()} female, {(w.sex == 'male').sum()} male), seed "
        f"{args.seed}; capable = every muscle below the threshold and the GH force inside the stability cone at every frame"
    )
    pct = lambda v: f"{100 * v:.1f}"
    level = f"{100 * args.confidence:g} %"
    for threshold, group in result.shares.groupby("threshold_pct", sort=False):
        parts = {r.group: f"{pct(r.share)} % ({pct(r.low)}-{pct(r.high)})" for r in group.itertuples()}
        everyone = group[group.group == "all"].iloc[0]
        print(
            f"  below {threshold:g} % of capacity: {parts['all']} of {everyone.workers} workers capable"
            + "".join(f"; {g} {parts[g]}" for g in ("female", "male") if g in parts)
            + f"  [{level} CI, Clopper-Pearson]"
        )
    ok = w[w.status == "ok"]
    if len(ok):
        limiting = ok.peak_muscle.value_counts().head(3)
        print("  most loaded muscle per worker: " + ", ".join(f"{m} {n}" for m, n in limiting.items()))
    failed = w[w.status != "ok"]
    if len(failed):
        print(
            f"shoulder-fmu: note: {len(failed)} worker(s) left out (the model cannot represent them), e.g. "
            f"{failed.error.iloc[0]}",
            file=sys.stderr,
        )
    if args.output:
        write_table(w, args.output)
        print(f"wrote the {len(w)} workers' values and peaks to {args.output}")
    return EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="shoulder-fmu",
        description='The shoulder model of Dickerson, Chaffin & Hughes (2007), "A mathematical musculoskeletal '
        'shoulder model for proactive ergonomic analysis": external moments, muscle forces, joint contact forces '
        "and glenohumeral stability for a task, as tables, an FMU or a report.",
    )
    parser.add_argument("--version", action="version", version=f"shoulder-fmu {__import__('shoulder_fmu').__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser(
        "analyze",
        help="run the model on a task file",
        description="Run the model on every frame of a "
        "task file (a task table with the columns of the README, or any format of `convert`) and write the result "
        "table.",
    )
    p.add_argument("task", type=pathlib.Path, help="task file: a task table or any format of `convert`")
    p.add_argument("-o", "--output", type=pathlib.Path, required=True, help="result table (.csv, .parquet or .sto)")
    _add_input_options(p)
    _add_subject_options(p)
    _add_model_options(p)
    p.set_defaults(func=cmd_analyze)

    p = sub.add_parser(
        "convert",
        help="convert a DHM, motion or marker file into a task table",
        description="Read a 3DSSPP batch or export file, a Process Simulate joint-angle table, BVH, "
        "TRC/C3D markers or an OpenSim .mot/.sto and write the task table (.csv, .parquet, .mot), "
        "or write a task as a 3DSSPP batch file (.txt) or BVH (.bvh). Assumptions are printed as notes.",
    )
    p.add_argument("task", type=pathlib.Path, metavar="INPUT", help="input file")
    p.add_argument(
        "-o",
        "--output",
        type=pathlib.Path,
        required=True,
        help="output: .csv, .parquet, .mot/.sto (task table), .txt (3DSSPP batch) or .bvh",
    )
    _add_input_options(p)
    p.add_argument("--side", choices=SIDES, help="arm to take from files with both (default right)")
    p.add_argument("--units", choices=("metric", "english"), default="metric", help="units of a 3DSSPP batch output")
    _add_subject_options(p)
    p.set_defaults(func=cmd_convert)

    p = sub.add_parser(
        "subject",
        help="print the scaled body segment parameters of a subject",
        description="Segment lengths, masses, centres of mass and inertias after scaling (docs/subject.md).",
    )
    p.add_argument("codes", nargs="*", metavar="CODE", help="percentile codes (or use the subject options)")
    _add_subject_options(p)
    p.set_defaults(func=cmd_subject)

    p = sub.add_parser(
        "build-fmu",
        help="build the FMI 2.0 Co-Simulation FMU",
        description="Build "
        "ShoulderModel.fmu (FMI 2.0 Co-Simulation) from the installed package with CMake: binaries "
        "for Linux (x86-64, glibc 2.17 or later), Windows (x64) and macOS (Intel and Apple silicon, "
        "one universal binary), cross-compiled with zig (the ziglang package), and the C sources.",
    )
    p.add_argument(
        "-o",
        "--output",
        type=pathlib.Path,
        default=pathlib.Path("renders/ShoulderModel.fmu"),
        help="the FMU to write (default renders/ShoulderModel.fmu)",
    )
    p.add_argument(
        "--host-only",
        action="store_true",
        help="a development FMU: only the Linux binary, built by the host's C compiler (no zig needed)",
    )
    p.set_defaults(func=cmd_build_fmu)

    p = sub.add_parser(
        "report",
        help="write the PDF job report (or a PNG picture) of a task or a result table",
        description="Analyse a task (any supported format) or take a result table of `analyze` "
        "(with its --task), and write a PDF job report: header, the critical frame's picture, "
        "per-muscle %-of-capacity table with flags, moments static and dynamic, GH force and "
        "stability, SC/AC forces, notes. With -o NAME.png only the picture.",
    )
    p.add_argument("input", type=pathlib.Path, help="task file, or a result table (.csv/.parquet) with --task")
    p.add_argument(
        "-o",
        "--output",
        type=pathlib.Path,
        help="report .pdf, or .png for the picture only (default renders/INPUT.pdf)",
    )
    p.add_argument("--task", type=pathlib.Path, help="the task of a result table (its posture is drawn)")
    p.add_argument("--png", action="store_true", help="also write the picture beside the PDF")
    from shoulder_fmu.report.summary import CRITICAL_RULES

    g = p.add_mutually_exclusive_group()
    g.add_argument(
        "--critical",
        choices=list(CRITICAL_RULES),
        default="gh",
        help="the rule that picks the critical frame, pictured and named on page 1: "
        + "; ".join(f"{k} = {v}" for k, v in CRITICAL_RULES.items())
        + " (default gh)",
    )
    g.add_argument("--frame", type=int, metavar="INDEX", help="picture this frame instead (0 = the first)")
    g = p.add_argument_group("header")
    g.add_argument("--name", help="task name (default: the input's file name)")
    g.add_argument("--analyst", default="", help="analyst's name")
    g.add_argument("--company", default="", help="company")
    g.add_argument("--comments", default="", help="comments")
    g = p.add_argument_group("picture")
    g.add_argument(
        "--views",
        default="front,side,top",
        help="comma-separated views: front, back, side, top (default front,side,top)",
    )
    g.add_argument(
        "--size", metavar="WxH", help="picture size in pixels (default 800x600 for a PNG, 1400x1050 in the PDF)"
    )
    g = p.add_argument_group("flags, % of capacity (defaults: Jonsson 1982, docs/report.md)")
    g.add_argument(
        "--work-period-h",
        type=float,
        metavar="H",
        help="hours the task is repeated without a break (default: its own duration); an hour or more "
        "is sustained work, judged on the median and the 90 %% level of each muscle's load, else each "
        "muscle's peak is judged",
    )
    g.add_argument(
        "--peak-caution",
        type=float,
        default=50.0,
        metavar="PCT",
        help="peak (short tasks) or 90 %% level (sustained work) for caution; default 50",
    )
    g.add_argument("--peak-high", type=float, default=70.0, metavar="PCT", help="... for high; default 70")
    g.add_argument(
        "--median-caution",
        type=float,
        default=10.0,
        metavar="PCT",
        help="median for caution, sustained work only; default 10",
    )
    g.add_argument("--median-high", type=float, default=14.0, metavar="PCT", help="... for high; default 14")
    _add_input_options(p)
    _add_subject_options(p)
    _add_model_options(p)
    p.set_defaults(func=cmd_report)

    from shoulder_fmu.studies import DEFAULT_OUTPUT, STUDIES

    p = sub.add_parser(
        "reproduce",
        help="rerun the four studies of the model's paper: tables, figures and a write-up",
        description="Regenerate the studies of Dickerson, Chaffin & Hughes (2007, section 2.5): load "
        "holding by four anthropometries, dynamic sagittal reaches with a 3 s hold, unloaded "
        "abduction, and the stability multiplier sweep. Writes CSV tables, PNG figures and "
        "findings.md (where the model agrees with the paper's findings and where not; the reasoning "
        "is in docs/studies.md).",
    )
    p.add_argument(
        "-o",
        "--output-dir",
        type=pathlib.Path,
        default=DEFAULT_OUTPUT,
        help=f"folder for the outputs (default {DEFAULT_OUTPUT}/)",
    )
    p.add_argument(
        "--study", action="append", choices=list(STUDIES), help="run only this study (repeatable; default all four)"
    )
    p.add_argument("--no-figures", action="store_true", help="tables and write-up only")
    p.set_defaults(func=cmd_reproduce)

    p = sub.add_parser(
        "validate",
        help="rerun the validation against measured motion and rewrite docs/validation.md",
        description="Run the model on the measured abduction, forward flexion and shrug trials of one "
        "subject (inverse kinematics of Belli et al. 2023 on the thoracoscapular model of Seth et al. "
        "2019, data/rmr_ik), with its shoulder rhythm and with the measured girdle, and compare it "
        "with the muscle activations the rapid muscle redundancy solver estimated for the same trials "
        "(data/rmr_activations) and with in-vivo GH forces (Bergmann et al. 2011). Rewrites the "
        "tables of docs/validation.md and its figures (about a minute).",
    )
    p.add_argument(
        "--repo",
        type=pathlib.Path,
        default=pathlib.Path("."),
        help="the repository whose data/ is read and whose docs/ are written (default: the current folder)",
    )
    p.add_argument("--no-figures", action="store_true", help="tables only")
    p.set_defaults(func=cmd_validate)

    p = sub.add_parser(
        "example",
        help="the built-in example: the paper's load-holding task",
        description="Analyse the load-holding task of Dickerson, Chaffin & Hughes (2007, section 2.5.1; 50th-percentile male, 0-100 N), build the "
        "FMU and co-simulate the same task through it, and write the tables, the FMU and the job report (PDF and PNG) "
        "into renders/.",
    )
    p.add_argument("-o", "--output-dir", default="renders", help="folder for the outputs (default renders/)")
    p.set_defaults(func=cmd_example)

    p = sub.add_parser(
        "batch",
        help="run many tasks x subjects, in parallel or on a Dask cluster",
        description="Analyse every task (files, folders of task files in any supported format, or a "
        "TOML job file) for every subject, in local worker processes or on a Dask cluster. Results: "
        "OUT/results/task=T/subject=S/result.parquet (a partitioned Parquet dataset) and the index "
        "of all runs OUT/index.parquet and .csv. A rerun skips finished results; failed runs are "
        "listed with their error and the others are kept. Exit 0 all done, 2 some runs had bad input, "
        "1 a worker failed (docs/batch.md).",
    )
    p.add_argument(
        "inputs",
        nargs="+",
        type=pathlib.Path,
        metavar="INPUT",
        help="task file, folder of task files (searched recursively) or job file (.toml)",
    )
    p.add_argument("-o", "--output", type=pathlib.Path, required=True, help="output folder")
    g = p.add_argument_group("subjects (default: each task's own subject, else 50M)")
    g.add_argument(
        "--subject",
        action="append",
        metavar="CODES",
        help=f"percentile code(s), comma-separated or repeated: {', '.join(PERCENTILES)}",
    )
    g.add_argument(
        "--subjects-csv",
        type=pathlib.Path,
        metavar="FILE",
        help="subjects table: a 'code' column, or stature_m, mass_kg, sex; optional subject (name), strength_scale",
    )
    g.add_argument("--stature-m", type=float, metavar="M", help="one explicit subject: stature in metres")
    g.add_argument("--mass-kg", type=float, metavar="KG", help="... body mass in kilograms")
    g.add_argument("--sex", choices=SEXES, help="... and sex (default male)")
    _add_input_options(p)
    _add_model_options(p).add_argument(
        "--strength-scale",
        type=float,
        default=DEFAULTS.strength_scale,
        metavar="S",
        help="muscle strength scale of every subject without its own (default 1)",
    )
    _add_run_options(p)
    p.set_defaults(func=cmd_batch)

    p = sub.add_parser(
        "capable",
        help="share of a worker population capable of a task (percent capable)",
        description="Sample a worker population (stature and mass by sex fitted to the 3DSSPP "
        "percentiles, a strength spread), run the task for every worker through the batch machinery "
        "and report the share whose every muscle stays below the threshold (% of capacity) and "
        "whose GH force stays inside the stability cone at every frame, with a confidence interval "
        "(docs/population.md).",
    )
    p.add_argument("task", type=pathlib.Path, help="task file (any supported format)")
    p.add_argument("--population", type=int, default=1000, metavar="N", help="workers to sample (default 1000)")
    p.add_argument(
        "--threshold",
        type=float,
        action="append",
        metavar="PCT",
        help="%% of capacity every muscle must stay below (default 50; repeat for several)",
    )
    p.add_argument("--confidence", type=float, default=0.95, help="confidence level of the interval (default 0.95)")
    p.add_argument("-o", "--output", type=pathlib.Path, help="table of the workers and their peaks (.csv/.parquet)")
    p.add_argument(
        "--results",
        type=pathlib.Path,
        metavar="DIR",
        help="also keep every worker's result table in this batch folder (resumable)",
    )
    _add_population_options(p)
    _add_input_options(p)
    _add_model_options(p)
    _add_run_options(p)
    p.set_defaults(func=cmd_capable)

    p = sub.add_parser(
        "population",
        help="sample a worker population and show its fit to the percentiles",
        description="Sample workers from the population distributions (docs/population.md), print the "
        "3DSSPP percentiles against the fitted and the sampled ones, and write the subjects table "
        "for shoulder-fmu batch --subjects-csv.",
    )
    p.add_argument("-n", "--population", type=int, default=1000, metavar="N", help="workers (default 1000)")
    p.add_argument("-o", "--output", type=pathlib.Path, help="subjects table to write (.csv/.parquet)")
    _add_population_options(p)
    p.set_defaults(func=cmd_population)
    return parser


_python_showwarning = warnings.showwarning
_shown_warnings: set[str] = set()


def _print_input_warning(message, category, filename, lineno, file=None, line=None):
    """Input and batch warnings as one 'warning:' line on stderr, each text once (a task is validated again on its
    way to the core); other warnings as Python shows them."""
    if not issubclass(category, (InputWarning, BatchWarning)):
        _python_showwarning(message, category, filename, lineno, file, line)
    elif str(message) not in _shown_warnings:
        _shown_warnings.add(str(message))
        print(f"shoulder-fmu: warning: {message}", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        with warnings.catch_warnings():
            warnings.showwarning = _print_input_warning
            return args.func(args)
    except (InputError, BatchError) as exc:
        print(f"shoulder-fmu: error: {exc}", file=sys.stderr)
        return exit_code(type(exc))
    except KeyboardInterrupt:
        print("shoulder-fmu: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
