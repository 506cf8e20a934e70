"""Image sets: images with their object masks, paired by stem, validated and loaded.

An *image set* is a folder with ``images/`` and ``masks/``; an image and its mask share a
stem (``images/horse001.jpg`` ↔ ``masks/horse001.png``). DAVIS-style video folders
(``<seq>/frames/*`` + ``<seq>/masks/*``) open as an image set whose items are grouped by
sequence (:meth:`ImageSet.open_frames`).

Files are read by :mod:`brainprog.datasets.readers`, whose rules and one-line errors apply.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from brainprog.datasets.readers import (
    SEQUENCE_FRAMES,
    SEQUENCE_MASKS,
    ErrorPolicy,
    ItemError,
    OnError,
    is_sequence,
    list_images,
    read_mask,
    read_rgb,
)
from brainprog.errors import ConfigError, DataError

__all__ = ["ImageItem", "ImageSet"]


def _check_resolution(resolution: Sequence[int] | None) -> tuple[int, int] | None:
    if resolution is None:
        return None
    if len(resolution) != 2 or not all(isinstance(v, (int, np.integer)) and v > 0 for v in resolution):
        raise ConfigError(f"resolution must be (width, height) with two positive integers, got {resolution!r}")
    return int(resolution[0]), int(resolution[1])


@dataclass(frozen=True)
class ImageItem:
    """One image of a set with its mask.

    Attributes
    ----------
    stem : str
        Unique key of the item (``horse001``; ``<seq>/<frame>`` for video frames).
    image_path, mask_path : Path
        The two files.
    group : str
        Items of one group always share a fold: the sequence for video frames, the stem
        itself for still images.
    """

    stem: str
    image_path: Path
    mask_path: Path
    group: str


def _images_by_stem(folder: Path) -> dict[str, list[Path]]:
    """Image files of ``folder`` by stem (see :func:`~brainprog.datasets.readers.list_images`)."""
    by_stem: dict[str, list[Path]] = {}
    for path in list_images(folder):
        by_stem.setdefault(path.stem, []).append(path)
    return by_stem


def _require_dir(path: Path, what: str) -> None:
    if not path.is_dir():
        raise DataError(f"{path}: {what} folder not found")


class ImageSet:
    """An ordered collection of :class:`ImageItem` with validation and loading.

    Build one with :meth:`open` (``images/`` + ``masks/``) or :meth:`open_frames`
    (DAVIS-style sequences). With ``on_error="skip"`` a bad item is dropped with a
    :class:`SkippedItemWarning` and recorded in :attr:`skipped` as ``(path, reason)``;
    with ``"raise"`` (the default) the first bad item raises :class:`DataError`.

    Pairing is checked when the set is opened; the content of the files (decodable,
    same size, binary, non-empty mask) when an item is loaded, or for all items at once
    by :meth:`validate`.
    """

    def __init__(
        self,
        items: Sequence[ImageItem],
        *,
        root: Path,
        on_error: OnError = "raise",
        skipped: Sequence[tuple[Path, str]] = (),
    ):
        self.root = Path(root)
        self.errors = ErrorPolicy(on_error)
        self.errors.skipped.extend(skipped)
        self.items: tuple[ImageItem, ...] = tuple(sorted(items, key=lambda item: item.stem))
        stems = [item.stem for item in self.items]
        if len(set(stems)) != len(stems):
            raise ValueError("item stems must be unique")

    @property
    def on_error(self) -> OnError:
        return self.errors.on_error

    @property
    def skipped(self) -> list[tuple[Path, str]]:
        """Bad items dropped so far, as ``(path, reason)``."""
        return self.errors.skipped

    # -- construction -----------------------------------------------------------------

    @classmethod
    def open(cls, root: str | Path, *, on_error: OnError = "raise") -> ImageSet:
        """Open the image set in ``root`` (a folder with ``images/`` and ``masks/``).

        Parameters
        ----------
        root : str or Path
            The set's folder.
        on_error : {"raise", "skip"}
            What to do with an image without mask, a mask without image or two files
            with one stem.

        Raises
        ------
        DataError
            ``root``, ``images/`` or ``masks/`` is missing, an item is unpaired
            (``on_error="raise"``), or no item is left.
        """
        root = Path(root)
        _require_dir(root, "image set")
        image_set = cls([], root=root, on_error=on_error)
        image_set._add_pairs(root / "images", root / "masks", group=None)
        image_set._require_items(f"no image-mask pairs in {root / 'images'}")
        return image_set

    @classmethod
    def open_frames(
        cls,
        videos_root: str | Path,
        *,
        sequences: Sequence[str] | None = None,
        every: int = 1,
        on_error: OnError = "raise",
    ) -> ImageSet:
        """Open the frames of DAVIS-style sequences as one grouped image set.

        Each sequence is a folder ``videos_root/<seq>/`` with ``frames/`` and ``masks/``
        (same stems, e.g. ``00000.jpg`` and ``00000.png``). Item stems are
        ``"<seq>/<frame stem>"`` and the group of an item is ``<seq>``.

        Parameters
        ----------
        videos_root : str or Path
            Folder holding the sequence folders.
        sequences : sequence of str, optional
            Sequence folder names to use; default: every sub-folder that has ``frames/``
            (other sub-folders are ignored).
        every : int
            Keep every ``every``-th frame of each sequence, starting with the first.
        on_error : {"raise", "skip"}
            As in :meth:`open`.

        Raises
        ------
        DataError
            A folder is missing, a frame is unpaired (``on_error="raise"``), or no
            frame is found.
        """
        videos_root = Path(videos_root)
        _require_dir(videos_root, "videos")
        if not isinstance(every, (int, np.integer)) or every < 1:
            raise ConfigError(f"every must be a positive integer, got {every!r}")
        if sequences is None:
            names = [p.name for p in sorted(videos_root.iterdir()) if is_sequence(p)]
        else:
            names = list(sequences)
            for name in names:
                _require_dir(videos_root / name, "sequence")
        image_set = cls([], root=videos_root, on_error=on_error)
        for name in names:
            image_set._add_pairs(
                videos_root / name / SEQUENCE_FRAMES,
                videos_root / name / SEQUENCE_MASKS,
                group=name,
                every=int(every),
            )
        image_set._require_items(f"no sequence with frames and masks in {videos_root}")
        return image_set

    def _add_pairs(self, images_dir: Path, masks_dir: Path, *, group: str | None, every: int = 1) -> None:
        _require_dir(images_dir, images_dir.name + "/")
        _require_dir(masks_dir, masks_dir.name + "/")
        images = _images_by_stem(images_dir)
        masks = _images_by_stem(masks_dir)
        items = []
        for stem in sorted(images)[::every]:
            image_paths = images[stem]
            mask_paths = masks.get(stem, [])
            if len(image_paths) > 1:
                names = ", ".join(p.name for p in image_paths)
                self._fail(ItemError(image_paths[0], f"several images with stem {stem!r}: {names}"))
            elif len(mask_paths) > 1:
                names = ", ".join(p.name for p in mask_paths)
                self._fail(ItemError(mask_paths[0], f"several masks with stem {stem!r}: {names}"))
            elif not mask_paths:
                self._fail(ItemError(image_paths[0], f"no mask with stem {stem!r} in {masks_dir}"))
            else:
                key = stem if group is None else f"{group}/{stem}"
                items.append(ImageItem(key, image_paths[0], mask_paths[0], key if group is None else group))
        for stem in sorted(set(masks) - set(images)):
            self._fail(ItemError(masks[stem][0], f"no image with stem {stem!r} in {images_dir}"))
        self.items = tuple(sorted(self.items + tuple(items), key=lambda item: item.stem))

    def _fail(self, error: ItemError) -> None:
        self.errors.fail(error)

    def _require_items(self, message: str) -> None:
        if self.items:
            return
        if self.skipped:
            message = f"every item was skipped ({len(self.skipped)} bad items)"
        raise DataError(f"{self.root}: {message}")

    # -- access -----------------------------------------------------------------------

    def __len__(self) -> int:
        return len(self.items)

    def __iter__(self) -> Iterator[ImageItem]:
        return iter(self.items)

    def __getitem__(self, index: int) -> ImageItem:
        return self.items[index]

    def __repr__(self) -> str:
        return f"ImageSet({str(self.root)!r}, {len(self)} items, {len(self.skipped)} skipped)"

    @property
    def stems(self) -> list[str]:
        """Item stems, sorted."""
        return [item.stem for item in self.items]

    @property
    def groups(self) -> dict[str, str]:
        """Group of each item, by stem."""
        return {item.stem: item.group for item in self.items}

    def fingerprint(self) -> str:
        """SHA-256 over every item's stem and the bytes of its image and mask (changed data, new print)."""
        digest = hashlib.sha256()
        for item in self.items:
            digest.update(item.stem.encode() + b"\0")
            for path in (item.image_path, item.mask_path):
                try:
                    digest.update(hashlib.sha256(path.read_bytes()).digest())
                except OSError as exc:
                    raise ItemError(path, f"cannot read file ({exc.strerror or exc})") from None
        return digest.hexdigest()

    def skipped_record(self) -> list[dict]:
        """The skipped items as JSON records ``{"path", "reason"}``."""
        return [{"path": None if path is None else str(path), "reason": reason} for path, reason in self.skipped]

    def subset(self, stems: Sequence[str]) -> ImageSet:
        """A new set with only the items named by ``stems`` (e.g. one fold's keys).

        Raises
        ------
        DataError
            A stem is not in this set.
        """
        by_stem = {item.stem: item for item in self.items}
        unknown = [s for s in stems if s not in by_stem]
        if unknown:
            raise DataError(f"{self.root}: {len(unknown)} item(s) not in this image set, e.g. {unknown[0]!r}")
        return ImageSet([by_stem[s] for s in stems], root=self.root, on_error=self.on_error)

    # -- loading ----------------------------------------------------------------------

    def load(self, index: int, *, resolution: Sequence[int] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Load item ``index`` as ``(rgb, mask)``.

        Parameters
        ----------
        index : int
            Position in :attr:`items`.
        resolution : (int, int), optional
            ``(width, height)`` to resize to: the image with ``INTER_AREA``, the mask
            with ``INTER_NEAREST``. Default: native size.

        Returns
        -------
        rgb : numpy.ndarray
            ``uint8`` ``(H, W, 3)``.
        mask : numpy.ndarray
            ``bool`` ``(H, W)``.

        Raises
        ------
        DataError
            The image or mask fails the checks of :func:`read_rgb` / :func:`read_mask`,
            or the mask has no object pixel left after resizing. Always raised, whatever
            ``on_error`` is.
        """
        size = _check_resolution(resolution)
        item = self.items[index]
        rgb = read_rgb(item.image_path)
        mask = read_mask(item.mask_path, shape=rgb.shape)
        if size is None or size == (rgb.shape[1], rgb.shape[0]):
            return rgb, mask
        rgb = cv2.resize(rgb, size, interpolation=cv2.INTER_AREA)
        mask = cv2.resize(mask.view(np.uint8), size, interpolation=cv2.INTER_NEAREST) > 0
        if not mask.any():
            raise ItemError(item.mask_path, f"mask is empty after resizing to {size[0]}x{size[1]}")
        return rgb, mask

    def load_all(self, *, resolution: Sequence[int] | None = None) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """Load every item; returns ``(rgbs, masks)`` aligned with :attr:`items`.

        With ``on_error="skip"`` bad items are dropped from the set (so the lists
        stay aligned with :attr:`items`); with ``"raise"`` the first bad item raises.

        Raises
        ------
        DataError
            A bad item with ``on_error="raise"``, or every item was bad.
        """
        rgbs: list[np.ndarray] = []
        masks: list[np.ndarray] = []

        def keep(rgb: np.ndarray, mask: np.ndarray) -> None:
            rgbs.append(rgb)
            masks.append(mask)

        self._load_each(resolution, keep)
        return rgbs, masks

    def validate(self) -> ImageSet:
        """Load every item once at native size, checking its files; returns ``self``.

        Honours ``on_error`` like :meth:`load_all`; nothing is kept in memory.
        """
        self._load_each(None, lambda rgb, mask: None)
        return self

    def _load_each(self, resolution: Sequence[int] | None, consume: Callable[[np.ndarray, np.ndarray], None]) -> None:
        """Load every item, pass it to ``consume``; drop (or raise on) bad items."""
        good = []
        for index, item in enumerate(self.items):
            try:
                rgb, mask = self.load(index, resolution=resolution)
            except ItemError as error:
                self._fail(error)
                continue
            consume(rgb, mask)
            good.append(item)
        self.items = tuple(good)
        self._require_items("no image-mask pairs")
