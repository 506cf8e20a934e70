"""Image and mask reading, image sets, DAVIS frame sets: real files written to tmp_path."""

from pathlib import Path

import cv2
import numpy as np
import pytest

from brainprog.datasets.images import ImageSet
from brainprog.datasets.readers import SkippedItemWarning, read_mask, read_rgb
from brainprog.errors import ConfigError, DataError


def write_pair(root: Path, stem: str, *, size=(40, 30), image_ext=".jpg", mask_ext=".png"):
    """Write images/<stem><image_ext> and a 0/255 mask with a central box."""
    width, height = size
    (root / "images").mkdir(parents=True, exist_ok=True)
    (root / "masks").mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(len(stem))
    image = rng.integers(0, 256, (height, width, 3), dtype=np.uint8)
    mask = np.zeros((height, width), np.uint8)
    mask[height // 4 : 3 * height // 4, width // 4 : 3 * width // 4] = 255
    image_path = root / "images" / f"{stem}{image_ext}"
    mask_path = root / "masks" / f"{stem}{mask_ext}"
    cv2.imwrite(str(image_path), image)
    cv2.imwrite(str(mask_path), mask)
    return image_path, mask_path


def make_set(root: Path, n: int = 3) -> Path:
    for i in range(n):
        write_pair(root, f"img{i:02d}")
    return root


# -- read_rgb ------------------------------------------------------------------------


def test_read_rgb_converts_bgr_to_rgb(tmp_path):
    path = tmp_path / "blue.png"
    bgr = np.zeros((5, 7, 3), np.uint8)
    bgr[..., 0] = 200
    cv2.imwrite(str(path), bgr)
    rgb = read_rgb(path)
    assert rgb.dtype == np.uint8 and rgb.shape == (5, 7, 3)
    assert (rgb[..., 2] == 200).all() and (rgb[..., :2] == 0).all()


def test_read_rgb_grayscale_and_rgba(tmp_path):
    gray = tmp_path / "gray.png"
    cv2.imwrite(str(gray), np.full((4, 6), 90, np.uint8))
    rgba = tmp_path / "rgba.png"
    cv2.imwrite(str(rgba), np.dstack([np.full((4, 6), v, np.uint8) for v in (10, 20, 30, 0)]))
    assert read_rgb(gray).shape == (4, 6, 3) and (read_rgb(gray) == 90).all()
    assert read_rgb(rgba)[0, 0].tolist() == [30, 20, 10]


@pytest.mark.parametrize("ext", [".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff", ".webp"])
def test_read_rgb_common_formats(tmp_path, ext):
    path = tmp_path / f"x{ext}"
    cv2.imwrite(str(path), np.full((8, 9, 3), 128, np.uint8))
    assert read_rgb(path).shape == (8, 9, 3)


def test_read_rgb_missing_file(tmp_path):
    path = tmp_path / "nope.jpg"
    with pytest.raises(DataError, match="nope.jpg: file not found"):
        read_rgb(path)


def test_read_rgb_empty_file(tmp_path):
    path = tmp_path / "empty.png"
    path.write_bytes(b"")
    with pytest.raises(DataError, match="empty.png: file is empty"):
        read_rgb(path)


def test_read_rgb_corrupt_file(tmp_path):
    path = tmp_path / "junk.jpg"
    path.write_bytes(b"this is not an image at all" * 10)
    with pytest.raises(DataError, match="junk.jpg: cannot decode image"):
        read_rgb(path)


def test_read_rgb_truncated_jpeg(tmp_path):
    path = tmp_path / "cut.jpg"
    cv2.imwrite(str(path), np.random.default_rng(0).integers(0, 256, (64, 64, 3), dtype=np.uint8))
    data = path.read_bytes()
    path.write_bytes(data[: len(data) * 2 // 3])
    with pytest.raises(DataError, match="cut.jpg: JPEG file is truncated"):
        read_rgb(path)


# -- read_mask -----------------------------------------------------------------------


def write_mask(path: Path, mask: np.ndarray) -> Path:
    cv2.imwrite(str(path), mask)
    return path


def test_read_mask_0_255_and_0_1(tmp_path):
    mask = np.zeros((6, 5), np.uint8)
    mask[2:4, 1:3] = 255
    wide = read_mask(write_mask(tmp_path / "a.png", mask), shape=(6, 5, 3))
    narrow = read_mask(write_mask(tmp_path / "b.png", mask // 255))
    assert wide.dtype == bool and wide.sum() == 4
    assert (wide == narrow).all()


def test_read_mask_all_object_is_valid(tmp_path):
    assert read_mask(write_mask(tmp_path / "full.png", np.full((3, 3), 255, np.uint8))).all()


def test_read_mask_size_mismatch(tmp_path):
    path = write_mask(tmp_path / "m.png", np.full((80, 120), 255, np.uint8))
    with pytest.raises(DataError) as info:
        read_mask(path, shape=(200, 250, 3))
    assert str(info.value) == f"{path}: mask is 120x80 but image is 250x200"


def test_read_mask_empty(tmp_path):
    path = write_mask(tmp_path / "m.png", np.zeros((10, 10), np.uint8))
    with pytest.raises(DataError) as info:
        read_mask(path)
    assert str(info.value) == f"{path}: mask is empty (no object pixels)"


def test_read_mask_non_binary_counts_values(tmp_path):
    mask = np.repeat(np.arange(37, dtype=np.uint8)[None, :] * 7, 4, axis=0)
    path = write_mask(tmp_path / "m.png", mask)
    with pytest.raises(DataError) as info:
        read_mask(path)
    message = str(info.value)
    assert message.startswith(f"{path}: mask is not binary: it has 37 distinct values;")
    assert "expected 0 and 255" in message and "\n" not in message


@pytest.mark.parametrize("low, high", [(1, 255), (0, 128)])
def test_read_mask_two_wrong_values(tmp_path, low, high):
    mask = np.full((4, 4), low, np.uint8)
    mask[:2] = high
    with pytest.raises(DataError, match=rf"2 distinct values \({low}, {high}\)"):
        read_mask(write_mask(tmp_path / "m.png", mask))


def test_read_mask_missing(tmp_path):
    with pytest.raises(DataError, match="gone.png: file not found"):
        read_mask(tmp_path / "gone.png")


# -- ImageSet.open -------------------------------------------------------------------


def test_open_pairs_items_sorted_by_stem(tmp_path):
    write_pair(tmp_path, "b", image_ext=".png", mask_ext=".bmp")
    write_pair(tmp_path, "a", image_ext=".tif")
    write_pair(tmp_path, "c", image_ext=".webp")
    (tmp_path / "images" / "notes.txt").write_text("not an image")
    image_set = ImageSet.open(tmp_path)
    assert image_set.stems == ["a", "b", "c"]
    assert [item.group for item in image_set] == ["a", "b", "c"]
    assert image_set[1].mask_path.name == "b.bmp"
    assert len(image_set.validate()) == 3


def test_open_missing_folders(tmp_path):
    with pytest.raises(DataError, match="image set folder not found"):
        ImageSet.open(tmp_path / "absent")
    (tmp_path / "images").mkdir()
    with pytest.raises(DataError, match=r"masks: masks/ folder not found"):
        ImageSet.open(tmp_path)


def test_open_empty_set(tmp_path):
    (tmp_path / "images").mkdir()
    (tmp_path / "masks").mkdir()
    with pytest.raises(DataError, match="no image-mask pairs"):
        ImageSet.open(tmp_path)


def test_image_without_mask(tmp_path):
    make_set(tmp_path)
    (tmp_path / "masks" / "img01.png").unlink()
    with pytest.raises(DataError, match=r"img01\.jpg: no mask with stem 'img01'"):
        ImageSet.open(tmp_path)


def test_mask_without_image(tmp_path):
    make_set(tmp_path)
    (tmp_path / "images" / "img02.jpg").unlink()
    with pytest.raises(DataError, match=r"img02\.png: no image with stem 'img02'"):
        ImageSet.open(tmp_path)


def test_two_images_with_one_stem(tmp_path):
    make_set(tmp_path)
    write_pair(tmp_path, "img00", image_ext=".png")
    with pytest.raises(DataError, match="several images with stem 'img00'"):
        ImageSet.open(tmp_path)


def test_skip_unpaired_items(tmp_path):
    make_set(tmp_path, n=5)
    (tmp_path / "masks" / "img01.png").unlink()
    (tmp_path / "images" / "img03.jpg").unlink()
    with pytest.warns(SkippedItemWarning) as record:
        image_set = ImageSet.open(tmp_path, on_error="skip")
    assert len(record) == 2
    assert image_set.stems == ["img00", "img02", "img04"]
    assert [path.name for path, _ in image_set.skipped] == ["img01.jpg", "img03.png"]
    assert "no mask" in image_set.skipped[0][1]


def test_validate_raises_on_bad_content(tmp_path):
    make_set(tmp_path)
    write_mask(tmp_path / "masks" / "img01.png", np.zeros((30, 40), np.uint8))
    image_set = ImageSet.open(tmp_path)
    with pytest.raises(DataError, match=r"img01\.png: mask is empty"):
        image_set.validate()


def test_validate_skips_bad_content(tmp_path):
    make_set(tmp_path, n=5)
    write_mask(tmp_path / "masks" / "img00.png", np.zeros((30, 40), np.uint8))
    write_mask(tmp_path / "masks" / "img02.png", np.full((10, 10), 255, np.uint8))
    (tmp_path / "images" / "img04.jpg").write_bytes(b"\xff\xd8garbage")
    image_set = ImageSet.open(tmp_path, on_error="skip")
    with pytest.warns(SkippedItemWarning):
        image_set.validate()
    assert image_set.stems == ["img01", "img03"]
    reasons = [reason for _, reason in image_set.skipped]
    assert reasons[0].startswith("mask is empty")
    assert reasons[1] == "mask is 10x10 but image is 40x30"
    assert "truncated" in reasons[2]


def test_skip_everything_is_an_error(tmp_path):
    make_set(tmp_path, n=2)
    for path in (tmp_path / "masks").iterdir():
        write_mask(path, np.zeros((30, 40), np.uint8))
    image_set = ImageSet.open(tmp_path, on_error="skip")
    with pytest.warns(SkippedItemWarning), pytest.raises(DataError, match="every item was skipped"):
        image_set.validate()


def test_load_native_and_resized(tmp_path):
    make_set(tmp_path)
    image_set = ImageSet.open(tmp_path)
    rgb, mask = image_set.load(0)
    assert rgb.shape == (30, 40, 3) and rgb.dtype == np.uint8
    assert mask.shape == (30, 40) and mask.dtype == bool
    rgb, mask = image_set.load(0, resolution=(20, 16))
    assert rgb.shape == (16, 20, 3) and mask.shape == (16, 20) and mask.dtype == bool
    big_rgb, big_mask = image_set.load(0, resolution=(80, 60))
    assert big_rgb.shape == (60, 80, 3) and big_mask.sum() == 4 * 300


def test_load_bad_resolution(tmp_path):
    image_set = ImageSet.open(make_set(tmp_path))
    with pytest.raises(ConfigError, match="resolution"):
        image_set.load(0, resolution=(0, 10))


def test_load_mask_vanishing_when_resized(tmp_path):
    write_pair(tmp_path, "tiny")
    mask = np.zeros((30, 40), np.uint8)
    mask[1, 1] = 255
    write_mask(tmp_path / "masks" / "tiny.png", mask)
    with pytest.raises(DataError, match="tiny.png: mask is empty after resizing to 4x3"):
        ImageSet.open(tmp_path).load(0, resolution=(4, 3))


def test_load_all_aligned_after_skip(tmp_path):
    make_set(tmp_path, n=4)
    write_mask(tmp_path / "masks" / "img02.png", np.zeros((30, 40), np.uint8))
    image_set = ImageSet.open(tmp_path, on_error="skip")
    with pytest.warns(SkippedItemWarning):
        rgbs, masks = image_set.load_all(resolution=(20, 15))
    assert len(rgbs) == len(masks) == len(image_set) == 3
    assert all(r.shape == (15, 20, 3) and m.shape == (15, 20) for r, m in zip(rgbs, masks))


def test_subset(tmp_path):
    image_set = ImageSet.open(make_set(tmp_path, n=4))
    assert image_set.subset(["img03", "img01"]).stems == ["img01", "img03"]
    with pytest.raises(DataError, match="not in this image set"):
        image_set.subset(["zzz"])


# -- DAVIS-style frame sets ----------------------------------------------------------


def make_videos(root: Path) -> Path:
    for seq, n in (("seq-a", 5), ("seq-b", 3)):
        for i in range(n):
            write_pair(root / seq, f"{i:05d}", size=(24, 16))
        (root / seq / "images").rename(root / seq / "frames")
    (root / "notes").mkdir()
    return root


def test_open_frames_groups_by_sequence(tmp_path):
    frames = ImageSet.open_frames(make_videos(tmp_path))
    assert len(frames) == 8
    assert frames[0].stem == "seq-a/00000" and frames[0].group == "seq-a"
    assert sorted(set(frames.groups.values())) == ["seq-a", "seq-b"]


def test_open_frames_every_and_sequences(tmp_path):
    frames = ImageSet.open_frames(make_videos(tmp_path), sequences=["seq-a"], every=2)
    assert frames.stems == ["seq-a/00000", "seq-a/00002", "seq-a/00004"]
    with pytest.raises(DataError, match="sequence folder not found"):
        ImageSet.open_frames(tmp_path, sequences=["seq-z"])
    with pytest.raises(ConfigError, match="every"):
        ImageSet.open_frames(tmp_path, every=0)


def test_open_frames_unpaired_frame(tmp_path):
    make_videos(tmp_path)
    (tmp_path / "seq-b" / "masks" / "00001.png").unlink()
    with pytest.raises(DataError, match=r"seq-b/frames/00001\.jpg: no mask"):
        ImageSet.open_frames(tmp_path)
    with pytest.warns(SkippedItemWarning):
        assert len(ImageSet.open_frames(tmp_path, on_error="skip")) == 7


# -- real data -----------------------------------------------------------------------


def test_shipped_horse_sample_validates(sample_dir):
    image_set = ImageSet.open(sample_dir / "weizmann_horse").validate()
    assert len(image_set) == 30 and image_set.skipped == []


def test_shipped_blackswan_sample_validates(sample_dir):
    frames = ImageSet.open_frames(sample_dir).validate()
    assert len(frames) == 25 and set(frames.groups.values()) == {"davis2016-blackswan"}
    rgb, mask = frames.load(0)
    assert rgb.shape == (480, 854, 3) and mask.any()


def test_shared_horse_set_validates(shared_data):
    image_set = ImageSet.open(shared_data / "images" / "weizmann_horse").validate()
    assert len(image_set) == 245 and image_set.skipped == []


def test_shared_davis_frames_open(shared_data):
    frames = ImageSet.open_frames(shared_data / "videos")
    assert len(frames) == 1041
    assert len(set(frames.groups.values())) == 15
