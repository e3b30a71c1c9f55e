"""Camera files (camkernels.io): JSON, COLMAP sparse models, OpenCV calibration files,
transforms.json, and the Pinhole constructors from a field of view and from OpenGL matrices."""

import json
import math
import struct

import numpy as np
import pytest

import camkernels as ck
from camkernels import colmap, io
from camkernels.cameras import CLASSES, Camera

W, H = 64, 48


def same_projection(a, b, X):
    pa, pb = a.project(X), b.project(X)
    return (np.array_equal(pa.uv, pb.uv, equal_nan=True) and np.array_equal(pa.depth, pb.depth, equal_nan=True)
            and np.array_equal(pa.valid, pb.valid))


def rotation(rng):
    q = rng.normal(size=4)
    return io._R_from_quaternion(q / np.linalg.norm(q))


# === JSON ========================================================================================
@pytest.mark.parametrize("name", list(CLASSES))
def test_json_round_trip_is_exact(name):
    rng = np.random.default_rng(abs(hash(name)) % 2**32)
    for _ in range(5):
        for cam in CLASSES[name].examples(rng, 40, 30):
            d = json.loads(json.dumps(cam.to_dict()))
            assert d["model"] == name
            back = Camera.from_dict(d)
            assert type(back) is type(cam) and back.to_dict() == d
            X = rng.normal(size=(300, cam.world_dim)) * (3.0 if cam.world_dim == 3 else 1.0)
            assert same_projection(cam, back, X)


def test_json_files(tmp_path):
    rng = np.random.default_rng(1)
    cams = {n: CLASSES[n].examples(rng, 40, 30)[0] for n in ("Pinhole", "FisheyeCamera", "LineCamera")}
    io.write_camera_json(tmp_path / "all.json", cams)
    back = io.read_camera_json(tmp_path / "all.json")
    assert list(back) == list(cams)
    assert all(back[k].to_dict() == cams[k].to_dict() for k in cams)
    io.write_camera_json(tmp_path / "one.json", cams["Pinhole"])
    assert io.read_camera_json(tmp_path / "one.json").to_dict() == cams["Pinhole"].to_dict()
    # a hand-written camera: optional constructor arguments may be left out
    one = Camera.from_dict({"model": "OpenCVCamera", "fx": 50, "fy": 50, "cx": 32, "cy": 24, "k1": 0.1})
    assert one.params["k1"] == 0.1 and one.depth == "z"
    assert ck.Pinhole.from_dict(cams["Pinhole"].to_dict()).K.tolist() == cams["Pinhole"].K.tolist()


@pytest.mark.parametrize("d, match", [
    ({"fx": 1}, "missing field 'model'"),
    ({"model": "Nope"}, "unknown camera model 'Nope'"),
    ({"model": "Pinhole", "R": np.eye(3).tolist()}, "missing field 'K'"),
    ({"model": "Pinhole", "K": "eye"}, "field 'K' of Pinhole must be a number"),
    ({"model": "Pinhole", "K": [[1, 0, 0], [0, 1, True], [0, 0, 1]]}, "field 'K'"),
    ({"model": "Pinhole", "K": np.eye(3).tolist(), "f": 3}, "unknown field 'f'"),
    ({"model": "OpenCVCamera", "fx": 1, "fy": 1, "cx": 0, "cy": 0, "depth": 3}, "field 'depth' .* must be a str"),
    ({"model": "FisheyeCamera", "fx": 1, "fy": 1, "cx": 0, "cy": 0, "tangential_after_radial": 1},
     "'tangential_after_radial' .* must be a bool"),
    ({"model": "Pinhole", "K": [[1, 0], [0, 1]]}, "Pinhole: K must have shape"),
    ({"model": "FOVCamera", "fx": 1, "fy": 1, "cx": 0, "cy": 0, "omega": 4.0}, "omega must lie in"),
])
def test_json_errors(d, match):
    with pytest.raises(ValueError, match=match):
        Camera.from_dict(d)


def test_json_file_errors(tmp_path):
    p = tmp_path / "c.json"
    p.write_text('{"a": {"model": "Pinhole", "K": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}, "b": {"model": "X"}}')
    with pytest.raises(ValueError, match=r"c\.json: key 'b': field 'model': unknown camera model 'X'"):
        io.read_camera_json(p)
    p.write_text('{"model": "Pinhole",\n "K": [1, 2,]}')
    with pytest.raises(ValueError, match=r"c\.json: line 2 column .*not JSON"):
        io.read_camera_json(p)
    with pytest.raises(ValueError, match="is not a Pinhole"):
        ck.Pinhole.from_dict(ck.Orthographic().to_dict())


