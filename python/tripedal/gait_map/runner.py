"""Running many ``[alpha, a, -a]`` cycles: chunks of Rust batches, executors, a process pool,
the progress bar, and the per-cycle measures every map is built from.

Builds send all runs to the Rust batch (GIL released, all cores), in chunks so that a progress
bar can advance and an ``executor`` can spread the chunks out; results never depend on the
chunking or the executor (each run is deterministic and independent).
"""

from __future__ import annotations

import math
import multiprocessing
import os
import sys
import threading
import time
from collections.abc import Sequence
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from typing import Any, Optional, Union

import numpy as np

from .. import _futures
from .. import _validation as check
from ..command import CommandSpec, simulate_commands
from ..exceptions import InvalidParameterError
from ..model import Gait, Robot, SolverOptions, SteadyState, simulate_batch
from ..surface import Surface

#: The amplitudes a map is built at by default [deg]: 0, 1, ..., 30.
DEFAULT_ALPHAS_DEG = tuple(float(a) for a in range(31))

__all__ = [
    "DEFAULT_ALPHAS_DEG",
    "check_alphas",
    "check_cycles",
    "check_mus",
    "continue_periodically",
    "cycle_measures",
    "process_pool",
    "run_cycles",
]


def check_alphas(name: str, values: Any, increasing: bool = False) -> np.ndarray:
    """Amplitudes [deg], shape (n,), n >= 1, each finite and within the servo's +-90 deg, and
    strictly increasing if ``increasing`` (a map is inverted by interpolation)."""
    check.text("name", name)
    increasing = check.flag("increasing", increasing)
    arr = check.array_1d(name, values, "deg", min_size=1)
    if np.any(np.abs(arr) > 90.0):
        raise InvalidParameterError.of(name, values, "amplitudes with |alpha| <= 90 deg (the servo's reach)")
    if increasing and np.any(np.diff(arr) <= 0.0):
        raise InvalidParameterError.of(name, values, "strictly increasing amplitudes [deg]")
    return arr


def check_mus(values: Any) -> np.ndarray:
    """Friction coefficients [-], shape (n,), n >= 1, each finite and > 0."""
    arr = check.array_1d("mus", values, "-", min_size=1)
    if np.any(arr <= 0.0):
        raise InvalidParameterError.of("mus", values, "finite friction coefficients > 0, at least one")
    return arr


def check_cycles(n_cycles: Any, transient_cycles: Any) -> tuple[int, int]:
    """``n_cycles >= 1`` and ``0 <= transient_cycles < n_cycles`` (at least one cycle averaged)."""
    n = check.integer("n_cycles", n_cycles, minimum=1)
    transient = check.integer("transient_cycles", transient_cycles, minimum=0)
    if transient >= n:
        raise InvalidParameterError.of("transient_cycles", transient, f"fewer than n_cycles = {n}, so that at least one cycle is averaged")
    return n, transient


