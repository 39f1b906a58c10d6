"""Worker processes that share the cores without oversubscribing them.

A process pool of ``n`` workers on ``n`` cores is the unit of parallelism here (the
simulated training data, the policy evaluation). Left alone, each worker's BLAS (OpenBLAS
spins its threads while it waits) and torch start a thread per core, so ``n`` workers run
``n * n`` busy threads: measured on the 2-core EPYC, making 56 training clouds took 15.4 s
on two workers against 4.9 s on one, and 2.6 s with one thread per worker.
"""

from __future__ import annotations

import sys

from threadpoolctl import threadpool_limits


def single_threaded() -> None:
    """Limit this process's native thread pools (BLAS, OpenMP, and torch if loaded) to one.

    Called first in each pool worker, so that the workers, not their libraries, use the cores.
    """
    threadpool_limits(1)
    torch = sys.modules.get("torch")
    if torch is not None:
        torch.set_num_threads(1)