# === COLMAP ======================================================================================
def colmap_params(name, rng):
    vals = {"f": 60.0, "fx": 60.0, "fy": 62.0, "cx": 31.0, "cy": 25.0, "omega": 0.8, "alpha": 0.6,
            "beta": 1.1, "w": float(W), "h": float(H)}
    return [vals.get(p, rng.uniform(-0.02, 0.02)) for p in colmap.MODELS[name].params]


@pytest.fixture(scope="module")
def pycolmap_model(tmp_path_factory):
    """A pycolmap Reconstruction with one camera of every COLMAP model, each image at a random
    pose looking at the unit cube, keypoints, and points (some with tracks), written as text
    and binary."""
    pycolmap = pytest.importorskip("pycolmap")
    rng = np.random.default_rng(7)
    rec = pycolmap.Reconstruction()
    X = rng.uniform(-1, 1, (150, 3))
    for cid, name in enumerate(colmap.MODELS, 1):
        rec.add_camera_with_trivial_rig(pycolmap.Camera(camera_id=cid, model=name, width=W, height=H,
                                                        params=colmap_params(name, rng)))
        t = np.array([*rng.uniform(-0.2, 0.2, 2), 4.0])
        img = pycolmap.Image(name=f"sub/img_{cid}.jpg", keypoints=rng.uniform(0, 40, (3, 2)), camera_id=cid,
                             image_id=100 + cid)
        rec.add_image_with_trivial_frame(img, pycolmap.Rigid3d(np.c_[rotation(rng), t]))
    rec.add_image_with_trivial_frame(pycolmap.Image(name="bare.png", keypoints=np.zeros((0, 2)), camera_id=5,
                                                    image_id=7), pycolmap.Rigid3d(np.c_[np.eye(3), [0, 0, 4.0]]))
    for k, x in enumerate(X):
        tr = pycolmap.Track()
        if k < 3:
            tr.add_element(101, k)
        rec.add_point3D(x, tr, rng.integers(0, 256, 3).astype(np.uint8))
    root = tmp_path_factory.mktemp("colmap")
    for d in ("txt", "bin"):
        (root / d).mkdir()
    rec.write_text(str(root / "txt"))
    rec.write_binary(str(root / "bin"))
    return rec, X, root


def check_against_pycolmap(ours, rec, X):
    assert set(ours.cameras) == {im.name for im in rec.images.values()}
    for iid, im in rec.images.items():
        cam = ours.cameras[im.name]
        ref = im.camera.img_from_cam(im.cam_from_world() * X)
        pr = cam.project(X)
        assert pr.valid.sum() > 100, im.camera.model.name
        np.testing.assert_allclose(pr.uv[pr.valid], ref[pr.valid], rtol=0, atol=1e-9, err_msg=im.camera.model.name)
        assert ours.image_ids[im.name] == iid and ours.camera_ids[im.name] == im.camera_id
        assert ours.sizes[im.name] == (im.camera.width, im.camera.height)
    order = np.argsort(ours.point_ids)
    ids = sorted(rec.points3D)
    assert ours.point_ids[order].tolist() == ids
    np.testing.assert_array_equal(ours.points[order], [rec.points3D[i].xyz for i in ids])
    np.testing.assert_array_equal(ours.colors[order], [rec.points3D[i].color for i in ids])
    assert ours.points.dtype == np.float64 and ours.colors.dtype == np.uint8 and ours.point_ids.dtype == np.int64


@pytest.mark.parametrize("fmt", ["txt", "bin"])
def test_read_colmap_matches_pycolmap(pycolmap_model, fmt):
    rec, X, root = pycolmap_model
    ours = io.read_colmap(root / fmt)
    check_against_pycolmap(ours, rec, X)
    assert set(ours.intrinsics) == set(rec.cameras)
    for cid, cam in ours.intrinsics.items():
        assert colmap.to_colmap(cam) == (rec.cameras[cid].model.name, list(rec.cameras[cid].params))
        assert np.array_equal(cam.R, np.eye(3)) and not np.any(cam.t)


