"""fruitcount.calibrate: labelled photos of a scene the defaults do not know (orange artificial
fruit on leaves, no white cards, wide photos with black bars), calibrated on three, counting the
others; and its errors."""

import json
import struct
import zlib

import numpy as np
import pytest

import fruitcount

W, H = 1920, 1080  # a wide sensor's frame with black bars left and right
BAR = 240


def write_png(path, rgb):
    """An 8-bit RGB PNG, with the standard library only."""
    h, w, _ = rgb.shape
    raw = b"".join(b"\x00" + rgb[y].tobytes() for y in range(h))

    def chunk(kind, data):
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body))

    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
    png += chunk(b"IDAT", zlib.compress(raw, 1)) + chunk(b"IEND", b"")
    path.write_bytes(png)


def lab_photo(seed):
    """Leaves (mottled green) and earth, black bars, and 2-5 orange fruit of radius 28-40 px,
    some touching a leaf's edge; the fruit's boxes."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:H, 0:W]
    img = np.zeros((H, W, 3), np.uint8)
    mottle = rng.integers(-12, 12, size=(H // 8 + 1, W // 8 + 1))[yy // 8, xx // 8]
    leaves = np.stack([50 + mottle, 120 + mottle, 40 + mottle // 2], -1)
    earth = np.stack([95 + mottle // 2, 70 + mottle // 2, 50 + mottle // 3], -1)
    img[:] = np.where((((xx // 150) + (yy // 120)) % 3 == 0)[..., None], earth, leaves)
    boxes = []
    for _ in range(rng.integers(2, 6)):
        for _try in range(50):
            r = int(rng.integers(28, 41))
            cx, cy = int(rng.integers(BAR + r + 2, W - BAR - r - 2)), int(rng.integers(r + 2, H - r - 2))
            if all((cx - bx) ** 2 + (cy - by) ** 2 > (r + br + 10) ** 2 for bx, by, br in boxes):
                break
        shade = 1.0 - 0.35 * np.clip(((yy - cy) + (xx - cx)) / (2.0 * r), 0, 1)
        disc = (xx - cx) ** 2 + (yy - cy) ** 2 <= r * r
        fruit = np.stack([235 * shade, 105 * shade, 25 * shade], -1)
        img[disc] = fruit[disc].astype(np.uint8)
        boxes.append((cx, cy, r))
    img[:, :BAR] = 0
    img[:, W - BAR :] = 0
    return np.clip(img, 0, 255).astype(np.uint8), boxes


@pytest.fixture(scope="module")
def lab(tmp_path_factory):
    d = tmp_path_factory.mktemp("lab")
    photos = []
    for i in range(6):
        rgb, boxes = lab_photo(i)
        write_png(d / f"lab{i}.png", rgb)
        photos.append((rgb, boxes))
    coco = {
        "images": [{"id": i + 1, "file_name": f"lab{i}.png", "width": W, "height": H} for i in range(3)],
        "categories": [{"id": 1, "name": "ripe"}],
        "annotations": [
            {"id": 10 * i + k, "image_id": i + 1, "category_id": 1, "bbox": [cx - r, cy - r, 2 * r + 1, 2 * r + 1]}
            for i in range(3)
            for k, (cx, cy, r) in enumerate(photos[i][1])
        ],
    }
    (d / "labels.json").write_text(json.dumps(coco))
    return d, photos


def test_calibrated_on_three_lab_photos_it_counts_the_others(lab):
    d, photos = lab
    # The defaults count no tomato here: orange (hue 11) is outside their red.
    assert all(fruitcount.count_fruits(rgb).counts["tomato"] == 0 for rgb, _ in photos[3:])
    out = d / "lab.toml"
    report = fruitcount.calibrate(d, d / "labels.json", map={"ripe": "tomato"}, out=out)
    assert report["mean_error"] == 0.0
    assert report["mean_error_before"] > 1.0
    assert [p["file"] for p in report["photos"]] == ["lab0.png", "lab1.png", "lab2.png"]
    assert report["learned"][0]["species"] == "tomato"
    # No white card, no bed: the open scene, its sizes relative to the photos' width.
    assert (report["scene"], report["reference_width_px"]) == ("open", W)
    assert out.read_text().startswith("# Detector parameters written by `fruitcount calibrate`")
    # The other photos of the scene, with the dict and with the file.
    for params in (report["params"], out):
        errors = [
            abs(fruitcount.count_fruits(rgb, params=params).counts["tomato"] - len(boxes))
            for rgb, boxes in photos[3:]
        ]
        assert np.mean(errors) <= 1.0 and errors == [0, 0, 0], errors
    # The same photos at half the size count the same.
    for rgb, boxes in photos[3:]:
        half = rgb.reshape(H // 2, 2, W // 2, 2, 3).mean(axis=(1, 3)).round().astype(np.uint8)
        result = fruitcount.count_fruits(half, params=report["params"])
        assert result.counts["tomato"] == len(boxes)
        assert result.plane_source == "open_scene"


def test_a_colour_only_frame_without_plants_is_zero_for_a_reason():
    earth = np.zeros((480, 640, 3), np.uint8)
    earth[:] = (95, 70, 50)
    result = fruitcount.count_fruits(earth)
    assert result.total == 0
    assert result.empty_reason == "no_plant_in_view"
    assert fruitcount.count_fruits(earth, np.full((480, 640), 2.0, np.float32)).empty_reason == "no_plant_in_view"
    # A card 9 m away: a plant, but beyond any bed being looked at.
    card = earth.copy()
    card[100:300, 200:400] = 250
    far = fruitcount.count_fruits(card, np.full((480, 640), 9.0, np.float32))
    assert (far.total, far.empty_reason) == (0, "no_plane_in_depth")


def test_bad_labels_raise_and_write_nothing(lab, tmp_path):
    d, _ = lab
    out = tmp_path / "never.toml"
    with pytest.raises(FileNotFoundError, match="none.json"):
        fruitcount.calibrate(d, d / "none.json", out=out)
    with pytest.raises(ValueError, match="category `ripe` \\(id 1\\) maps to no species"):
        fruitcount.calibrate(d, d / "labels.json", out=out)
    with pytest.raises(ValueError, match="`banana` is no species"):
        fruitcount.calibrate(d, d / "labels.json", map={"ripe": "banana"}, out=out)
    bad = json.loads((d / "labels.json").read_text())
    bad["images"][0]["file_name"] = "gone.png"
    (tmp_path / "bad.json").write_text(json.dumps(bad))
    with pytest.raises(ValueError, match="image 1 \\(`gone.png`\\) is not in"):
        fruitcount.calibrate(d, tmp_path / "bad.json", map={"ripe": "tomato"}, out=out)
    assert not out.exists()
