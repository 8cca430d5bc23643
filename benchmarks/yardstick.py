"""The benchmarks' yardstick of machine speed: a 1024² Cholesky on one BLAS thread.

Absolute times on these shared machines swing with load and hardware; a time divided by the
yardstick measured in the same run ("Cholesky units") compares across runs and machines.
Every script uses this one definition (the lower factor, as issue 26 defined the unit). An
upper-factor Cholesky of the same matrix took 23-25 ms where this took 33-34 ms on the same
quiet machine (2026-12-21): ``compare_commits.py`` timed the upper one before, so its unit
values before that date are about 1.4x those of the other scripts.
"""

from __future__ import annotations

import subprocess
import sys
import time

import numpy as np

#: One timing run as a program, for scripts that time it in a fresh worker process; prints
#: the median seconds of ``repeats`` factorisations.
PROGRAM = """
import sys, time
import numpy as np
import scipy.linalg
a = np.random.default_rng(0).standard_normal((1024, 1024))
a = a @ a.T + 1024 * np.eye(1024)
ts = []
for _ in range(int(sys.argv[1])):
    t0 = time.perf_counter()
    scipy.linalg.cholesky(a, lower=True, check_finite=False)
    ts.append(time.perf_counter() - t0)
print(sorted(ts)[len(ts) // 2])
"""


def cholesky_s(repeats: int = 5) -> float:
    """Median seconds of a 1024² lower Cholesky factorisation on one BLAS thread."""
    import scipy.linalg

    from ippbench.threads import one_blas_thread

    a = np.random.default_rng(0).standard_normal((1024, 1024))
    a = a @ a.T + 1024 * np.eye(1024)
    ts = []
    with one_blas_thread():
        for _ in range(repeats):
            t0 = time.perf_counter()
            scipy.linalg.cholesky(a, lower=True, check_finite=False)
            ts.append(time.perf_counter() - t0)
    return float(np.median(ts))


def cholesky_s_in_worker(python: str, env: dict[str, str], repeats: int = 5) -> float:
    """:func:`cholesky_s` timed in a fresh ``python`` process with environment ``env`` (the
    interpreter and one-thread environment of the timed workers)."""
    out = subprocess.run([python, "-c", PROGRAM, str(repeats)], capture_output=True, text=True,
                         check=True, env=env)
    return float(out.stdout)


if __name__ == "__main__":
    print(f"1024² Cholesky (lower, one BLAS thread): {cholesky_s() * 1e3:.1f} ms "
          f"({sys.executable})")
