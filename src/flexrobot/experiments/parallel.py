"""Running a report's calls in parallel: on a pool of worker processes (:func:`parallel_runs`) or, one after the
other, in a process of their own while the report goes on (:class:`BackgroundCalls`).

Every call runs with one BLAS and OpenMP thread, so the values are the same in any process and on any number of
workers. This module imports nothing heavy: a spawned background process starts in a fraction of a second and
imports only what its calls need.
"""

from __future__ import annotations

import signal

from threadpoolctl import threadpool_limits


def _single_threaded(func, *args):
    """``func(*args)`` with one BLAS/OpenMP thread (as in every worker, so serial and parallel agree)."""
    with threadpool_limits(limits=1):
        return func(*args)


def parallel_runs(calls, workers: int | None = None) -> list:
    """``[func(*args) for func, args in calls]`` on ``workers`` processes (joblib), in the order given.

    Every call runs with one BLAS and OpenMP thread (threadpoolctl; loky also sets ``NUMBA_NUM_THREADS=1``
    in its workers), in a worker or in this process (``workers=1``): two workers on two cores do not fight,
    and the results are the same on any number of workers. Each ``func`` must be a module-level function
    returning small picklable values (arrays, not models).

    Parameters
    ----------
    calls : sequence of (callable, tuple)
        The functions and their arguments.
    workers : int, optional
        Worker processes (default: all cores; 1: in this process).

    Returns
    -------
    list
        The values of the calls, in the order of ``calls``.

    Examples
    --------
    >>> parallel_runs([(divmod, (7, 2)), (max, (3, 9))], workers=1)
    [(3, 1), 9]
    """
    if workers == 1 or len(calls) <= 1:
        return [_single_threaded(func, *args) for func, args in calls]
    from joblib import Parallel, delayed, parallel_config

    with parallel_config(backend="loky", inner_max_num_threads=1):
        return Parallel(n_jobs=workers or -1)(delayed(_single_threaded)(func, *args) for func, args in calls)


class BackgroundCalls:
    """Calls started at once, one after the other, in a process of their own while this process goes on, their
    values collected later in order: ``make paper`` computes the cross-check's runs this way during the other
    sections, on the core that the report's serial parts leave idle. Each call runs with one BLAS and OpenMP
    thread, as in :func:`parallel_runs` (the same values). The process is spawned (a fresh interpreter), leaves
    Ctrl-C to this one and is stopped by :meth:`close` (or when this process ends).

    Parameters
    ----------
    calls : sequence of (callable, tuple)
        Module-level functions and their arguments.

    Examples
    --------
    >>> pending = BackgroundCalls([(divmod, (7, 2)), (max, (3, 9))])
    >>> pending.results([(divmod, (7, 2)), (max, (3, 9))])
    [(3, 1), 9]
    """

    def __init__(self, calls):
        import multiprocessing

        self.calls = list(calls)
        context = multiprocessing.get_context("spawn")
        self._queue = context.SimpleQueue()
        self._process = context.Process(target=_run_in_background, args=(self.calls, self._queue), daemon=True)
        self._process.start()

    def results(self, calls) -> list:
        """The values of ``calls`` (waiting for them), which must be the calls started, in their order; the
        process is then stopped. A call's exception is raised here.

        Parameters
        ----------
        calls : sequence of (callable, tuple)
            The calls, as given to the constructor (checked: a different list raises ValueError).

        Examples
        --------
        >>> BackgroundCalls([(max, (3, 9))]).results([(max, (3, 9))])
        [9]
        """
        try:
            if list(calls) != self.calls:
                raise ValueError("BackgroundCalls.results: not the calls that were started")
            failed, value = self._queue.get()
            if failed:
                raise value
            return value
        finally:
            self.close()

    def close(self) -> None:
        """Stop the process, also in the middle of a call (an interrupted report); again: nothing to do.

        Examples
        --------
        >>> pending = BackgroundCalls([(max, (3, 9))])
        >>> pending.close()
        >>> pending.close()
        """
        if self._process.is_alive():
            self._process.terminate()
        self._process.join()


def _run_in_background(calls, queue) -> None:
    """:class:`BackgroundCalls`' process: every call in turn, then (failed, values or the exception) to ``queue``.
    Ctrl-C is the parent's, which stops this process (interrupted here, a call would print its traceback)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        outcome = (False, [_single_threaded(func, *args) for func, args in calls])
    except Exception as err:  # handed to the parent, which raises it where it waits for the values
        outcome = (True, err)
    try:
        queue.put(outcome)
    except Exception as err:  # an exception that does not pickle: its text
        queue.put((True, RuntimeError(f"{type(outcome[1]).__name__}: {outcome[1]} ({err})")))
