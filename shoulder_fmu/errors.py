"""The exceptions users see: bad input (it names the source, file, row or field, and what was expected), work that
could not be done for another reason (a batch without its cluster, a run lost with its worker), and the warnings
for input that is read but looks doubtful and for work done in a costlier way than it could be (the CLI prints
them as ``warning:`` lines). The CLI's exit code follows the type: 2 for InputError, 1 for the others
(docs/batch.md)."""


class InputError(ValueError):
    """Bad input: a file, column, row or parameter that is not what the model expects.

    ``str(error)`` is one line naming where the problem is and what was expected.
    """

    def __init__(self, message: str, source: str | None = None, line: int | None = None, field: str | None = None):
        self.source, self.line, self.field = source, line, field
        where = ", ".join(
            part
            for part in (source, f"line {line}" if line is not None else None, f"field {field}" if field else None)
            if part
        )
        super().__init__(f"{where}: {message}" if where else message)


class BatchError(RuntimeError):
    """A batch that could not run at all: no scheduler at the address, a cluster without workers or with another
    shoulder_fmu version; or a task that the cluster cannot run (a long task file its workers do not see)."""


class WorkerError(RuntimeError):
    """A run lost with its worker, whatever its input: the worker's call raised (a Dask ``KilledWorker``, say) or
    its process died more often than the pool is restarted. The batch's other runs go on."""


class InputWarning(UserWarning):
    """Input that is read as given but may not mean what the user intended (angles that look like radians, a
    posture outside the range the model was built for). The message names the source and the field."""


class BatchWarning(UserWarning):
    """A batch that runs, but not as well as it could: a long task sent to a Dask cluster's workers whole because
    they do not see its file. The message names the task, the worker and what to change."""