@pytest.mark.parametrize("binary", [False, True])
def test_write_colmap_reads_in_pycolmap_and_round_trips(pycolmap_model, tmp_path, binary):
    pycolmap = pytest.importorskip("pycolmap")
    rec, X, root = pycolmap_model
    ours = io.read_colmap(root / "bin")
    io.write_colmap(tmp_path, ours, binary=binary)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        f"{n}.{'bin' if binary else 'txt'}" for n in ("cameras", "images", "points3D"))
    theirs = pycolmap.Reconstruction(str(tmp_path))
    for cid, cam in rec.cameras.items():
        assert theirs.cameras[cid].model == cam.model and list(theirs.cameras[cid].params) == list(cam.params)
    check_against_pycolmap(ours, theirs, X)
    for iid, im in theirs.images.items():
        np.testing.assert_allclose(im.cam_from_world().matrix(), rec.images[iid].cam_from_world().matrix(),
                                   rtol=0, atol=1e-15)
    again = io.read_colmap(tmp_path)
    for f in ("sizes", "image_ids", "camera_ids", "camera_sizes"):
        assert getattr(again, f) == getattr(ours, f)
    assert {k: c.to_dict() for k, c in again.cameras.items()} == {k: c.to_dict() for k, c in ours.cameras.items()}
    assert {k: c.to_dict() for k, c in again.intrinsics.items()} == {k: c.to_dict() for k, c in ours.intrinsics.items()}
    for f in ("points", "colors", "point_ids"):
        assert np.array_equal(getattr(again, f), getattr(ours, f))
    with pytest.raises(FileExistsError, match="overwrite=True"):
        io.write_colmap(tmp_path, ours, binary=not binary)
    io.write_colmap(tmp_path, ours, binary=not binary, overwrite=True)
    assert len(list(tmp_path.iterdir())) == 3


def test_colmap_from_cameras_and_preference_for_bin(tmp_path):
    rng = np.random.default_rng(3)
    pose = dict(R=rotation(rng), t=[0.1, 0.0, 4.0])
    cams = {"a.jpg": ck.OpenCVCamera(50, 50, 32, 24, k1=0.1, **pose), "b.jpg": ck.OpenCVCamera(50, 50, 32, 24, k1=0.1),
            "c.jpg": ck.Equirectangular(64, 32, **pose), "d.jpg": ck.Pinhole.from_intrinsics(fx=50, fy=51, cx=3, cy=4)}
    sizes = {"a.jpg": (W, H), "b.jpg": (W, H), "c.jpg": (64, 32), "d.jpg": (W, H)}
    rec = io.Reconstruction.from_cameras(cams, sizes, points=rng.normal(size=(5, 3)))
    assert rec.camera_ids == {"a.jpg": 1, "b.jpg": 1, "c.jpg": 2, "d.jpg": 3}
    io.write_colmap(tmp_path / "t", rec)
    io.write_colmap(tmp_path / "b", rec, binary=True)
    back = io.read_colmap(tmp_path / "t")
    X = rng.normal(size=(100, 3))
    for k, cam in cams.items():
        assert type(back.cameras[k]) is type(cam)
        np.testing.assert_allclose(back.cameras[k].project(X).uv, cam.project(X).uv, rtol=1e-12, atol=1e-9)
    # with both formats in the folder the binary files are read
    for n in ("cameras", "images", "points3D"):
        (tmp_path / "b" / f"{n}.txt").write_text((tmp_path / "t" / f"{n}.txt").read_text().replace("1 SIMPLE_RADIAL", "1 RADIAL"))
    assert type(io.read_colmap(tmp_path / "b").cameras["a.jpg"]) is ck.OpenCVCamera
    with pytest.raises(ValueError, match="skew"):
        io.Reconstruction.from_cameras({"x": ck.Pinhole.from_intrinsics(f=1, skew=0.5)}, (W, H))
    with pytest.raises(FileNotFoundError, match="no COLMAP model"):
        io.read_colmap(tmp_path)


def test_to_colmap_smallest_exact_model():
    for name in colmap.MODELS:
        p = colmap_params(name, np.random.default_rng(0))
        assert colmap.to_colmap(colmap.from_colmap(name, W, H, p)) == (name, p)
    assert colmap.to_colmap(ck.OpenCVCamera(50, 50, 3, 4, k1=0.2))[0] == "SIMPLE_RADIAL"
    assert colmap.to_colmap(ck.OpenCVCamera(50, 51, 3, 4, k1=0.2))[0] == "OPENCV"
    assert colmap.to_colmap(ck.OpenCVCamera(50, 51, 3, 4, k3=0.2))[0] == "FULL_OPENCV"
    assert colmap.to_colmap(ck.OpenCVCamera(50, 51, 3, 4, depth="range")) == ("PINHOLE", [50.0, 51.0, 3.0, 4.0])
    assert colmap.to_colmap(ck.FisheyeCamera(50, 50, 3, 4, k1=0.2, k2=0.1))[0] == "RADIAL_FISHEYE"
    for cam, match in [(ck.OpenCVCamera(50, 50, 3, 4, s1=0.01), "FULL_OPENCV has no s1"),
                       (ck.FOVCamera(50, 50, 3, 4, 0.5, skew=1.0), "skew"),
                       (ck.Pinhole.from_intrinsics(f=5, skew=1.0), "skew"),
                       (ck.Orthographic(), "no camera model for Orthographic")]:
        with pytest.raises(ValueError, match=match):
            colmap.to_colmap(cam)


