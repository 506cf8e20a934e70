"""Still-image data: reading images and masks, and image sets with validation.

An *image set* is a folder with ``images/`` and ``masks/``; an image and its mask share a
stem (``images/horse001.jpg`` ↔ ``masks/horse001.png``). DAVIS-style video folders
(``<seq>/frames/*`` + ``<seq>/masks/*``) open as an image set whose items are grouped by
sequence (:meth:`ImageSet.open_frames`).

Every problem with a file is reported as a :class:`~brainprog.errors.DataError` whose
message is one line: the file's path, a colon, and what is wrong with it.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import cv2
import numpy as np

from brainprog.errors import ConfigError, DataError

IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff", ".webp")
"""File suffixes (case-insensitive) recognised as images or masks."""

OnError = Literal["raise", "skip"]

_JPEG_SOI = b"\xff\xd8"
_JPEG_EOI = b"\xff\xd9"
# Bytes that may legitimately follow a JPEG's end-of-image marker (padding, camera trailers).
_JPEG_TRAILER_WINDOW = 4096


class ItemError(DataError):
    """A problem with one file of a data set.

    Parameters
    ----------
    path : Path
        The offending file.
    reason : str
        What is wrong with it, one line.
    """

    def __init__(self, path: Path, reason: str):
        super().__init__(f"{path}: {reason}")
        self.path = Path(path)
        self.reason = reason


class SkippedItemWarning(UserWarning):
    """An item of a data set was dropped because ``on_error="skip"``."""


def _read_bytes(path: Path) -> bytes:
    if not path.exists():
        raise ItemError(path, "file not found")
    if not path.is_file():
        raise ItemError(path, "not a file")
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ItemError(path, f"cannot read file ({exc.strerror or exc})") from exc
    if not data:
        raise ItemError(path, "file is empty (0 bytes)")
    return data


def _decode(path: Path, flags: int) -> np.ndarray:
    data = _read_bytes(path)
    if data.startswith(_JPEG_SOI) and _JPEG_EOI not in data[-_JPEG_TRAILER_WINDOW:]:
        raise ItemError(path, "JPEG file is truncated (no end-of-image marker)")
    image = cv2.imdecode(np.frombuffer(data, np.uint8), flags | cv2.IMREAD_IGNORE_ORIENTATION)
    if image is None or image.size == 0:
        raise ItemError(path, "cannot decode image (corrupt file or not an image)")
    return image


def read_rgb(path: str | Path) -> np.ndarray:
    """Read an image file as RGB.

    Grayscale files are replicated to three channels, an alpha channel is dropped and
    16-bit files are scaled to 8 bits. EXIF orientation is ignored, so the pixels are
    those stored in the file, in the same layout as their mask.

    Parameters
    ----------
    path : str or Path
        Any format OpenCV decodes (see :data:`IMAGE_SUFFIXES`).

    Returns
    -------
    numpy.ndarray
        ``uint8`` array of shape ``(H, W, 3)``, channels in RGB order.

    Raises
    ------
    DataError
        The file is missing, empty, truncated or cannot be decoded.
    """
    bgr = _decode(Path(path), cv2.IMREAD_COLOR)
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


def read_mask(path: str | Path, *, shape: tuple[int, ...] | None = None) -> np.ndarray:
    """Read a binary object mask.

    The file is read as 8-bit grayscale. Accepted values are 0 (background) and one
    object value, 255 or 1: a mask whose distinct values are a non-empty-object subset of
    {0, 255} or of {0, 1}. Anything else (JPEG compression noise, label maps, 1/255
    masks) is rejected rather than thresholded.

    Parameters
    ----------
    path : str or Path
        The mask file.
    shape : tuple of int, optional
        The image's ``(H, W[, C])`` shape; the mask must have the same height and width.

    Returns
    -------
    numpy.ndarray
        ``bool`` array of shape ``(H, W)``, True on the object.

    Raises
    ------
    DataError
        The file is missing or unreadable, its size differs from ``shape``, it has no
        object pixels, or it is not binary.
    """
    path = Path(path)
    raw = _decode(path, cv2.IMREAD_GRAYSCALE)
    height, width = raw.shape[:2]
    if shape is not None and (height, width) != tuple(shape[:2]):
        raise ItemError(path, f"mask is {width}x{height} but image is {shape[1]}x{shape[0]}")
    values = [int(v) for v in np.unique(raw)]
    if not (set(values) <= {0, 255} or set(values) <= {0, 1}):
        listing = "" if len(values) > 4 else f" ({', '.join(map(str, values))})"
        raise ItemError(
            path,
            f"mask is not binary: it has {len(values)} distinct values{listing}; expected 0 and 255 (or 0 and 1)",
        )
    if values == [0]:
        raise ItemError(path, "mask is empty (no object pixels)")
    return raw > 0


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


def _image_files(folder: Path) -> dict[str, list[Path]]:
    """Image files of ``folder`` by stem (hidden files and other suffixes ignored)."""
    by_stem: dict[str, list[Path]] = {}
    for path in sorted(folder.iterdir()):
        if path.is_file() and not path.name.startswith(".") and path.suffix.lower() in IMAGE_SUFFIXES:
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
        if on_error not in ("raise", "skip"):
            raise ValueError(f"on_error must be 'raise' or 'skip', got {on_error!r}")
        self.root = Path(root)
        self.on_error: OnError = on_error
        self.items: tuple[ImageItem, ...] = tuple(sorted(items, key=lambda item: item.stem))
        self.skipped: list[tuple[Path, str]] = list(skipped)
        stems = [item.stem for item in self.items]
        if len(set(stems)) != len(stems):
            raise ValueError("item stems must be unique")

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
            names = [p.name for p in sorted(videos_root.iterdir()) if (p / "frames").is_dir()]
        else:
            names = list(sequences)
            for name in names:
                _require_dir(videos_root / name, "sequence")
        image_set = cls([], root=videos_root, on_error=on_error)
        for name in names:
            image_set._add_pairs(
                videos_root / name / "frames",
                videos_root / name / "masks",
                group=name,
                every=int(every),
            )
        image_set._require_items(f"no sequence with frames and masks in {videos_root}")
        return image_set

    def _add_pairs(self, images_dir: Path, masks_dir: Path, *, group: str | None, every: int = 1) -> None:
        _require_dir(images_dir, images_dir.name + "/")
        _require_dir(masks_dir, masks_dir.name + "/")
        images = _image_files(images_dir)
        masks = _image_files(masks_dir)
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
        """Raise ``error``, or record and warn about it when skipping."""
        if self.on_error == "raise":
            raise error
        self.skipped.append((error.path, error.reason))
        warnings.warn(f"skipping {error}", SkippedItemWarning, stacklevel=3)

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