def _simulate_chunk(
    robots: list[Robot],
    gaits: list[Gait],
    n_cycles: int,
    options: Optional[SolverOptions],
    steady_state: Optional[SteadyState] = None,
    surface: Union[Surface, Sequence[Surface], None] = None,
    per_command: Optional[CommandSpec] = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One Rust batch (on ``surface``, one or one per run; None: each robot's own mu). Returns
    states at the cycle boundaries (n, n_cycles + 1, 6) (NaN after a failure), status (n,),
    right-hand-side counts nfev (n,) and cycles simulated (n,); a run that a steady state ended
    early is continued periodically (see ``continue_periodically``). With ``per_command`` each
    run is one command from rest instead (:func:`tripedal.command.simulate_commands`), and the
    states are its start and its end after the gap, (n, 2, 6)."""
    if per_command is not None:
        return _simulate_command_chunk(robots, gaits, options, surface, per_command)
    t_evals = [np.arange(n_cycles + 1) * g.period for g in gaits]
    trajs = simulate_batch(
        robots, gaits, [n_cycles * g.period for g in gaits], t_eval=t_evals, options=options, steady_state=steady_state, surface=surface
    )
    states = np.full((len(trajs), n_cycles + 1, 6), np.nan)
    cycles = np.full(len(trajs), n_cycles, dtype=np.int64)
    for i, tr in enumerate(trajs):
        k = len(tr.t)
        states[i, :k] = tr.state
        if tr.steady_cycles is not None and k < n_cycles + 1:
            states[i] = continue_periodically(states[i, :k], n_cycles)
            cycles[i] = tr.steady_cycles
    return states, np.array([tr.status for tr in trajs]), np.array([tr.nfev for tr in trajs], dtype=np.int64), cycles


def _simulate_command_chunk(
    robots: list[Robot],
    gaits: list[Gait],
    options: Optional[SolverOptions],
    surface: Union[Surface, Sequence[Surface], None],
    spec: CommandSpec,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One command of each gait from rest at the origin: states (n, 2, 6) at its start and at
    its end after the gap (NaN if it failed), status (n,), nfev (n,) and cycles (n,)."""
    if len({g.frequency for g in gaits}) != 1:
        raise InvalidParameterError.of("gaits", "gaits of several frequencies", "one frequency for every run of a command map")
    runs = simulate_commands(robots, gaits, spec.duration(gaits[0].frequency), spec.gap_s, options=options, surface=surface)
    states = np.zeros((len(runs), 2, 6))
    states[:, 1] = [r.end for r in runs]
    status = np.array([r.status for r in runs], dtype=np.int64)
    return states, status, np.array([r.nfev for r in runs], dtype=np.int64), np.full(len(runs), spec.cycles, dtype=np.int64)


def continue_periodically(boundaries: np.ndarray, n_cycles: int) -> np.ndarray:
    """Cycle-boundary states (k + 1, 6), k >= 1, extended to (n_cycles + 1, 6) by repeating the
    last cycle's motion in the body frame: each later cycle moves by the same displacement
    relative to its starting heading, turns by the same angle, and its boundary velocities
    turn with the body."""
    allowed = "boundary states of at least one cycle, shape (k + 1, 6) with k >= 1 [SI]"
    boundaries = check.float_array("boundaries", boundaries, allowed, values_per_entry=6)
    if boundaries.ndim != 2 or boundaries.shape[1] != 6 or boundaries.shape[0] < 2:
        raise InvalidParameterError.of("boundaries", boundaries, allowed)
    n_cycles = check.integer("n_cycles", n_cycles, minimum=boundaries.shape[0] - 1, maximum=check.ELEMENT_BUDGET // 6 - 1)
    out = np.empty((n_cycles + 1, 6))
    k = len(boundaries) - 1
    out[: k + 1] = boundaries
    prev, last = boundaries[-2], boundaries[-1]
    c, s = math.cos(prev[4]), math.sin(prev[4])
    d = last[:2] - prev[:2]
    d_body = np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1]])
    turn = last[4] - prev[4]
    ct, st = math.cos(turn), math.sin(turn)
    for j in range(k + 1, n_cycles + 1):
        z = out[j - 1]
        c, s = math.cos(z[4]), math.sin(z[4])
        out[j, 0] = z[0] + c * d_body[0] - s * d_body[1]
        out[j, 1] = z[1] + s * d_body[0] + c * d_body[1]
        out[j, 2] = ct * z[2] - st * z[3]
        out[j, 3] = st * z[2] + ct * z[3]
        out[j, 4] = z[4] + turn
        out[j, 5] = z[5]
    return out


#: Builds of at least this many runs time one run first, to announce their duration and size
#: their chunks.
PILOT_MIN_RUNS = 500
#: Builds expected to take longer than this [s] say so before they start.
ANNOUNCE_SECONDS = 5.0
#: Longest a chunk (one Rust batch) should take [s], so that the progress bar moves.
CHUNK_SECONDS = 0.5


def _pilot_seconds(
    robots: list[Robot],
    gaits: list[Gait],
    n_cycles: int,
    options: Optional[SolverOptions],
    steady_state: Optional[SteadyState],
    k: int,
    per_command: Optional[CommandSpec] = None,
) -> float:
    """Wall time [s] per run of a batch of ``k`` runs spread over the list, on all cores: the
    build's cost per run."""
    picks = np.linspace(0, len(gaits) - 1, k).astype(int)
    t0 = time.perf_counter()
    _simulate_chunk([robots[i] for i in picks], [gaits[i] for i in picks], n_cycles, options, steady_state, per_command=per_command)
    return (time.perf_counter() - t0) / k


