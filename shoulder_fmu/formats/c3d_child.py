"""Reads one C3D file with ezc3d in a child process (run as a script by ``shoulder_fmu.formats.c3d``, never
imported): under an address-space and CPU-time limit set before ezc3d is loaded, so that a damaged file which
makes the library crash, loop or allocate without bound ends this process only.

    python -I c3d_child.py FILE OUT.npz MEMORY_BYTES CPU_SECONDS

Writes the POINT labels, rate, units, first frame, the points (4, markers, frames) and residuals to OUT.npz;
exits 0, or 3 with one line on stderr naming the exception ezc3d raised.
"""

import resource
import sys


def main() -> int:
    path, out, memory, cpu = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
    resource.setrlimit(resource.RLIMIT_AS, (memory, memory))
    resource.setrlimit(resource.RLIMIT_CPU, (cpu, cpu))
    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
    try:
        import ezc3d
        import numpy as np

        c3d = ezc3d.c3d(path)
        point = c3d["parameters"]["POINT"]
        labels = [str(n) for n in point["LABELS"]["value"]] if "LABELS" in point else []
        rate = np.ravel(point["RATE"]["value"]) if "RATE" in point else np.array([])
        units = [str(u) for u in point["UNITS"]["value"]] if "UNITS" in point else []
        meta = c3d["data"].get("meta_points", {})
        residuals = np.asarray(meta["residuals"]) if "residuals" in meta else np.zeros((1, 0, 0))
        np.savez(
            out,
            labels=np.array(labels, dtype=str),
            rate=np.asarray(rate, dtype=float),
            units=np.array(units, dtype=str),
            first_frame=float(c3d["header"]["points"]["first_frame"]),
            points=np.asarray(c3d["data"]["points"], dtype=float),
            residuals=residuals,
        )
    except MemoryError:
        print("MemoryError", file=sys.stderr)
        return 3
    except Exception as exc:  # the library's own error, reported as one line to the parent
        message = str(exc).splitlines()[0] if str(exc) else ""
        print(f"{type(exc).__name__}: {message}"[:300], file=sys.stderr)
        return 3
    return 0


if __name__ == "__main__":
    sys.exit(main())
