"""Outputs are written atomically; a missing or corrupt input names its file."""

from __future__ import annotations

import pytest
import torch

from wsrl.io import CheckpointError, atomic_path, load_torch, save_torch


def test_a_failed_write_leaves_nothing_under_the_final_name(tmp_path):
    target = tmp_path / "out" / "table.parquet"
    with pytest.raises(RuntimeError):
        with atomic_path(target) as tmp:
            tmp.write_text("half")
            raise RuntimeError("crash mid-write")
    assert not target.exists()
    assert list(target.parent.iterdir()) == []  # no temp file left behind either


def test_missing_corrupt_and_incomplete_checkpoints_name_the_file(tmp_path):
    missing = tmp_path / "nope.pt"
    with pytest.raises(CheckpointError, match=str(missing)):
        load_torch(missing, what="expert snapshot")
    corrupt = tmp_path / "corrupt.pt"
    corrupt.write_bytes(b"\x80\x02 not a checkpoint")
    with pytest.raises(CheckpointError, match=f"{corrupt}.*unreadable"):
        load_torch(corrupt)
    truncated = tmp_path / "truncated.pt"
    save_torch({"actor": torch.zeros(1000)}, truncated)
    truncated.write_bytes(truncated.read_bytes()[:200])
    with pytest.raises(CheckpointError, match=str(truncated)):
        load_torch(truncated)
    partial = tmp_path / "partial.pt"
    save_torch({"actor": {}}, partial)
    with pytest.raises(CheckpointError, match=rf"{partial} lacks \['critic'\]"):
        load_torch(partial, required=("actor", "critic"))