def _progress_bar(progress: Optional[bool], total: int, desc: str) -> Any:
    from tqdm.auto import tqdm

    # None: shown only if the build is still running after 2 s.
    return tqdm(total=total, desc=desc, unit="run", disable=progress is False, delay=0.0 if progress else 2.0, leave=False, mininterval=0.5)


def run_cycles(
    robots: list[Robot],
    gaits: list[Gait],
    n_cycles: int,
    options: Optional[SolverOptions],
    progress: Optional[bool],
    executor: Optional[Executor],
    chunk_size: Optional[int],
    desc: str,
    steady_state: Optional[SteadyState] = None,
    surface: Union[Surface, Sequence[Surface], None] = None,
    per_command: Optional[CommandSpec] = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Runs every (robot, gait) pair for ``n_cycles`` (on ``surface``, one or one per run, if given) in chunks of ``chunk_size`` runs (None: a
    size that keeps every core busy and the bar moving). Returns the states at the cycle
    boundaries (n, n_cycles + 1, 6) (NaN after a failure), status (n,), nfev (n,) and the
    cycles simulated (n,): fewer than ``n_cycles`` where ``steady_state`` ended a run, whose
    later cycles then repeat its last one. With ``per_command`` (a
    :class:`~tripedal.command.CommandSpec`) each run is one command from rest, its cycles then
    its gap, and the states are its start and end, (n, 2, 6); ``steady_state`` is not used."""
    for name, value, cls in (("robots", robots, Robot), ("gaits", gaits, Gait)):
        if not isinstance(value, (list, tuple)) or not all(isinstance(v, cls) for v in value):
            raise InvalidParameterError.of(name, value, f"a list of tripedal.{cls.__name__}")
    if len(robots) != len(gaits):
        raise InvalidParameterError.of("robots", f"{len(robots)} robots", f"one per gait, {len(gaits)}")
    n = len(gaits)
    n_cycles = check.integer("n_cycles", n_cycles, minimum=1)
    check.text("desc", desc)
    if options is not None:
        check.instance("options", options, SolverOptions)
    if progress is not None and not isinstance(progress, bool):
        raise InvalidParameterError.of("progress", progress, "True, False or None")
    if executor is not None and not callable(getattr(executor, "submit", None)):
        raise InvalidParameterError.of("executor", executor, "a concurrent.futures.Executor or None")
    check.size_budget("the map's states", n * (n_cycles + 1) * 6, what="values (runs x (n_cycles + 1) x 6)")
    if steady_state is not None:
        check.instance("steady_state", steady_state, SteadyState)
    if per_command is not None:
        check.instance("per_command", per_command, CommandSpec, "a tripedal.command.CommandSpec or None")
        steady_state = None
    boundaries = 2 if per_command is not None else n_cycles + 1
    cores = os.cpu_count() or 1
    pilot = _pilot_seconds(robots, gaits, n_cycles, options, steady_state, 8 * cores, per_command) if n >= PILOT_MIN_RUNS else None
    if pilot is not None and progress is not False:
        estimate = pilot * n
        if progress or estimate > ANNOUNCE_SECONDS:
            what = f"{n_cycles} cycles" if per_command is None else f"one {per_command.cycles}-cycle command"
            print(f"{desc}: {n} simulations of {what}, about {estimate:.0f} s on {cores} cores", file=sys.stderr, flush=True)
    if chunk_size is None:
        chunk_size = max(8 * cores, math.ceil(n / 10)) if executor is None else max(1, math.ceil(n / 32))
        if pilot is not None and executor is None:
            # A chunk is one Rust batch: keep each under half a second so the bar moves.
            chunk_size = max(2 * cores, min(chunk_size, int(CHUNK_SECONDS / max(pilot, 1e-9))))
    size = check.integer("chunk_size", chunk_size, minimum=1)
    bounds = [(s, min(s + size, n)) for s in range(0, n, size)]

    def table(s: int, e: int) -> Union[Surface, Sequence[Surface], None]:
        return surface[s:e] if isinstance(surface, (list, tuple)) else surface

    states = np.empty((n, boundaries, 6))
    status = np.empty(n, dtype=np.int64)
    nfev = np.empty(n, dtype=np.int64)
    cycles = np.empty(n, dtype=np.int64)
    with _progress_bar(progress, n, desc) as bar:
        if executor is None:
            for s, e in bounds:
                states[s:e], status[s:e], nfev[s:e], cycles[s:e] = _simulate_chunk(
                    robots[s:e], gaits[s:e], n_cycles, options, steady_state, table(s, e), per_command
                )
                bar.update(e - s)
        else:
            futures: list[tuple[int, int, Future[Any]]] = [
                (s, e, executor.submit(_simulate_chunk, robots[s:e], gaits[s:e], n_cycles, options, steady_state, table(s, e), per_command))
                for s, e in bounds
            ]
            try:
                for s, e, fut in futures:  # in submission order: placement never depends on timing
                    states[s:e], status[s:e], nfev[s:e], cycles[s:e] = _futures.result(fut)
                    bar.update(e - s)
            except BaseException:
                # Ctrl-C (or a failed chunk): the queued chunks are not wanted any more.
                for _, _, fut in futures:
                    fut.cancel()
                raise
    return states, status, nfev, cycles


def cycle_measures(states: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per cycle, from boundary states (..., n_cycles + 1, 6): direction of the displacement
    relative to the heading at the cycle's start [deg, in (-180, 180]], step length [m], and
    heading change [deg]; each shape (..., n_cycles)."""
    states = check.float_array("states", states, "boundary states, shape (..., n_cycles + 1, 6) [SI]")
    if states.ndim < 2 or states.shape[-1] != 6 or states.shape[-2] < 2:
        raise InvalidParameterError.of("states", states, "boundary states, shape (..., n_cycles + 1, 6) with n_cycles >= 1 [SI]")
    d = states[..., 1:, 0:2] - states[..., :-1, 0:2]
    xi0 = states[..., :-1, 4]
    rel = np.arctan2(d[..., 1], d[..., 0]) - xi0
    theta = np.degrees(np.arctan2(np.sin(rel), np.cos(rel)))
    step = np.hypot(d[..., 0], d[..., 1])
    turn = np.degrees(states[..., 1:, 4] - xi0)
    return theta, step, turn


def _one_rayon_thread() -> None:
    os.environ["RAYON_NUM_THREADS"] = "1"  # read when the worker's first batch builds its pool


class _WorkerPool(ProcessPoolExecutor):
    """A process pool whose ``with`` block, left by an exception (Ctrl-C, a failed chunk), stops
    its workers instead of waiting for them: each would first finish its running chunk and the
    one queued behind it, seconds of work whose results nobody reads."""

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> Optional[bool]:
        if exc_type is None:
            return super().__exit__(exc_type, exc, tb)
        workers = list((self._processes or {}).values())
        manager: Optional[threading.Thread] = getattr(self, "_executor_manager_thread", None)  # typeshed mistypes it
        self.shutdown(wait=False, cancel_futures=True)
        for process in workers:
            process.terminate()
        for process in workers:
            process.join(timeout=5.0)
        # The pool's manager thread closes its wake-up pipe as it ends; left running, it races the
        # interpreter's exit handler, which writes to that pipe (EBADF in CPython before 3.12).
        if manager is not None:
            manager.join(timeout=5.0)
        return None


#: Most worker processes a pool may have.
MAX_WORKERS = 1024


def process_pool(workers: int) -> Executor:
    """An executor of ``workers`` spawned processes, each running its Rust batches on one thread
    (so ``workers`` is the number of cores used). Close it with ``shutdown()`` or ``with``; a
    ``with`` block left by an exception (e.g. Ctrl-C) stops the workers without waiting for
    their chunks."""
    n = check.integer("workers", workers, minimum=1, maximum=MAX_WORKERS)
    return _WorkerPool(n, mp_context=multiprocessing.get_context("spawn"), initializer=_one_rayon_thread)
