"""Image stacks: the training or test images of a run at one resolution, as memory-mapped .npy files."""

from __future__ import annotations

import io
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from brainprog.errors import RunDirError
from brainprog.safety import write_atomic

__all__ = ["ImageStack", "ShardStack"]


@dataclass(frozen=True)
class ImageStack:
    """Training or test images at one resolution, stored as .npy files (memory-mapped by workers).

    ``appearance_path``, when set, holds each image's taught back-projection (the ``Iap`` terminal).
    """

    images_path: Path
    masks_path: Path
    appearance_path: Path | None = None

    @classmethod
    def named(cls, folder: Path, name: str, *, appearance: bool = False) -> ImageStack:
        """The stack ``name`` of ``folder``: ``NAME_images.npy``, ``NAME_masks.npy`` (and ``NAME_appearance.npy``)."""
        extra = folder / f"{name}_appearance.npy" if appearance else None
        return cls(folder / f"{name}_images.npy", folder / f"{name}_masks.npy", extra)

    @classmethod
    def write(cls, folder: Path, name: str, images: list, masks: list, *, appearance: list | None = None) -> ImageStack:
        """The stack ``name`` of ``folder`` (:meth:`named`), written (:meth:`save`)."""
        return cls.named(folder, name, appearance=appearance is not None).save(images, masks, appearance=appearance)

    def save(self, images: list, masks: list, *, appearance: list | None = None) -> ImageStack:
        """Write the arrays into this stack's files, each atomically (its folder made); return the stack."""
        self.images_path.parent.mkdir(parents=True, exist_ok=True)
        _atomic_save(self.images_path, np.stack(images).astype(np.uint8))
        _atomic_save(self.masks_path, np.stack(masks).astype(bool))
        if self.appearance_path is not None:
            _atomic_save(self.appearance_path, np.stack(appearance).astype(np.float32))
        return self

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        return _open_stack(self.identity(), str(self.masks_path))

    def appearance(self) -> np.ndarray | None:
        """The memory-mapped ``Iap`` maps (N x H x W float32), or None."""
        if self.appearance_path is None:
            return None
        return _open_stack(self.identity(), str(self.appearance_path))[1]

    def identity(self) -> tuple:
        """Path, inode and modification time of the images file (a rewritten stack is a new one)."""
        status = os.stat(self.images_path)
        return str(self.images_path), status.st_ino, status.st_mtime_ns

    def __len__(self) -> int:
        return len(self.arrays()[1])


@dataclass(frozen=True, eq=False)
class ShardStack:
    """A contiguous shard of an :class:`ImageStack` held in memory (what a cluster worker keeps for a run).

    It reads like an ImageStack (``arrays``, ``appearance``, ``identity``), indexed from 0 within the shard;
    its identity is the source stack's and the shard's first index, so per-image cache keys stay distinct.
    """

    images: np.ndarray
    masks: np.ndarray
    appearance_maps: np.ndarray | None
    source: tuple

    @classmethod
    def of(cls, stack: ImageStack, start: int, stop: int) -> ShardStack:
        images, masks = stack.arrays()
        appearance = stack.appearance()
        return cls(
            np.array(images[start:stop]),
            np.array(masks[start:stop]),
            None if appearance is None else np.array(appearance[start:stop]),
            (*stack.identity(), start),
        )

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        return self.images, self.masks

    def appearance(self) -> np.ndarray | None:
        return self.appearance_maps

    def identity(self) -> tuple:
        return self.source

    def __len__(self) -> int:
        return len(self.masks)


_OPEN_STACKS: dict = {}


def _atomic_save(path: Path, array: np.ndarray) -> None:
    """Write ``array`` as a ``.npy`` file atomically (cells run apart may write the same stack)."""
    buffer = io.BytesIO()
    np.save(buffer, array)
    write_atomic(path, buffer.getbuffer())


def _open_stack(identity: tuple, masks_path: str):
    key = (identity, masks_path)
    if key not in _OPEN_STACKS:
        try:
            _OPEN_STACKS[key] = (np.load(identity[0], mmap_mode="r"), np.load(masks_path, mmap_mode="r"))
        except (OSError, ValueError, EOFError) as exc:
            raise RunDirError(
                f"{identity[0]}: unreadable image stack ({exc.__class__.__name__}: truncated or damaged); "
                f"delete {Path(identity[0]).parent} to rebuild it"
            ) from None
    return _OPEN_STACKS[key]