def _break(path, old, new):
    path.write_text(path.read_text().replace(old, new, 1))


@pytest.mark.parametrize("file, old, new, match", [
    ("cameras.txt", "1 SIMPLE_RADIAL 64 48 50.0 32.0 24.0 0.1", "1 SIMPLE_RADIAL 64 48 50.0 32.0 24.0",
     r"cameras\.txt: line 4: SIMPLE_RADIAL has 4 parameters"),
    ("cameras.txt", "1 SIMPLE_RADIAL 64", "1 SIMPLE_RADIAL x64", r"cameras\.txt: line 4: WIDTH must be an integer"),
    ("cameras.txt", "1 SIMPLE_RADIAL", "1 WIDE_ANGLE", r"cameras\.txt: line 4: unknown COLMAP camera model"),
    ("cameras.txt", "1 SIMPLE_RADIAL 64 48 50.0", "1 SIMPLE_RADIAL 64 48 abc", r"line 4: parameter 1 must be a number"),
    ("images.txt", " 1 a.jpg", " 9 a.jpg", r"images\.txt: line 5: image 1 \(a\.jpg\) has camera id 9"),
    ("images.txt", " 1 a.jpg", " a.jpg", r"images\.txt: line 5: expected IMAGE_ID .* got 9 fields"),
    ("images.txt", "1 1.0 0.0", "1 zero 0.0", r"images\.txt: line 5: QW must be a number"),
    ("points3D.txt", " -1\n", " -1 7\n", r"points3D\.txt: line 4: expected POINT3D_ID"),
    ("points3D.txt", " -1\n", " nan\n", r"points3D\.txt: line 4: ERROR must be finite"),
])
def test_colmap_text_errors(tmp_path, file, old, new, match):
    rec = io.Reconstruction.from_cameras({"a.jpg": ck.OpenCVCamera(50, 50, 32, 24, k1=0.1, R=np.eye(3), t=[0, 0, 1])},
                                         (W, H), points=[[1, 2, 3]])
    io.write_colmap(tmp_path, rec)
    _break(tmp_path / file, old, new)
    assert (tmp_path / file).read_text().count(new)
    with pytest.raises(ValueError, match=match):
        io.read_colmap(tmp_path)


def test_colmap_binary_errors(tmp_path):
    rec = io.Reconstruction.from_cameras({"a.jpg": ck.OpenCVCamera(50, 50, 32, 24, k1=0.1)}, (W, H), points=[[1, 2, 3]])
    io.write_colmap(tmp_path, rec, binary=True)
    good = {n: (tmp_path / f"{n}.bin").read_bytes() for n in ("cameras", "images", "points3D")}
    cases = [("cameras", good["cameras"][:-3], r"cameras\.bin: truncated at byte 32 reading the parameters of camera record 0"),
             ("cameras", good["cameras"][:12] + struct.pack("<i", 99) + good["cameras"][16:],
              r"cameras\.bin: camera record 0 \(byte 8\): unknown camera model id 99"),
             ("cameras", good["cameras"] + b"\0", r"cameras\.bin: 1 unexpected bytes after the last record"),
             ("images", good["images"][:-20], r"images\.bin: truncated at byte"),
             ("images", good["images"][:68] + struct.pack("<I", 5) + good["images"][72:],
              r"images\.bin: image record 0 \(byte 8\): image 1 \(a\.jpg\) has camera id 5"),
             ("points3D", good["points3D"][:30], r"points3D\.bin: truncated at byte 8 reading point record 0")]
    for name, data, match in cases:
        (tmp_path / f"{name}.bin").write_bytes(data)
        with pytest.raises(ValueError, match=match):
            io.read_colmap(tmp_path)
        (tmp_path / f"{name}.bin").write_bytes(good[name])
    io.read_colmap(tmp_path)


# === OpenCV calibration files =====================================================================
K_CV = np.array([[500.0, 0.0, 319.5], [0.0, 510.0, 239.5], [0.0, 0.0, 1.0]])
D_CV = np.array([0.1, -0.02, 0.001, 0.002, 0.003])


