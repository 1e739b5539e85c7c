"""Study workers run BLAS single-threaded (``cosim.study.study.single_threaded_blas``)."""

from __future__ import annotations

import json
import subprocess
import sys

_PROBE = """
import json
import numpy as np
from threadpoolctl import threadpool_info
from cosim.study.study import single_threaded_blas
np.ones((4, 4)) @ np.ones((4, 4))
single_threaded_blas()
print(json.dumps([p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas"]))
"""


def test_a_study_worker_limits_blas_to_one_thread() -> None:
    """After the worker initialiser every BLAS library loaded in the process reports one
    thread (whatever the machine's default), so two workers on two cores do not
    oversubscribe them."""
    out = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True,
                         check=True, timeout=60, env={"PATH": "/usr/bin:/bin"})
    threads = json.loads(out.stdout.strip().splitlines()[-1])
    assert threads and all(n == 1 for n in threads)
