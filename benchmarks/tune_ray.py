"""Ray Tune back end of benchmarks.tune_classical (the `scale` extra; the agents' sweeps run on it too).

One `ray.tune.Tuner` runs the whole tuning. Its search algorithm (`StageSearcher`) drives the
(row, plane, track) searches one after the other, in the order the script lists them (they share
one random stream, so the candidates are the in-process run's); each stage's candidates are cut
into `workers` contiguous slices, and every slice is one Ray Tune trial (`evaluate_slice`) that
scores its designs on the stage's seeds on one vector env. A design's episodes do not depend on
which other designs share its vector env (`splits.evaluate_many`), so the slicing, the number of
workers and the order in which trials end change no score. Workers run one thread each (numba,
OpenMP, BLAS), so `workers` trials use `workers` CPUs.
"""

from __future__ import annotations

import json
import os
import tempfile
import time
from collections.abc import Callable, Iterator

import numpy as np
from ray import tune
from ray.tune.search import Searcher

QUIET = {"RAY_AIR_NEW_OUTPUT": "0"}  # verbose=0 prints no progress table then
ONE_THREAD = {"NUMBA_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def evaluate_slice(config: dict, evaluate: Callable[[dict], list]) -> None:
    """One Ray Tune trial: `evaluate(request)`, the per-episode rows of a slice of one stage's designs."""
    tune.report({"rows": json.dumps(evaluate(json.loads(config["request"])))})  # a string: no logger parses it


class StageSearcher(Searcher):
    """Suggests the slices of the current stage; once all have ended, sends their rows to the search
    and takes its next stage (or the next search's first). `done(key, result, wall_s)` gets each
    finished search."""

    def __init__(self, searches: Iterator[tuple[tuple, Iterator]], workers: int, episode_duration: float,
                 done: Callable[[tuple, dict, float], None]):
        super().__init__()
        self.searches, self.workers, self.episode_duration, self.done = searches, workers, episode_duration, done
        self.key = self.steps = None
        self.started = 0.0
        self.queue: list[tuple[int, dict]] = []  # slices not yet given to a trial
        self.running: dict[str, int] = {}  # trial id -> slice
        self.answers: list | None = None  # per slice: its designs' rows
        self.error: str | None = None

    def __getstate__(self) -> dict:
        """What Tune pickles (its experiment state): no generators; a tuning is never resumed."""
        return {k: v for k, v in self.__dict__.items() if k not in ("searches", "steps", "done")}

    def save(self, checkpoint_path: str) -> None:
        """No searcher checkpoints: the candidates live in the generators; a killed run starts again."""

    def _next_request(self) -> tuple[list[dict], list[int]] | None:
        while True:
            try:
                if self.steps is None:
                    key_steps = next(self.searches, None)
                    if key_steps is None:
                        return None
                    (self.key, self.steps), self.started = key_steps, time.time()
                    return next(self.steps)
                return self.steps.send([rows for part in self.answers for rows in part])
            except StopIteration as finished:
                self.done(self.key, finished.value, time.time() - self.started)
                self.steps = None

    def suggest(self, trial_id: str) -> dict | str | None:
        if self.error is not None:
            return Searcher.FINISHED
        if not self.queue and not self.running:
            request = self._next_request()
            if request is None:
                return Searcher.FINISHED
            designs, seeds = request
            cuts = np.array_split(np.arange(len(designs)), min(self.workers, len(designs)))
            self.answers = [None] * len(cuts)
            self.queue = [(i, {"request": json.dumps({
                "key": list(self.key), "designs": [designs[j] for j in cut], "seeds": seeds,
                "episode_duration": self.episode_duration})}) for i, cut in enumerate(cuts)]
        if not self.queue:
            return None  # the stage's last slices are still running
        index, config = self.queue.pop(0)
        self.running[trial_id] = index
        return config

    def on_trial_complete(self, trial_id: str, result: dict | None = None, error: bool = False) -> None:
        index = self.running.pop(trial_id)
        if error or result is None or "rows" not in result:
            self.error = f"the trial of slice {index} of {self.key} failed"
            return
        self.answers[index] = json.loads(result["rows"])  # floats round-trip exactly (repr), NaN included


def run(searches: Iterator[tuple[tuple, Iterator]], args, done: Callable[[tuple, dict, float], None],
        evaluate: Callable[[dict], list]) -> None:
    """Every search of `searches` ((key, generator) pairs, taken in order) on Ray Tune; `args`: the
    script's, with workers, address, num_cpus, object_store_mb and episode_duration. `evaluate`: a
    trial's request (key, designs, seeds, episode_duration) -> its rows, a module-level function
    (Ray pickles it by name), handed in so that this back end does not import the tuning."""
    import ray

    from agents import cli

    if not args.address and args.num_cpus is None:
        args.num_cpus = args.workers
    cli.start_ray(args, ONE_THREAD)
    searcher = StageSearcher(searches, args.workers, args.episode_duration, done)
    quiet = {k: os.environ.get(k) for k in QUIET}
    os.environ.update(QUIET)
    try:
        with tempfile.TemporaryDirectory(prefix="tune_classical_ray_") as storage:
            tuner = tune.Tuner(
                tune.with_resources(tune.with_parameters(evaluate_slice, evaluate=evaluate), {"cpu": 1}),
                tune_config=tune.TuneConfig(search_alg=searcher, num_samples=-1, max_concurrent_trials=args.workers,
                                            reuse_actors=True),
                run_config=tune.RunConfig(name="tune_classical", storage_path=storage, verbose=0),
            )
            results = tuner.fit()
            errors = [str(r.error) for r in results if r.error is not None]
    finally:
        ray.shutdown()
        for k, v in quiet.items():
            os.environ.pop(k) if v is None else os.environ.__setitem__(k, v)
    if errors or searcher.error:
        raise RuntimeError(f"{searcher.error or 'a trial failed'}; the first error: {errors[0] if errors else 'none'}")
