"""The loop's record of a run: counters (checkpointed) and timings (measured, never restored).

:class:`Progress` is what a resume must put back to continue the run step for step: frames
collected, updates done, evaluations made and their returns. :class:`Timings` is what this
process measured of its learning phase: it feeds ``time/updates_per_s``, ``time/frames_per_s``,
the progress bar and ``benchmarks/bench_training.py``, and starts from zero in every process,
so a resumed run reports its own speed.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any


@dataclass
class Timings:
    """Wall-clock measurements of the learning phase of this process (evaluation excluded).

    Examples:
        >>> timings = Timings()
        >>> timings.add_iteration(2.0, frames=1000, updates=1000)
        >>> timings.add_splits({"update": 1.5})
        >>> timings.updates_per_s, timings.frames_per_s, timings.split
        (500.0, 500.0, {'update': 1.5})
    """

    learn_time_s: float = 0.0  #: seconds of learning iterations (collection included)
    learn_frames: int = 0  #: frames collected in those iterations
    learn_updates: int = 0  #: updates made in those iterations
    split: dict[str, float] = field(default_factory=dict)  #: seconds per ``timeit`` split
    iteration_s: list[float] = field(default_factory=list)  #: per learning iteration

    def add_iteration(self, seconds: float, *, frames: int, updates: int) -> None:
        """Adds one learning iteration (collect, store, learn): wall time, frames, updates."""
        self.iteration_s.append(seconds)
        self.learn_time_s += seconds
        self.learn_frames += frames
        self.learn_updates += updates

    def add_splits(self, splits: dict[str, float]) -> None:
        """Adds a learning iteration's ``timeit`` splits (seconds per name, eval included)."""
        for name, value in splits.items():
            self.split[name] = self.split.get(name, 0.0) + value

    @property
    def updates_per_s(self) -> float:
        """Optimizer steps per wall-clock second of the learning phase, collection included."""
        return self.learn_updates / self.learn_time_s if self.learn_time_s else 0.0

    @property
    def frames_per_s(self) -> float:
        """Collected frames per wall-clock second of the learning phase."""
        return self.learn_frames / self.learn_time_s if self.learn_time_s else 0.0


@dataclass
class Progress:
    """Counters of a run; :meth:`state_dict` is what a checkpoint saves of the loop.

    Examples:
        >>> progress = Progress(frames=400, updates=200, evals=2)
        >>> state = progress.state_dict()
        >>> Progress.from_state_dict({**state, "learn_time_s": 3.0}) == progress
        True
    """

    frames: int = 0  #: frames collected
    updates: int = 0  #: optimizer steps made
    evals: int = 0  #: evaluations made (``frames // logger.eval_iter`` at the last one)
    eval_frames: list[int] = field(default_factory=list)  #: frame of each evaluation
    eval_returns: list[float] = field(default_factory=list)  #: mean return of each
    stopped_by: str | None = None  #: the signal that stopped the run after a checkpoint
    timings: Timings = field(default_factory=Timings, compare=False, repr=False)

    #: the fields a checkpoint holds
    CHECKPOINTED = ("frames", "updates", "evals", "eval_frames", "eval_returns")

    @property
    def updates_per_s(self) -> float:
        """This process's learning speed (:attr:`Timings.updates_per_s`)."""
        return self.timings.updates_per_s

    def state_dict(self) -> dict[str, Any]:
        """The counters in :attr:`CHECKPOINTED`; no timing, no stop signal."""
        return {name: getattr(self, name) for name in self.CHECKPOINTED}

    @classmethod
    def from_state_dict(cls, state: dict[str, Any]) -> Progress:
        """The progress saved in ``state``.

        Checkpoints written before timings were split off also hold ``learn_time_s``,
        ``learn_frames``, ``split``, ``iteration_s`` and ``stopped_by``: those are ignored.

        Raises:
            ValueError: a counter is missing from ``state``.
        """
        missing = [name for name in cls.CHECKPOINTED if name not in state]
        if missing:
            raise ValueError(f"The saved progress lacks {missing} (it holds {sorted(state)}).")
        return cls(**{name: state[name] for name in cls.CHECKPOINTED})
