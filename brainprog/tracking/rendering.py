"""Annotated frames of a tracked sequence: an mp4 and a strip of thumbnails."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from brainprog.datasets.videos import Frame
from brainprog.tracking.trackers import TrackStep


def annotate(frame: Frame, step: TrackStep) -> np.ndarray:
    """The frame as BGR with the truth (green box / contour), the estimate (red box and
    cross, proto-object contour in yellow) and a status line."""
    image = cv2.cvtColor(frame.rgb, cv2.COLOR_RGB2BGR)
    if frame.truth.mask is not None:
        contours, _ = cv2.findContours(frame.truth.mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        cv2.drawContours(image, contours, -1, (0, 200, 0), 1)
    if frame.truth.box is not None:
        x, y, w, h = (int(round(v)) for v in frame.truth.box)
        cv2.rectangle(image, (x, y), (x + w - 1, y + h - 1), (0, 200, 0), 2)
    if step.mask is not None:
        contours, _ = cv2.findContours(step.mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        cv2.drawContours(image, contours, -1, (0, 230, 255), 1)
    if step.box is not None:
        x, y, w, h = (int(round(v)) for v in step.box)
        cv2.rectangle(image, (x, y), (x + w - 1, y + h - 1), (0, 0, 255), 2)
    if step.position is not None:
        cv2.drawMarker(
            image, (int(round(step.position[0])), int(round(step.position[1]))), (0, 0, 255), cv2.MARKER_CROSS, 16, 2
        )
    status = f"#{frame.index} {step.mode}{' LOST' if step.lost else ''}"
    cv2.putText(image, status, (8, 22), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (0, 0, 0), 3)
    cv2.putText(image, status, (8, 22), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (255, 255, 255), 1)
    return image


class AnnotatedVideo:
    """Writes an annotated mp4 (``mp4v``) and a PNG strip of evenly spaced frames, frame by
    frame as tracking goes (nothing but the strip's thumbnails is kept in memory)."""

    def __init__(
        self,
        video_path: str | Path | None,
        strip_path: str | Path | None,
        *,
        size: tuple[int, int],
        frames: int,
        fps: float = 10.0,
        strip_frames: int = 8,
        thumb_width: int = 320,
    ):
        self.strip_path = None if strip_path is None else Path(strip_path)
        self._writer = None
        if video_path is not None:
            self._writer = cv2.VideoWriter(str(video_path), cv2.VideoWriter_fourcc(*"mp4v"), fps, tuple(size))
        count = min(strip_frames, frames)
        self._wanted = set(np.linspace(0, frames - 1, count).round().astype(int).tolist()) if count > 0 else set()
        self._thumb_size = (thumb_width, max(1, round(thumb_width * size[1] / size[0])))
        self._thumbs: list[np.ndarray] = []
        self._position = 0

    def add(self, frame: Frame, step: TrackStep) -> None:
        """Annotate and write one frame."""
        image = annotate(frame, step)
        if self._writer is not None:
            self._writer.write(image)
        if self._position in self._wanted:
            self._thumbs.append(cv2.resize(image, self._thumb_size, interpolation=cv2.INTER_AREA))
        self._position += 1

    def close(self) -> None:
        """Finish the video and write the strip (rows of four thumbnails)."""
        if self._writer is not None:
            self._writer.release()
        if self.strip_path is not None and self._thumbs:
            per_row = 4
            blank = np.zeros_like(self._thumbs[0])
            rows = [self._thumbs[i : i + per_row] for i in range(0, len(self._thumbs), per_row)]
            rows = [np.hstack(row + [blank] * (per_row - len(row))) for row in rows]
            cv2.imwrite(str(self.strip_path), np.vstack(rows))
