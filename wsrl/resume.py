"""Resume inside a job: a long run saves its complete state and continues from it after a kill.

Clusters kill jobs (time limits, preemption, node failures). The training stages
(train-expert, pretrain, warmstart, PPO) save everything their future depends on every
`resume.every_steps` env steps, and at once on SIGTERM (which SLURM sends before it kills):
agent, optimisers, every RNG stream, the training env's simulator state, the evaluation rows,
the logged running sums, the step, and the replay buffer. A restarted job with the same
settings continues from there, bit-identical to a run that was never interrupted; one with
other settings refuses the state with a message. Success removes it.

The state lives in a `.resume/` directory next to the job's outputs, which Snakemake does not
own (it deletes a failed job's outputs): `state.pt` (the latest state) and the replay buffer
as append-only chunks `buffer-<n>.pt`, each the rows added since the previous save, so a save
costs the new rows, not the whole buffer. Outputs a run writes before its end (expert
snapshots, analysis checkpoints) are staged in `.resume/outputs/` and moved into place at the end.
"""

from __future__ import annotations

import os
import shutil
import signal
from pathlib import Path

from wsrl.io import CheckpointError, load_torch, save_torch

RESUME_DIR = ".resume"
_stop = {"requested": False}


class Preempted(RuntimeError):
    """SIGTERM arrived: the run saved its state and stops; the job's retry continues from it."""


def install_signal_handler() -> None:
    """SIGTERM sets a flag the training loops check after every env step (saving, then stopping)."""

    def handler(signum, frame):
        _stop["requested"] = True

    signal.signal(signal.SIGTERM, handler)


def stop_requested() -> bool:
    return _stop["requested"]


class Resume:
    """The resume state of one job, in `<directory>/.resume/`."""

    def __init__(self, directory: str | Path, settings: dict, every_steps: int, label: str):
        self.directory = Path(directory) / RESUME_DIR
        self.settings, self.every_steps, self.label = settings, every_steps, label
        self.chunks = 0  # buffer chunks the saved state counts
        self._saved_mark = 0  # buffer rows the saved state holds
        self._next: int | None = None  # the step of the next save (every_steps after the first check)

    @property
    def state_path(self) -> Path:
        return self.directory / "state.pt"

    def chunk_path(self, n: int) -> Path:
        return self.directory / f"buffer-{n}.pt"

    def staged(self, name: str) -> Path:
        """Where an output written before the run's end waits (it survives a failed job)."""
        return self.directory / "outputs" / name

    def due(self, step: int) -> bool:
        if self._next is None:
            self._next = step + self.every_steps
        return step >= self._next or stop_requested()

    # --- saving ------------------------------------------------------------------------------------
    def save(self, state: dict, buffer=None) -> None:
        """Write the buffer rows added since the last save, then the state that counts them (atomically)."""
        first, rows, mark = buffer.rows_since(self._saved_mark) if buffer is not None else (0, None, 0)
        if rows is not None and rows.shape[0]:
            save_torch({"first": first, "rows": rows}, self.chunk_path(self.chunks))
            self.chunks += 1
        self._saved_mark = mark
        save_torch({"settings": self.settings, "chunks": self.chunks, "buffer_mark": mark, **state},
                   self.state_path)
        self._next = state["step"] + self.every_steps
        if stop_requested():
            raise Preempted(f"{self.label}: stopped by SIGTERM at step {state['step']}; its state is saved in "
                            f"{self.directory}; rerun the job to continue")

    # --- loading -----------------------------------------------------------------------------------
    def start(self, buffer=None) -> dict | None:
        """The saved state (its buffer chunks written into `buffer`), or None to start from the beginning.

        `buffer` must hold what the run starts with (empty, or the fork's or expert's rows).
        """
        self._saved_mark = buffer.added if buffer is not None else 0
        if not self.state_path.exists():
            shutil.rmtree(self.directory, ignore_errors=True)  # a start that never saved a state
            return None
        state = load_torch(self.state_path, required=("settings", "chunks", "buffer_mark", "step"),
                           what="resume state")
        if state["settings"] != self.settings:
            raise CheckpointError(f"resume state {self.state_path} was saved with other settings than this job's; "
                                  f"delete {self.directory} to start the run over")
        for n in range(state["chunks"]):
            chunk = load_torch(self.chunk_path(n), required=("first", "rows"), what="resume buffer chunk")
            buffer.write_chunk(chunk["first"], chunk["rows"])
        if buffer is not None and buffer.added != state["buffer_mark"]:
            raise CheckpointError(f"resume state {self.state_path}: its buffer chunks hold {buffer.added} rows, the "
                                  f"state counts {state['buffer_mark']}; delete {self.directory} to start over")
        for stale in self.directory.glob("buffer-*.pt"):  # chunks of a save that did not finish
            if int(stale.stem.split("-")[1]) >= state["chunks"]:
                stale.unlink()
        self.chunks, self._saved_mark = state["chunks"], state["buffer_mark"]
        self._next = state["step"] + self.every_steps
        print(f"[{self.label}] resuming from step {state['step']} ({self.state_path})", flush=True)
        return state

    def place(self, staged_to: dict[str, Path]) -> None:
        """Put the staged outputs in place (hard links: they stay staged until clear(), in case the job
        still fails before its end and Snakemake deletes its outputs)."""
        for name, target in staged_to.items():
            source = self.staged(name)
            if not source.exists():
                raise CheckpointError(f"{self.label}: the staged output {source} is missing; delete {self.directory} "
                                      f"to start the run over")
            target.parent.mkdir(parents=True, exist_ok=True)
            try:
                os.link(source, target)
            except OSError:  # another filesystem
                shutil.copy2(source, target)

    def clear(self) -> None:
        """The job succeeded: its resume state goes."""
        shutil.rmtree(self.directory, ignore_errors=True)
