"""Pool workers limit their native thread pools to one thread each."""

from __future__ import annotations

import multiprocessing
from concurrent.futures import ProcessPoolExecutor

from scancloud.parallel import single_threaded


def _threads_after_limiting() -> tuple[list[int], int]:
    import numpy as np
    import torch
    from threadpoolctl import threadpool_info

    np.ones((64, 64)) @ np.ones((64, 64))  # the BLAS is loaded and has started its threads
    single_threaded()
    return [pool["num_threads"] for pool in threadpool_info()], torch.get_num_threads()


def test_a_worker_runs_its_blas_and_torch_on_one_thread() -> None:
    context = multiprocessing.get_context("spawn")  # a fresh process: this one keeps its threads
    with ProcessPoolExecutor(1, context) as pool:
        blas, torch_threads = pool.submit(_threads_after_limiting).result(timeout=120)
    assert blas and all(n == 1 for n in blas)
    assert torch_threads == 1
