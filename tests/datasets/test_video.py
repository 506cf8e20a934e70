"""Video input: the three layouts, streaming, and every DataError case, on real files."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from brainprog.datasets.videos import GroundTruth, open_video
from brainprog.errors import DataError
from brainprog.geometry import box_from_mask, centre, mask_centroid

W, H = 48, 32


def frame_image(i: int) -> np.ndarray:
    """BGR frame i: grey level (20 + 10 i) mod 200 with a white 6x4 block at x = 5 + 3 i, y = 7."""
    image = np.full((H, W, 3), (20 + 10 * i) % 200, np.uint8)
    image[7:11, 5 + 3 * i : 11 + 3 * i] = 255
    return image


def block_mask(i: int) -> np.ndarray:
    mask = np.zeros((H, W), np.uint8)
    mask[7:11, 5 + 3 * i : 11 + 3 * i] = 255
    return mask


def write_davis(root: Path, n: int = 4) -> Path:
    (root / "frames").mkdir(parents=True)
    (root / "masks").mkdir()
    for i in range(n):
        cv2.imwrite(str(root / "frames" / f"{i:05d}.png"), frame_image(i))
        cv2.imwrite(str(root / "masks" / f"{i:05d}.png"), block_mask(i))
    return root


def write_mp4(path: Path, n: int = 5) -> Path:
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 10, (W, H))
    for i in range(n):
        writer.write(frame_image(i))
    writer.release()
    return path


def write_otb(root: Path, lines: list[str], n: int = 3) -> Path:
    (root / "img").mkdir(parents=True)
    for i in range(n):
        cv2.imwrite(str(root / "img" / f"{i + 1:04d}.jpg"), frame_image(i)[:, :, 0])
    (root / "groundtruth_rect.txt").write_text("\n".join(lines) + "\n")
    return root


def test_helpers_known_answers():
    mask = np.zeros((10, 10), bool)
    mask[2:5, 3:9] = True
    assert box_from_mask(mask) == (3, 2, 6, 3)
    assert box_from_mask(np.zeros((3, 3), bool)) is None
    assert centre((3, 2, 6, 3)) == (5.5, 3.0)
    assert centre((4, 4, 1, 1)) == (4.0, 4.0)
    assert mask_centroid(mask) == (5.5, 3.0)
    assert GroundTruth.from_mask(mask).centre == (5.5, 3.0)
    assert GroundTruth(box=(0, 0, 3, 5)).centre == (1.0, 2.0)
    assert not GroundTruth().has_object and GroundTruth().centre is None


def test_davis_folder_streams_frames_and_masks(tmp_path):
    source = open_video(write_davis(tmp_path / "seq"))
    assert (len(source), source.name, source.size, source.annotated) == (4, "seq", (W, H), True)
    frames = iter(source)
    assert not isinstance(frames, (list, tuple))  # a generator: one frame at a time
    first = next(frames)
    assert first.index == 0 and first.rgb.shape == (H, W, 3) and first.rgb.dtype == np.uint8
    assert tuple(first.rgb[0, 0]) == (20, 20, 20)
    assert first.truth.box == (5, 7, 6, 4) and first.truth.mask.dtype == bool
    rest = list(frames)
    assert [f.index for f in rest] == [1, 2, 3]
    assert rest[-1].truth.box == (14, 7, 6, 4) and rest[-1].truth.centre == (16.5, 8.5)
    assert len(list(source)) == 4 and source.skipped == 0  # iterable again


def test_shared_davis_sequence_opens(shared_data):
    source = open_video(shared_data / "videos" / "davis2016-car-shadow")
    assert len(source) == 40 and source.size == (854, 480)


def test_video_file_with_boxes_csv(tmp_path):
    video = write_mp4(tmp_path / "clip.mp4")
    boxes = tmp_path / "boxes.csv"
    boxes.write_text("frame,x,y,w,h\n" + "".join(f"{i},{5 + 3 * i},7,6,4\n" for i in range(5)))
    source = open_video(video, boxes=boxes)
    assert (len(source), source.name, source.size) == (5, "clip", (W, H))
    frames = list(source)
    assert [f.truth.box for f in frames][2] == (11.0, 7.0, 6.0, 4.0)
    assert frames[2].truth.mask is None and frames[2].truth.centre == (13.5, 8.5)
    assert abs(int(frames[3].rgb[0, 0, 0]) - 50) <= 8  # decoded, lossy codec


def test_video_file_with_mask_folder_and_sidecars(tmp_path):
    video = write_mp4(tmp_path / "clip.mp4", n=3)
    masks = tmp_path / "clip_masks"
    masks.mkdir()
    for i in range(3):
        cv2.imwrite(str(masks / f"m{i}.png"), block_mask(i))
    explicit = list(open_video(video, masks=masks))
    assert explicit[1].truth.box == (8, 7, 6, 4)
    sidecar = open_video(video)  # finds clip_masks/ by itself
    assert sidecar.annotated and [f.truth.box for f in sidecar] == [f.truth.box for f in explicit]
    (tmp_path / "clip.csv").write_text("frame,x,y,w,h\n0,1,1,2,2\n")
    with pytest.raises(DataError, match="both clip_masks/ and clip.csv"):
        open_video(video)


def test_video_file_without_annotations(tmp_path):
    source = open_video(write_mp4(tmp_path / "bare.avi", n=2))
    assert not source.annotated
    assert all(f.truth == GroundTruth() for f in source)


def test_otb_layout_comma_and_whitespace(tmp_path):
    source = open_video(write_otb(tmp_path / "otb", ["5,7,6,4", "8\t7 6  4", "0,0,0,0"]))
    frames = list(source)
    assert [f.truth.box for f in frames] == [(5.0, 7.0, 6.0, 4.0), (8.0, 7.0, 6.0, 4.0), None]
    assert frames[0].rgb.shape == (H, W, 3)  # grey JPEGs come out RGB
    nan = open_video(write_otb(tmp_path / "otb2", ["5,7,6,4", "NaN,NaN,NaN,NaN", "1,1,2,2"]))
    assert [f.truth.has_object for f in nan] == [True, False, True]


# -- errors ----------------------------------------------------------------------------------


def test_missing_path_and_not_a_video(tmp_path):
    with pytest.raises(DataError, match="no such video file or sequence folder"):
        open_video(tmp_path / "nope")
    text = tmp_path / "notes.txt"
    text.write_text("hello")
    with pytest.raises(DataError, match="notes.txt: not a video file"):
        open_video(text)
    fake = tmp_path / "fake.mp4"
    fake.write_bytes(b"not a video at all")
    with pytest.raises(DataError, match="fake.mp4: OpenCV cannot open"):
        open_video(fake)


def test_davis_missing_mask_names_the_frame(tmp_path):
    root = write_davis(tmp_path / "seq")
    (root / "masks" / "00002.png").unlink()
    with pytest.raises(DataError, match=r"00002\.png: missing annotation: no mask with stem"):
        open_video(root)
    with pytest.warns(UserWarning):
        source = open_video(root, on_error="skip")
    assert len(source) == 3 and source.skipped == 1
    assert [f.index for f in source] == [0, 1, 3]


def test_davis_mask_without_frame(tmp_path):
    root = write_davis(tmp_path / "seq")
    cv2.imwrite(str(root / "masks" / "00009.png"), block_mask(0))
    with pytest.raises(DataError, match=r"00009\.png: mask has no frame .*4 frames, 5 masks"):
        open_video(root)


def test_mismatched_counts(tmp_path):
    video = write_mp4(tmp_path / "clip.mp4", n=3)
    masks = tmp_path / "masks"
    masks.mkdir()
    for i in range(2):
        cv2.imwrite(str(masks / f"{i}.png"), block_mask(i))
    with pytest.raises(DataError, match="masks: 3 frames but 2 masks"):
        open_video(video, masks=masks)
    with pytest.warns(UserWarning):
        source = open_video(video, masks=masks, on_error="skip")
    assert len(source) == 2 and source.skipped == 1 and len(list(source)) == 2
    otb = write_otb(tmp_path / "otb", ["5,7,6,4", "5,7,6,4"])
    with pytest.raises(DataError, match="groundtruth_rect.txt: 3 frames but 2 boxes"):
        open_video(otb)


def test_unreadable_frame(tmp_path):
    root = write_davis(tmp_path / "seq")
    (root / "frames" / "00001.png").write_bytes(b"garbage")
    source = open_video(root)
    with pytest.raises(DataError, match=r"00001\.png: cannot decode image"):
        list(source)
    skipping = open_video(root, on_error="skip")
    with pytest.warns(UserWarning):
        indices = [f.index for f in skipping]
    assert indices == [0, 2, 3] and skipping.skipped == 1


def test_truncated_video_file(tmp_path):
    writer = cv2.VideoWriter(str(tmp_path / "clip.avi"), cv2.VideoWriter_fourcc(*"MJPG"), 10, (W, H))
    for i in range(30):
        writer.write(frame_image(i))
    writer.release()
    data = (tmp_path / "clip.avi").read_bytes()
    cut = tmp_path / "cut.avi"
    cut.write_bytes(data[: len(data) // 2])
    source = open_video(cut)
    assert len(source) == 30  # what the header declares
    with pytest.raises(DataError, match=r"cut\.avi: cannot read frame \d+ \(the file declares 30"):
        list(source)
    skipping = open_video(cut, on_error="skip")
    with pytest.warns(UserWarning):
        kept = len(list(skipping))
    assert 0 < kept < 30 and skipping.skipped == 30 - kept


def test_bad_masks(tmp_path):
    root = write_davis(tmp_path / "seq")
    grey = block_mask(1)
    grey[0, 0] = 128
    cv2.imwrite(str(root / "masks" / "00001.png"), grey)
    with pytest.raises(DataError, match=r"00001\.png: mask is not binary: it has 3 distinct"):
        list(open_video(root))
    cv2.imwrite(str(root / "masks" / "00001.png"), np.zeros((H + 1, W), np.uint8))
    with pytest.raises(DataError, match=r"00001\.png: mask is 48x33 but image is 48x32"):
        list(open_video(root))
    cv2.imwrite(str(root / "masks" / "00001.png"), np.zeros((H, W), np.uint8))
    empty = list(open_video(root))[1].truth  # an empty mask means the object is absent
    assert empty.box is None and not empty.has_object


@pytest.mark.parametrize(
    "text, message",
    [
        ("frame,x,y,w,h\n0,1,2,3,4\n1,1,2,three,4\n", r"boxes\.csv: line 3: expected 'frame,x,y,w,h'"),
        ("frame,x,y,w,h\n0,1,2,3\n", r"line 2: expected"),
        ("frame,x,y\n0,1,2\n", r"line 1: expected the header 'frame,x,y,w,h'"),
        ("frame,x,y,w,h\n0,1,2,3,4\n0,1,2,3,4\n", r"line 3: frame 0 appears twice"),
        ("frame,x,y,w,h\n-1,1,2,3,4\n", r"line 2: frame index -1 is negative"),
        ("frame,x,y,w,h\n0,1,2,3,4\n2,1,2,3,4\n", r"missing annotation: no row for frame 1"),
        ("frame,x,y,w,h\n0,1,2,3,4\n1,1,2,3,4\n2,1,2,3,4\n9,1,2,3,4\n", r"box for frame 9 but the video has 3 frames"),
    ],
)
def test_malformed_boxes_csv(tmp_path, text, message):
    video = write_mp4(tmp_path / "clip.mp4", n=3)
    boxes = tmp_path / "boxes.csv"
    boxes.write_text(text)
    with pytest.raises(DataError, match=message):
        open_video(video, boxes=boxes)


def test_missing_csv_row_is_skipped_when_asked(tmp_path):
    video = write_mp4(tmp_path / "clip.mp4", n=3)
    boxes = tmp_path / "boxes.csv"
    boxes.write_text("frame,x,y,w,h\n0,1,2,3,4\n2,1,2,3,4\n")
    with pytest.warns(UserWarning):
        source = open_video(video, boxes=boxes, on_error="skip")
    assert [f.index for f in source] == [0, 2] and source.skipped == 1


def test_malformed_otb_line(tmp_path):
    otb = write_otb(tmp_path / "otb", ["5,7,6,4", "5;7;6;4", "5,7,6,4"])
    with pytest.raises(DataError, match=r"groundtruth_rect\.txt: line 2: expected four numbers"):
        open_video(otb)


def test_frame_size_change_is_reported(tmp_path):
    root = write_davis(tmp_path / "seq")
    cv2.imwrite(str(root / "frames" / "00002.png"), np.zeros((H, W + 2, 3), np.uint8))
    with pytest.raises(DataError, match=r"00002\.png: frame is 50x32 but the sequence is 48x32"):
        list(open_video(root))


def test_masks_and_boxes_together_are_refused(tmp_path):
    with pytest.raises(DataError, match="either masks or boxes"):
        open_video(tmp_path, masks=tmp_path, boxes=tmp_path / "b.csv")
