"""One BLAS thread: the single way ippbench pins the linear-algebra thread pools.

Why one thread:

* The maps' linear algebra works on small matrices (a few hundred cells by a few dozen
  measurement sites: Cholesky factors, low-rank updates), where handing a product to a BLAS
  thread pool costs more than it saves; on few cores it is slower than one thread.
* The jobs of a sweep (joblib launcher) and the envs of a training each work through their
  own missions: a BLAS pool per process sized to every core would oversubscribe the
  machine, and the processes would slow each other down.

Only BLAS is limited. The one OpenMP user, torch, is pinned where it runs (the learned
planners use one intra-op thread, the trainer ``torch_threads``).
"""

from __future__ import annotations

from contextlib import AbstractContextManager

_CONTROLLER = None


def one_blas_thread() -> AbstractContextManager:
    """Context manager limiting the BLAS libraries of this process to one thread.

    Cheap to enter repeatedly (the env enters it every step): the libraries are looked up
    once per process, by a ``threadpoolctl.ThreadpoolController`` made on the first call and
    cached, so it limits the BLAS loaded by then (numpy's and scipy's: ``ippbench.maps``
    imports scipy.linalg). On exit the previous limits are restored.

    Returns:
        The limiter, to be used in a ``with`` statement.
    """
    global _CONTROLLER
    if _CONTROLLER is None:
        from threadpoolctl import ThreadpoolController

        _CONTROLLER = ThreadpoolController()
    return _CONTROLLER.limit(limits=1, user_api="blas")
