"""Generation on a Ray cluster (`sizer data synth --ray [ADDRESS]`, the
`cluster` extra): each sample of the plan is one Ray task on one CPU.

Ray schedules the tasks on whatever machines the cluster has and runs a
task again when the worker running it dies (`max_retries`); a task's
result (the sample's arrays) comes back to the driver, which writes it
atomically, so workers need no shared disk. Without an address a local
Ray instance is started on this machine's CPUs.
"""

from __future__ import annotations

import contextlib
import logging
import os
import warnings
from collections.abc import Callable, Iterator, Sequence
from typing import Any, TypeVar

__all__ = ["RETRIES", "ray_imap"]

logger = logging.getLogger(__name__)

RETRIES = 3  # times Ray runs a task again whose worker died
# Each task on one thread, as the process pool runs: the simulation
# amplifies a threaded sum's last-bit differences, and one CPU per task is
# what Ray schedules by.
_ONE_THREAD = {"RAYON_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}

Job = TypeVar("Job")
Result = TypeVar("Result")


def _ray() -> Any:
    try:
        import ray
    except ImportError as error:
        raise ImportError(
            "generating on a Ray cluster needs Ray: pip install 'sizer[cluster]'"
        ) from error
    return ray


@contextlib.contextmanager
def _connected(address: str | None, cpus: int | None) -> Iterator[Any]:
    """Ray, connected to the cluster at `address` (or to a new local
    instance with `cpus` CPUs) for the duration; left as found when Ray
    was initialised already."""
    ray = _ray()
    if ray.is_initialized():
        yield ray
        return
    options: dict[str, Any] = {
        "include_dashboard": False,
        "log_to_driver": False,
        "runtime_env": {"env_vars": _ONE_THREAD},
    }
    if address:
        options["address"] = address
    else:
        options["num_cpus"] = cpus or os.cpu_count() or 1
    with warnings.catch_warnings():
        # Ray warns on every start about things a batch job does not use
        # (token authentication, the dashboard).
        warnings.simplefilter("ignore")
        ray.init(**options)
    try:
        yield ray
    finally:
        ray.shutdown()


def ray_imap(
    function: Callable[[Job], Result],
    jobs: Sequence[Job],
    address: str | None = None,
    cpus: int | None = None,
    stop: Callable[[], bool] | None = None,
    retries: int = RETRIES,
) -> Iterator[Result]:
    """`function(job)` for every job as a Ray task of one CPU, each result
    as soon as it is ready. A task whose worker dies runs again, up to
    `retries` times (then a RuntimeError); an exception `function` raises
    is re-raised here. Once `stop()` is true no new task is submitted:
    those in flight finish and the rest are left.

    Args:
        address: a running cluster's address ("auto" for the one this
            machine belongs to); None starts a local instance of `cpus`.
    """
    with _connected(address, cpus) as ray:
        remote = ray.remote(function).options(
            num_cpus=1, max_retries=retries, retry_exceptions=False
        )
        # A bounded window of tasks in flight, so `stop` takes effect soon
        # and the driver never holds every result at once.
        window = max(2, 2 * int(ray.cluster_resources().get("CPU", 1)))
        pending = iter(jobs)
        running: list[Any] = []
        stopped = False

        def submit() -> None:
            nonlocal stopped
            while len(running) < window and not stopped:
                if stop is not None and stop():
                    stopped = True
                    return
                job = next(pending, None)
                if job is None:
                    return
                running.append(remote.remote(job))

        submit()
        while running:
            ready, _ = ray.wait(running, num_returns=1)
            running.remove(ready[0])
            try:
                result = ray.get(ready[0])
            except ray.exceptions.RayTaskError as error:
                raise error.as_instanceof_cause() from None
            except ray.exceptions.RayError as error:
                raise RuntimeError(f"a Ray task failed {retries + 1} times: {error}") from None
            yield result
            submit()
