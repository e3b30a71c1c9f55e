"""camkernels.writers: npz and depth PNG round trips, previews, contact sheets, bad input."""

import os
import warnings

import numpy as np
import pytest
from PIL import Image

import camkernels as ck
from camkernels import writers

W, H = 48, 32


@pytest.fixture(scope="module")
def mesh_buffers():
    V, F = ck.scenes.default_mesh()
    cam = ck.scenes.default_cameras(W, H)["Pinhole"]
    return ck.render_mesh(V, F, cam, W, H, device="cpu")


@pytest.fixture(scope="module")
def point_buffers():
    cam = ck.scenes.default_cameras(W, H)["Pinhole"]
    return ck.render_points(ck.scenes.default_points(3000), cam, W, H, device="cpu")


def listing(folder):
    return sorted(os.listdir(folder))


# === npz ==========================================================================================
def test_npz_mesh_round_trip_with_extras(tmp_path, mesh_buffers):
    b = mesh_buffers
    instance = np.where(b.face >= 0, b.face % 5, -1).astype(np.int32)
    normals = np.random.default_rng(0).normal(size=(H, W, 3)).astype(np.float32)
    path = tmp_path / "mesh.npz"
    writers.write_npz(path, b, instance=instance, normals=normals)
    with np.load(path) as z:
        assert sorted(z.files) == ["bary", "depth", "face", "instance", "normals"]
        for name, want in [("depth", b.depth), ("face", b.face), ("bary", b.bary),
                           ("instance", instance), ("normals", normals)]:
            assert z[name].dtype == want.dtype
            assert z[name].tobytes() == np.ascontiguousarray(want).tobytes()
    assert listing(tmp_path) == ["mesh.npz"]


def test_npz_points_batch_and_keyword_names(tmp_path, point_buffers):
    b = ck.PointBuffers(np.stack([point_buffers.depth] * 2), np.stack([point_buffers.index] * 2))
    path = tmp_path / "points"  # no suffix is added
    writers.write_npz(path, b, file=np.arange(3), allow_pickle=np.ones(2, bool))
    with np.load(path) as z:
        assert z["depth"].dtype == np.float32 and z["index"].dtype == np.int64
        np.testing.assert_array_equal(z["depth"], b.depth)
        np.testing.assert_array_equal(z["index"], b.index)
        np.testing.assert_array_equal(z["file"], np.arange(3))
        assert z["allow_pickle"].dtype == bool


def test_npz_bad_input(tmp_path, mesh_buffers, point_buffers):
    b = mesh_buffers
    path = tmp_path / "x.npz"
    with pytest.raises(ValueError, match="buffers"):
        writers.write_npz(path, {"depth": b.depth})
    with pytest.raises(ValueError, match=r"buffers\.depth"):
        writers.write_npz(path, ck.MeshBuffers(b.depth.astype(np.float64), b.face, b.bary))
    with pytest.raises(ValueError, match=r"buffers\.index"):
        writers.write_npz(path, ck.PointBuffers(point_buffers.depth,
                                                point_buffers.index.astype(np.float32)))
    with pytest.raises(ValueError, match=r"buffers\.face"):
        writers.write_npz(path, ck.MeshBuffers(b.depth, b.face[:-1], b.bary))
    with pytest.raises(ValueError, match=r"buffers\.bary"):
        writers.write_npz(path, ck.MeshBuffers(b.depth, b.face, b.bary[..., :1]))
    with pytest.raises(ValueError, match="depth"):
        writers.write_npz(path, b, depth=b.depth)
    with pytest.raises(ValueError, match="meta"):
        writers.write_npz(path, b, meta=np.array([{}], dtype=object))
    assert listing(tmp_path) == []


