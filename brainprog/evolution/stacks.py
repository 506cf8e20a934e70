"""Image stacks: the training or test images of a run at one resolution, as memory-mapped .npy files."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from brainprog.errors import RunDirError


@dataclass(frozen=True)
class ImageStack:
    """Training or test images at one resolution, stored as .npy files (memory-mapped by workers).

    ``appearance_path``, when set, holds each image's taught back-projection (the ``Iap`` terminal).
    """

    images_path: Path
    masks_path: Path
    appearance_path: Path | None = None

    @classmethod
    def write(cls, folder: Path, name: str, images: list, masks: list, *, appearance: list | None = None) -> ImageStack:
        folder.mkdir(parents=True, exist_ok=True)
        extra = None if appearance is None else folder / f"{name}_appearance.npy"
        stack = cls(folder / f"{name}_images.npy", folder / f"{name}_masks.npy", extra)
        _atomic_save(stack.images_path, np.stack(images).astype(np.uint8))
        _atomic_save(stack.masks_path, np.stack(masks).astype(bool))
        if extra is not None:
            _atomic_save(extra, np.stack(appearance).astype(np.float32))
        return stack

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


_OPEN_STACKS: dict = {}


def _atomic_save(path: Path, array: np.ndarray) -> None:
    tmp = path.with_name(path.stem + ".tmp.npy")
    np.save(tmp, array)
    os.replace(tmp, path)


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