def _fs_write(cv2, path, fields, flags=0):
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE | flags)
    for k, v in fields.items():
        fs.write(k, v)
    fs.startWriteStruct("extras", cv2.FileNode_SEQ)
    fs.write("", "a: b # c")
    fs.startWriteStruct("", cv2.FileNode_MAP)
    fs.write("m", np.eye(2, dtype=np.float32))
    fs.endWriteStruct()
    fs.startWriteStruct("", cv2.FileNode_MAP | cv2.FileNode_FLOW)
    fs.write("x", 1)
    fs.endWriteStruct()
    fs.endWriteStruct()
    fs.write("nan_value", float("nan"))
    fs.release()


@pytest.mark.parametrize("ext, yaml10", [("yml", False), ("yml", True), ("json", False), ("xml", False)])
@pytest.mark.parametrize("D", [D_CV, D_CV[None, :], np.r_[D_CV, 0.01, 0.02, 0.03], np.r_[D_CV, np.zeros(9)]])
def test_read_opencv_files_written_by_cv2(tmp_path, ext, yaml10, D):
    cv2 = pytest.importorskip("cv2")
    p = tmp_path / f"calib.{ext}"
    flags = cv2.FILE_STORAGE_FORMAT_YAML_1_0 if yaml10 else 0
    _fs_write(cv2, p, {"calibration_time": "Wed: 1", "image_width": 640, "image_height": 480, "camera_matrix": K_CV,
                       "distortion_coefficients": D, "avg_reprojection_error": 0.25}, flags)
    assert p.read_text().startswith("%YAML:1.0" if yaml10 else "%YAML 1.2") or ext != "yml"
    cam, size = io.read_opencv_calibration(p)
    assert size == (640, 480) and isinstance(cam, ck.OpenCVCamera)
    X = np.random.default_rng(0).uniform(-0.5, 0.5, (50, 3)) + [0, 0, 2.0]
    ref, _ = cv2.projectPoints(X, np.zeros(3), np.zeros(3), K_CV, D.ravel())
    np.testing.assert_allclose(cam.project(X).uv - 0.5, ref[:, 0], rtol=0, atol=1e-9)


def test_read_opencv_fisheye_and_ros(tmp_path):
    cv2 = pytest.importorskip("cv2")
    Dk = np.array([0.05, -0.01, 0.002, -0.001])
    p = tmp_path / "fish.yaml"
    _fs_write(cv2, p, {"image_width": 640, "image_height": 480, "fisheye_model": 1, "camera_matrix": K_CV,
                       "distortion_coefficients": Dk.reshape(4, 1)})
    cam, _ = io.read_opencv_calibration(p)
    assert isinstance(cam, ck.FisheyeCamera)
    X = (np.random.default_rng(1).uniform(-0.5, 0.5, (50, 3)) + [0, 0, 1.5]).reshape(-1, 1, 3)
    ref, _ = cv2.fisheye.projectPoints(X, np.zeros(3), np.zeros(3), K_CV, Dk)
    np.testing.assert_allclose(cam.project(X[:, 0]).uv - 0.5, ref[:, 0], rtol=0, atol=1e-9)
    ros = tmp_path / "ros.yaml"  # ROS camera_info: plain YAML, untagged matrices, distortion_model
    ros.write_text("image_width: 640\nimage_height: 480\ncamera_name: cam0  # left\ncamera_matrix:\n  rows: 3\n"
                   "  cols: 3\n  data: [500, 0, 319.5,\n         0, 510, 239.5, 0, 0, 1]\n"
                   "distortion_model: equidistant\ndistortion_coefficients:\n  rows: 1\n  cols: 4\n"
                   f"  data: {Dk.tolist()}\nrectification_matrix:\n  rows: 3\n  cols: 3\n  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]\n")
    assert io.read_opencv_calibration(ros)[0].to_dict() == cam.to_dict()