# === depth PNG ====================================================================================
@pytest.mark.parametrize("scale", [1.0, 0.1, 0.25])
def test_depth_png_round_trip(tmp_path, mesh_buffers, scale):
    depth_mm = mesh_buffers.depth * np.float32(1000)  # world units as metres
    path = tmp_path / "depth.png"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert writers.write_depth_png(path, depth_mm, depth_scale=scale) == 0
    with Image.open(path) as im:
        assert im.format == "PNG" and im.mode.startswith("I;16")
        raw = np.asarray(im)
    empty = np.isinf(mesh_buffers.depth)
    assert empty.any() and (~empty).any()
    np.testing.assert_array_equal(raw == 0, empty)
    back = writers.read_depth_png(path, scale)
    assert back.dtype == np.float32 and back.shape == (H, W)
    want = (np.rint(depth_mm.astype(np.float64) / scale) * scale).astype(np.float32)
    want[empty] = np.inf
    np.testing.assert_array_equal(back, want)


def test_depth_png_overflow_warns_once_with_count(tmp_path):
    d = np.full((4, 5), 100.0, dtype=np.float32)
    d[0, 0] = np.inf       # empty: not counted
    d[0, 1] = 70000.0      # too far
    d[0, 2] = 65535.4      # rounds to 65535: fits
    d[1, 0] = -3.0         # negative
    d[1, 1] = np.nan
    d[1, 2] = -np.inf
    d[2, 0] = 0.2          # rounds to 0, the empty value
    path = tmp_path / "d.png"
    with pytest.warns(RuntimeWarning, match=r"\b5 pixel") as record:
        assert writers.write_depth_png(path, d) == 5
    assert len(record) == 1
    raw = np.asarray(Image.open(path))
    assert raw[0, 2] == 65535 and raw[3, 4] == 100
    assert (raw[[0, 0, 1, 1, 1, 2], [0, 1, 0, 1, 2, 0]] == 0).all()
    back = writers.read_depth_png(path, 1.0)
    assert np.isinf(back[0, 1]) and back[0, 2] == 65535 and back[3, 4] == 100
    assert listing(tmp_path) == ["d.png"]


def test_depth_png_bad_input(tmp_path):
    d = np.ones((3, 3), np.float32)
    with pytest.raises(ValueError, match="depth"):
        writers.write_depth_png(tmp_path / "a.png", np.ones((2, 3, 3), np.float32))
    with pytest.raises(ValueError, match="depth"):
        writers.write_depth_png(tmp_path / "a.png", np.ones((3, 3), np.int64))
    for bad in (0, -1.0, np.inf, np.nan, "x"):
        with pytest.raises(ValueError, match="depth_scale"):
            writers.write_depth_png(tmp_path / "a.png", d, depth_scale=bad)
    assert listing(tmp_path) == []
    writers.preview_depth(d, tmp_path / "rgb.png")
    with pytest.raises(ValueError, match="16-bit"):
        writers.read_depth_png(tmp_path / "rgb.png", 1.0)


# === previews =====================================================================================
def test_preview_depth(tmp_path, mesh_buffers):
    d = mesh_buffers.depth
    path = tmp_path / "p.png"
    rgb = writers.preview_depth(d, path)
    assert rgb.shape == (H, W, 3) and rgb.dtype == np.uint8
    np.testing.assert_array_equal(np.asarray(Image.open(path).convert("RGB")), rgb)
    empty = np.isinf(d)
    assert (rgb[empty] == 0).all() and (rgb[~empty].max(axis=-1) > 0).all()
    near, far = np.unravel_index(np.argmin(np.where(empty, np.inf, d)), d.shape), \
        np.unravel_index(np.argmax(np.where(empty, -np.inf, d)), d.shape)
    np.testing.assert_array_equal(rgb[near], writers.DEPTH_COLORMAP[-1])
    np.testing.assert_array_equal(rgb[far], writers.DEPTH_COLORMAP[0])
    brightness = rgb.astype(int).sum(axis=-1)
    assert brightness[near] > brightness[far]
    # explicit range: clamps outside, all-empty and constant images
    ramp = np.array([[1.0, 2.0, 3.0, np.inf, np.nan]])
    out = writers.preview_depth(ramp, vmin=2.0, vmax=3.0)
    np.testing.assert_array_equal(out[0, 0], out[0, 1])
    np.testing.assert_array_equal(out[0, 2], writers.DEPTH_COLORMAP[0])
    assert (out[0, 3:] == 0).all()
    assert (writers.preview_depth(np.full((2, 2), np.inf)) == 0).all()
    const = writers.preview_depth(np.full((2, 2), 5.0, np.float32))
    assert (const == writers.DEPTH_COLORMAP[-1]).all()


