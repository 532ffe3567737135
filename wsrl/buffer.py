"""Replay buffer: one preallocated tensor of rows [obs | action | reward | next_obs | not_done].

One row per transition lets a batch be gathered with a single index operation; the
fields are views into the gathered rows. Storage lives on the training device.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import torch

from wsrl.io import CheckpointError


class Batch(NamedTuple):
    obs: torch.Tensor
    action: torch.Tensor
    reward: torch.Tensor  # [B]
    next_obs: torch.Tensor
    not_done: torch.Tensor  # [B]; 0 only on termination, never on time-limit truncation


class ReplayBuffer:
    def __init__(self, obs_dim: int, act_dim: int, capacity: int, device: torch.device | str = "cpu"):
        self.obs_dim, self.act_dim, self.capacity = obs_dim, act_dim, capacity
        self.device = torch.device(device)
        self.row_dim = 2 * obs_dim + act_dim + 2
        self.storage = torch.zeros(capacity, self.row_dim, dtype=torch.float32, device=self.device)
        # Host-side staging row: filled from numpy without per-field tensor allocations.
        self._row = np.zeros(self.row_dim, dtype=np.float32)
        self.size = 0
        self.position = 0
        self.added = 0  # rows ever written: row i sits at position i % capacity until overwritten
        o, a = obs_dim, act_dim
        self._slices = (slice(0, o), slice(o, o + a), o + a, slice(o + a + 1, 2 * o + a + 1), 2 * o + a + 1)

    def add(self, obs, action, reward: float, next_obs, terminated: bool) -> None:
        s_obs, s_act, s_rew, s_next, s_nd = self._slices
        row = self._row
        row[s_obs], row[s_act], row[s_rew], row[s_next] = obs, action, reward, next_obs
        row[s_nd] = 0.0 if terminated else 1.0
        self.storage[self.position] = torch.from_numpy(row)
        self.position = (self.position + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)
        self.added += 1

    def split(self, rows: torch.Tensor) -> Batch:
        s_obs, s_act, s_rew, s_next, s_nd = self._slices
        return Batch(rows[:, s_obs], rows[:, s_act], rows[:, s_rew], rows[:, s_next], rows[:, s_nd])

    def sample(self, batch_size: int, generator: torch.Generator) -> Batch:
        index = torch.randint(0, self.size, (batch_size,), generator=generator, device=self.device)
        return self.split(torch.index_select(self.storage, 0, index))

    # --- persistence: transitions in insertion order, oldest first ---------------------------
    def ordered(self) -> torch.Tensor:
        if self.size < self.capacity:
            return self.storage[: self.size]
        return torch.cat([self.storage[self.position :], self.storage[: self.position]])

    def state_dict(self) -> dict:
        return {"obs_dim": self.obs_dim, "act_dim": self.act_dim, "rows": self.ordered().cpu().clone()}

    def load_rows(self, rows: torch.Tensor, source: str = "buffer") -> None:
        """Append saved transitions (keeping the most recent if they exceed the capacity)."""
        if rows.dim() != 2 or rows.shape[1] != self.row_dim:
            raise CheckpointError(f"{source}: rows of shape {tuple(rows.shape)} do not fit obs {self.obs_dim}, "
                             f"action {self.act_dim}")
        rows = rows[-self.capacity :].to(self.device)
        for start in range(0, rows.shape[0], 65536):
            chunk = rows[start : start + 65536]
            end = self.position + chunk.shape[0]
            if end <= self.capacity:
                self.storage[self.position : end] = chunk
            else:
                first = self.capacity - self.position
                self.storage[self.position :] = chunk[:first]
                self.storage[: chunk.shape[0] - first] = chunk[first:]
            self.position = end % self.capacity
            self.size = min(self.size + chunk.shape[0], self.capacity)
            self.added += chunk.shape[0]

    def load_state_dict(self, state: dict, source: str = "buffer") -> None:
        if (state["obs_dim"], state["act_dim"]) != (self.obs_dim, self.act_dim):
            raise CheckpointError(
                f"{source}: buffer dims (obs {state['obs_dim']}, action {state['act_dim']}) differ from "
                f"this env's (obs {self.obs_dim}, action {self.act_dim})"
            )
        self.size = self.position = self.added = 0
        self.load_rows(state["rows"], source)

    # --- resume: the rows added since a mark, written back at their own positions ----------------------
    def rows_since(self, mark: int) -> tuple[int, torch.Tensor, int]:
        """(index of the first row, rows, new mark) of the rows added since `mark` that are still stored."""
        first = max(mark, self.added - self.capacity)
        positions = torch.arange(first, self.added, device=self.device) % self.capacity
        return first, self.storage[positions].cpu().clone(), self.added

    def write_chunk(self, first: int, rows: torch.Tensor) -> None:
        """Write rows saved by rows_since back at their positions, as if added again."""
        if first < self.added - self.capacity or first > self.added:
            raise CheckpointError(f"a resume buffer chunk starts at row {first}; the buffer holds {self.added}")
        positions = torch.arange(first, first + rows.shape[0], device=self.device) % self.capacity
        self.storage[positions] = rows.to(self.device)
        self.added = first + rows.shape[0]
        self.size = min(self.added, self.capacity)
        self.position = self.added % self.capacity