@pytest.mark.parametrize("cam", [
    ck.OpenCVCamera(500, 510, 320, 240, k1=0.1, k2=-0.02, p1=1e-3, p2=2e-3, k3=3e-3),
    ck.OpenCVCamera(500, 510, 320, 240, k1=0.1, k4=0.01, k6=0.02),
    ck.OpenCVCamera(500, 510, 320, 240, k1=0.1, s1=0.01, s4=0.02),
    ck.Pinhole.from_intrinsics(fx=500, fy=510, cx=320.25, cy=240),
    ck.FisheyeCamera(500, 510, 320, 240, k1=0.05, k2=-0.01, k3=2e-3, k4=-1e-3),
])
@pytest.mark.parametrize("ext", ["yml", "json"])
def test_write_opencv_calibration_reads_in_cv2(tmp_path, cam, ext):
    cv2 = pytest.importorskip("cv2")
    p = tmp_path / f"out.{ext}"
    io.write_opencv_calibration(p, cam, 640, 480)
    if ext == "yml":
        assert p.read_text().startswith("%YAML:1.0\n")
    fs = cv2.FileStorage(str(p), cv2.FILE_STORAGE_READ)
    K, D = fs.getNode("camera_matrix").mat(), fs.getNode("distortion_coefficients").mat().ravel()
    assert int(fs.getNode("image_width").real()) == 640 and int(fs.getNode("image_height").real()) == 480
    fish = int(fs.getNode("fisheye_model").real())
    fs.release()
    np.testing.assert_array_equal(K, [[cam.fx, 0, cam.cx - 0.5], [0, cam.fy, cam.cy - 0.5], [0, 0, 1]])
    back, size = io.read_opencv_calibration(p)
    assert size == (640, 480)
    X = np.random.default_rng(2).uniform(-0.5, 0.5, (50, 3)) + [0, 0, 2.0]
    assert np.array_equal(back.project(X).uv, cam.project(X).uv)
    if fish:
        ref, _ = cv2.fisheye.projectPoints(X.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), K, D)
    else:
        ref, _ = cv2.projectPoints(X, np.zeros(3), np.zeros(3), K, D)
    np.testing.assert_allclose(cam.project(X).uv - 0.5, ref[:, 0], rtol=0, atol=1e-9)


def test_opencv_errors(tmp_path):
    p = tmp_path / "c.yml"
    body = "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\n"
    mat = "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ {} ]\n"
    for text, match in [
        (body, r"c\.yml: missing key 'camera_matrix'"),
        (body + mat.format("1, 0, 0, 0, 1, 0, 0, 0"), r"c\.yml: line 5: matrix of shape \(3, 3\) needs 9 values"),
        (body + mat.format("1, 0, 0, 0, 1, 0, 0, 0, x"), r"c\.yml: line 5: matrix 'data' must be a list of numbers"),
        (body + mat.format("1, 0, 0, 0, 1, 0, 0, 0, 1").replace("[", "[ 1,"), "needs 9 values"),
        (body + mat.format("1, 0, 0, 0, 1, 0, 0, 0, 1")[:-4], r"line 9: unterminated flow collection"),
        (body.replace("480", "4.5") + mat.format("1, 0, 0, 0, 1, 0, 0, 0, 1"), "key 'image_height' must be a positive integer"),
        (body + mat.format("1, 0, 0, 0, 1, 0, 0, 0, 1") + "D: [1, 2, 3]\n", r"keys 'camera_matrix', 'D': dist"),
        (body + mat.format("1, 0, 0, 0, 1, 0, 0, 0, 1") + "K: [1]\n", "say the same thing"),
        (body + mat.format("1, 0, 0, 0, 1, 0, 0, 0, 1") + "distortion_model: tilted\n", "'tilted' is not one of"),
        (body + "  indented: 1\n", r"line 5: unexpected indentation"),
    ]:
        p.write_text(text)
        with pytest.raises(ValueError, match=match):
            io.read_opencv_calibration(p)
    with pytest.raises(ValueError, match="k1..k4 only"):
        io.write_opencv_calibration(p, ck.FisheyeCamera(1, 1, 0, 0, p1=0.1), 4, 4)
    with pytest.raises(ValueError, match="not a FOVCamera"):
        io.write_opencv_calibration(p, ck.FOVCamera(1, 1, 0, 0, 0.5), 4, 4)


# === transforms.json =============================================================================
def _posed(rng):
    R = rotation(rng)
    return dict(R=R, t=-R @ rng.normal(size=3))