def test_preview_normals(tmp_path):
    n = np.array([[[0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [np.nan, 0, 0], [0.0, 0.0, 0.0]]])
    rgb = writers.preview_normals(n, tmp_path / "n.png")
    np.testing.assert_array_equal(rgb[0, 0], [128, 128, 0])
    np.testing.assert_array_equal(rgb[0, 1], [255, 128, 128])
    assert (rgb[0, 2:] == 0).all()
    np.testing.assert_array_equal(np.asarray(Image.open(tmp_path / "n.png")), rgb)


def test_preview_ids(tmp_path, mesh_buffers, point_buffers):
    face = mesh_buffers.face
    rgb = writers.preview_ids(face, tmp_path / "ids.png")
    empty = face == -1
    assert empty.any()
    assert (rgb[empty] == 0).all() and (rgb[~empty].max(axis=-1) >= 32).all()
    np.testing.assert_array_equal(writers.preview_ids(face.copy()), rgb)  # deterministic
    np.testing.assert_array_equal(np.asarray(Image.open(tmp_path / "ids.png")), rgb)
    # same id, same colour, whatever the dtype or the image
    ids = np.array([[0, 1, 2, 3, 7, -1, 2**40]], np.int64)
    col = writers.preview_ids(ids)
    np.testing.assert_array_equal(writers.preview_ids(ids[:, :5].astype(np.int32)), col[:, :5])
    np.testing.assert_array_equal(writers.preview_ids(ids[:, ::-1])[:, ::-1], col)
    # neighbouring ids get distinct, non-black colours; -1 does not wrap to the last id's colour
    many = writers.preview_ids(np.arange(1000).reshape(1, -1))[0]
    assert len({tuple(c) for c in many}) == 1000
    assert (col[0, 5] == 0).all() and not (col[0, 6] == 0).all()
    assert (writers.preview_ids(point_buffers.index)[point_buffers.index == -1] == 0).all()


def test_preview_bad_input(tmp_path):
    with pytest.raises(ValueError, match="depth"):
        writers.preview_depth(np.ones((2, 2, 1)))
    with pytest.raises(ValueError, match="vmin"):
        writers.preview_depth(np.ones((2, 2)), vmin=np.nan)
    with pytest.raises(ValueError, match="vmin"):
        writers.preview_depth(np.ones((2, 2)), vmin=3, vmax=1)
    with pytest.raises(ValueError, match="normals"):
        writers.preview_normals(np.ones((2, 2, 2)))
    with pytest.raises(ValueError, match="ids"):
        writers.preview_ids(np.ones((2, 2), np.float32))
    with pytest.raises(ValueError, match="ids"):
        writers.preview_ids(np.array([[0, -2]]))
    with pytest.raises(ValueError, match="ids"):
        writers.preview_ids(np.zeros((0, 3), np.int64))


# === contact sheet ================================================================================
def test_contact_sheet_size_and_labels(tmp_path):
    a = np.full((20, 30, 3), 200, np.uint8)
    b = np.full((10, 40, 3), 100, np.uint8)
    images = {"a": a, "b": b, "c": a, "a long label that cannot fit": b, "e": a}
    path = tmp_path / "sheet.png"
    sheet = writers.contact_sheet(images, path, columns=2)
    L = writers.LABEL_HEIGHT
    assert sheet.shape == (3 * (20 + L), 2 * 40, 3) and sheet.dtype == np.uint8
    np.testing.assert_array_equal(np.asarray(Image.open(path)), sheet)
    np.testing.assert_array_equal(sheet[:20, :30], a)         # tile (0, 0)
    np.testing.assert_array_equal(sheet[:10, 40:80], b)       # tile (0, 1)
    assert (sheet[10:20, 40:80] == 0).all()                   # padding under the smaller tile
    strip = sheet[20:20 + L, :40]
    assert (strip == 255).any()                                # the label is drawn
    assert (sheet[2 * (20 + L):, 40:] == 0).all()             # the empty last cell
    default = writers.contact_sheet(images)                    # ceil(sqrt(5)) = 3 columns
    assert default.shape == (2 * (20 + L), 3 * 40, 3)
    assert writers.contact_sheet({"x": a}).shape == (20 + L, 30, 3)
    assert listing(tmp_path) == ["sheet.png"]


def test_contact_sheet_bad_input(tmp_path):
    a = np.zeros((4, 4, 3), np.uint8)
    with pytest.raises(ValueError, match="images"):
        writers.contact_sheet({}, tmp_path / "s.png")
    with pytest.raises(ValueError, match=r"images\['b'\]"):
        writers.contact_sheet({"a": a, "b": a.astype(np.float32)}, tmp_path / "s.png")
    with pytest.raises(ValueError, match=r"images\['b'\]"):
        writers.contact_sheet({"a": a, "b": a[..., 0]}, tmp_path / "s.png")
    with pytest.raises(ValueError, match="columns"):
        writers.contact_sheet({"a": a}, tmp_path / "s.png", columns=0)
    assert listing(tmp_path) == []


# === files ========================================================================================
def test_missing_folder(tmp_path, mesh_buffers):
    missing = tmp_path / "nope"
    calls = [
        lambda p: writers.write_npz(p, mesh_buffers),
        lambda p: writers.write_depth_png(p, np.ones((2, 2), np.float32)),
        lambda p: writers.preview_depth(np.ones((2, 2)), p),
        lambda p: writers.preview_normals(np.ones((2, 2, 3)), p),
        lambda p: writers.preview_ids(np.zeros((2, 2), np.int64), p),
        lambda p: writers.contact_sheet({"a": np.zeros((2, 2, 3), np.uint8)}, p),
    ]
    for call in calls:
        with pytest.raises(FileNotFoundError, match="nope"):
            call(missing / "out.bin")
    assert listing(tmp_path) == []


def test_failed_write_leaves_no_temp_file(tmp_path, monkeypatch, mesh_buffers):
    target = tmp_path / "keep.png"
    target.write_bytes(b"old")

    def broken_save(self, fp, *args, **kwargs):
        fp.write(b"partial")
        raise OSError("disk full")

    monkeypatch.setattr(Image.Image, "save", broken_save)
    for call in (lambda: writers.write_depth_png(target, np.ones((2, 2), np.float32)),
                 lambda: writers.preview_ids(np.zeros((2, 2), np.int64), target),
                 lambda: writers.contact_sheet({"a": np.zeros((2, 2, 3), np.uint8)}, target)):
        with pytest.raises(OSError, match="disk full"):
            call()
        assert listing(tmp_path) == ["keep.png"] and target.read_bytes() == b"old"

    def broken_write_array(fp, *args, **kwargs):
        fp.write(b"partial")
        raise OSError("disk full")

    monkeypatch.setattr(np.lib.format, "write_array", broken_write_array)
    with pytest.raises(OSError, match="disk full"):
        writers.write_npz(tmp_path / "b.npz", mesh_buffers)
    assert listing(tmp_path) == ["keep.png"]


def test_float_depth_tiff_round_trips_bit_for_bit(tmp_path):
    rng = np.random.default_rng(4)
    depth = rng.uniform(0.1, 1e4, (9, 11)).astype(np.float32)
    depth[2, 3] = np.inf
    depth[0, 0] = np.float32(np.nextafter(np.float32(1), np.float32(2)))
    writers.write_depth_tiff(tmp_path / "d.tiff", depth)
    back = writers.read_depth_tiff(tmp_path / "d.tiff")
    assert back.dtype == np.float32 and back.tobytes() == depth.tobytes()
    with pytest.raises(ValueError, match="depth"):
        writers.write_depth_tiff(tmp_path / "e.tiff", np.zeros((2, 2, 2), np.float32))
    writers.write_mask_png(tmp_path / "m.png", depth > 100)
    with pytest.raises(ValueError, match="not a float32 depth TIFF"):
        writers.read_depth_tiff(tmp_path / "m.png")
    with pytest.raises(FileNotFoundError):
        writers.write_depth_tiff(tmp_path / "missing" / "d.tiff", depth)
