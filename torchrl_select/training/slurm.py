"""Runs under submitit (``hydra/launcher=slurm`` or ``submitit_local``).

On submitit's preemption signal (``USR2``) the loop finishes its batch and checkpoints; then
:func:`end_stopped_job` raises the signal again for submitit's handler to requeue the job, and
``resume=auto`` on the same command line continues the run. On any other signal (``scancel``
sends SIGTERM) the job returns, so submitit writes its result file.
"""

from __future__ import annotations

import os
import signal
import sys

__all__ = ["end_stopped_job", "preemption_signal", "stop_signals", "under_submitit"]


def under_submitit() -> bool:
    """Whether this process runs a submitit job (submitit's own test: ``SUBMITIT_EXECUTOR``)."""
    return bool(os.environ.get("SUBMITIT_EXECUTOR"))


def preemption_signal() -> signal.Signals:
    """``SIGUSR2``, or what ``SUBMITIT_PREEMPT_SIGNAL`` names (``JobEnvironment.USR_SIG``)."""
    name = "USR2"
    if under_submitit():
        from submitit import JobEnvironment

        name = JobEnvironment.USR_SIG
    return signal.Signals[f"SIG{name}"]


def stop_signals() -> tuple[signal.Signals, ...]:
    """What makes the loop finish its batch, checkpoint and stop: SIGINT, SIGTERM and
    :func:`preemption_signal` (outside submitit too: ``sbatch --signal=USR2@...``)."""
    return signal.SIGINT, signal.SIGTERM, preemption_signal()


def end_stopped_job(stopped_by: str, resume: str | None) -> None:
    """Ends a submitit job that signal ``stopped_by`` stopped after its checkpoint: returns,
    except on the preemption signal with ``resume`` set, where submitit's handler requeues the
    job and exits (or raises ``UncompletedJobError`` past ``max_num_timeout``)."""
    sig = preemption_signal()
    if stopped_by != sig.name:
        return
    if not resume:
        why = "its command line has no resume=auto, so it would start over"
    elif not callable(signal.getsignal(sig)):
        why = f"no submitit handler for {sig.name} is installed"
    else:
        print(f"submitit: handing {sig.name} to submitit to requeue this job.", file=sys.stderr)
        signal.raise_signal(sig)  # submitit's checkpoint_and_try_requeue: requeues and exits
        return
    print(
        f"submitit: job not requeued: {why}; relaunch the sweep with resume=auto.", file=sys.stderr
    )
