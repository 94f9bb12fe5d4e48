"""One thread per process for the numeric libraries: our parallelism is over episodes and tasks."""

from __future__ import annotations

import os

THREAD_VARS = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMBA_NUM_THREADS")
"""Environment variables that cap the threads of BLAS, OpenMP and numba."""


def limit_threads(torch_too: bool = False) -> None:
    """Cap BLAS/OpenMP/numba at one thread (unless the user set them); also torch if asked."""
    for var in THREAD_VARS:
        os.environ.setdefault(var, "1")
    if torch_too:
        import torch

        torch.set_num_threads(1)