def test_transforms_round_trip(tmp_path):
    rng = np.random.default_rng(5)
    X = rng.normal(size=(200, 3)) * 3
    groups = [
        {"images/a.png": ck.Pinhole.from_intrinsics(fx=50, fy=51, cx=32, cy=24, **_posed(rng)),
         "images/b.png": ck.Pinhole.from_intrinsics(fx=50, fy=51, cx=31.5, cy=24, **_posed(rng))},
        {"a.png": ck.OpenCVCamera(50, 51, 32, 24, k1=0.1, k2=-0.01, k3=1e-3, p1=1e-3, p2=-1e-3, **_posed(rng)),
         "b.png": ck.Pinhole.from_intrinsics(fx=50, fy=51, cx=32, cy=24, **_posed(rng))},
        {"a.png": ck.FisheyeCamera(50, 51, 32, 24, k1=0.05, k2=-0.01, k3=1e-3, k4=-1e-4, **_posed(rng)),
         "b.png": ck.FisheyeCamera(50, 51, 32, 24, k1=0.05, k2=-0.01, k3=1e-3, k4=-1e-4, **_posed(rng))},
        {"a.png": ck.Equirectangular(64, 32, **_posed(rng))},
    ]
    for cams in groups:
        sizes = {k: (64, 32) if isinstance(c, ck.Equirectangular) else (W, H) for k, c in cams.items()}
        io.write_transforms(tmp_path / "transforms.json", cams, sizes)
        back, bsizes = io.read_transforms(tmp_path / "transforms.json")
        assert bsizes == sizes and list(back) == list(cams)
        for k, c in cams.items():
            b = back[k]
            assert type(b) is type(c)
            np.testing.assert_allclose(b.project(X).uv, c.project(X).uv, rtol=1e-12, atol=1e-9)
            np.testing.assert_allclose(b.R, c.R, rtol=0, atol=1e-15)
    data = json.loads((tmp_path / "transforms.json").read_text())
    assert data["camera_model"] == "EQUIRECTANGULAR" and data["fl_x"] == 32 and data["fl_y"] == 32


def test_transforms_axes_and_nerfstudio_rules(tmp_path):
    p = tmp_path / "transforms.json"
    eye = np.eye(4).tolist()
    moved = [[1, 0, 0, 1.0], [0, 1, 0, 2.0], [0, 0, 1, 3.0], [0, 0, 0, 1]]
    p.write_text(json.dumps({"camera_model": "OPENCV", "fl_x": 50, "fl_y": 50, "cx": 32, "cy": 24, "w": W,
                             "frames": [{"file_path": "a", "transform_matrix": eye, "h": 48, "fl_x": 999},
                                        {"file_path": "b", "transform_matrix": moved, "h": 40}]}))
    cams, sizes = io.read_transforms(p)
    assert sizes == {"a": (W, 48), "b": (W, 40)}
    a, b = cams["a"], cams["b"]
    assert isinstance(a, ck.Pinhole) and a.fx == 50  # the top-level fl_x wins over the frame's
    # the camera looks down world -z with world +y up in the image
    uv = a.project(np.array([[0, 0, -5.0], [0, 1, -5.0], [1, 0, -5.0], [0, 0, 5.0]]))
    np.testing.assert_allclose(uv.uv[:3], [[32, 24], [32, 14], [42, 24]])
    assert uv.valid.tolist() == [True, True, True, False]
    np.testing.assert_allclose(b.center, [1, 2, 3])
    np.testing.assert_allclose(b.project(np.array([[1, 2, -2.0]])).uv, [[32, 24]])
    doc = {"camera_model": "OPENCV", "w": W, "h": H, "k1": 0.1,
           "frames": [{"file_path": "a", "transform_matrix": eye, "fl_x": 50, "fl_y": 50, "cx": 32, "cy": 24}]}
    for change, match in [
        ({"k4": 0.01}, "k4 = 0.01: nerfstudio's OPENCV k4 multiplies r\\^8"),
        ({"camera_model": "FISHEYE624"}, "key 'camera_model': 'FISHEYE624' is not one of"),
        ({"frames": [{"file_path": "a", "transform_matrix": eye, "fl_x": 50, "cx": 32, "cy": 24}]},
         r"frames\[0\] \(a\): missing key 'fl_y' \(not at the top level either\)"),
        ({"frames": [{"file_path": "a", "transform_matrix": eye, "fl_x": "50", "fl_y": 50, "cx": 32, "cy": 24}]},
         r"frames\[0\] \(a\): key 'fl_x' must be a finite number"),
        ({"frames": [{"file_path": "a", "transform_matrix": (2 * np.eye(4)).tolist(), "fl_x": 50, "fl_y": 50,
                      "cx": 32, "cy": 24}]}, "last row must be"),
        ({"frames": [{"file_path": "a", "transform_matrix": np.diag([2.0, 1, 1, 1]).tolist(), "fl_x": 50, "fl_y": 50,
                      "cx": 32, "cy": 24}]}, "not a rotation"),
        ({"camera_model": "EQUIRECTANGULAR"}, "EQUIRECTANGULAR needs fl_x = 32"),
    ]:
        p.write_text(json.dumps({**doc, **change}))
        with pytest.raises(ValueError, match=match):
            io.read_transforms(p)
    p.write_text(json.dumps({**doc, "distortion_params": [0.1, 0, 0, 0, 0.01, 0]}))
    cam = io.read_transforms(p)[0]["a"]
    assert cam.params["k1"] == 0.1 and cam.params["p1"] == 0.01
    with pytest.raises(ValueError, match="one camera_model"):
        io.write_transforms(p, {"a": ck.FisheyeCamera(1, 1, 0, 0), "b": ck.OpenCVCamera(1, 1, 0, 0, k1=0.1)}, (W, H))
    with pytest.raises(ValueError, match="cannot hold"):
        io.write_transforms(p, {"a": ck.OpenCVCamera(1, 1, 0, 0, k4=0.1)}, (W, H))


# === Pinhole constructors ========================================================================
def test_pinhole_from_fov():
    cam = ck.Pinhole.from_fov(640, 480, fov_x=90.0)
    assert cam.fx == pytest.approx(320) and cam.fy == cam.fx and (cam.cx, cam.cy) == (320, 240)
    edge = np.radians(45.0)
    uv = cam.project(np.array([[0, 0, 3.0], [np.sin(edge), 0, np.cos(edge)], [-1, 0, 1.0]])).uv
    np.testing.assert_allclose(uv, [[320, 240], [640, 240], [0, 240]], atol=1e-9)
    cam = ck.Pinhole.from_fov(640, 480, fov_y=math.pi / 3, degrees=False, C=[0, 0, -2.0])
    half = math.pi / 6
    np.testing.assert_allclose(cam.project(np.array([[0, math.tan(half) * 2, 0.0]])).uv, [[320, 480]], atol=1e-9)
    both = ck.Pinhole.from_fov(100, 50, 90, 60)
    assert both.fx == pytest.approx(50) and both.fy == pytest.approx(25 / math.tan(math.radians(30)))
    for kw in ({}, {"fov_x": 180}, {"fov_x": -5}):
        with pytest.raises(ValueError):
            ck.Pinhole.from_fov(10, 10, **kw)


def _gl_perspective(fovy_deg, aspect, near, far):
    f = 1 / math.tan(math.radians(fovy_deg) / 2)
    return np.array([[f / aspect, 0, 0, 0], [0, f, 0, 0],
                     [0, 0, (far + near) / (near - far), 2 * far * near / (near - far)], [0, 0, -1, 0]])


def _gl_frustum(l, r, b, t, n, f):
    return np.array([[2 * n / (r - l), 0, (r + l) / (r - l), 0], [0, 2 * n / (t - b), (t + b) / (t - b), 0],
                     [0, 0, -(f + n) / (f - n), -2 * f * n / (f - n)], [0, 0, -1, 0]])


def test_pinhole_from_opengl():
    P = _gl_perspective(60.0, 640 / 480, 0.1, 100.0)
    eye = np.array([1.0, 2.0, 5.0])  # looking at the origin from +z, y up
    fwd = -eye / np.linalg.norm(eye)
    right = np.cross(fwd, [0, 1, 0])
    right /= np.linalg.norm(right)
    up = np.cross(right, fwd)
    V = np.eye(4)
    V[:3, :3] = np.vstack([right, up, -fwd])
    V[:3, 3] = -V[:3, :3] @ eye
    cam = ck.Pinhole.from_opengl(P, V, 640, 480)
    np.testing.assert_allclose(cam.center, eye, atol=1e-12)
    np.testing.assert_allclose(cam.project(np.zeros((1, 3))).uv, [[320, 240]], atol=1e-9)
    half = math.radians(30.0)
    top = eye + 3.0 * (fwd + math.tan(half) * up)  # on the upper edge of the frustum: row 0
    left = eye + 3.0 * (fwd - math.tan(half) * 640 / 480 * right)
    np.testing.assert_allclose(cam.project(np.array([top, left])).uv, [[320, 0], [0, 240]], atol=1e-9)
    # the same through the clip-space pipeline, an off-centre frustum and float32 matrices
    Pf = _gl_frustum(-0.3, 0.5, -0.2, 0.25, 0.5, 50.0)
    cam = ck.Pinhole.from_opengl(Pf.astype(np.float32), V.astype(np.float32), 200, 100)
    X = np.random.default_rng(0).normal(size=(20, 3))
    clip = (Pf.astype(np.float32).astype(np.float64) @ V.astype(np.float32).astype(np.float64) @ np.c_[X, np.ones(20)].T).T
    ndc = clip[:, :2] / clip[:, 3:]
    want = np.column_stack([(ndc[:, 0] + 1) / 2 * 200, (1 - ndc[:, 1]) / 2 * 100])
    np.testing.assert_allclose(cam.project(X).uv, want, rtol=1e-6, atol=1e-4)
    ortho = np.diag([1.0, 1.0, -1.0, 1.0])
    with pytest.raises(ValueError, match="perspective"):
        ck.Pinhole.from_opengl(ortho, V, 10, 10)
