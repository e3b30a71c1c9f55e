"""The ``camkernels views`` subcommand end to end in a temporary folder: the files it writes
agree with rendering its cameras (read back from its COLMAP model) through the scene; bad files
and arguments give exit status 2 and one line naming the problem."""

import numpy as np
import pytest
import trimesh

import camkernels as ck
from camkernels.__main__ import main

from _impls import DEVICES

pytestmark = pytest.mark.skipif("cpu" not in DEVICES, reason="the cpu device is not under test")


@pytest.fixture
def meshes(tmp_path):
    box = trimesh.creation.box(extents=(1.0, 1.0, 1.0))
    ball = trimesh.creation.icosphere(subdivisions=2, radius=0.4)
    ball.apply_translation([0.9, 0.0, 0.0])
    box.export(tmp_path / "box.obj")
    ball.export(tmp_path / "ball.ply")
    return [str(tmp_path / "box.obj"), str(tmp_path / "ball.ply")]


def test_views_npz_match_the_scene_through_the_written_cameras(tmp_path, meshes, capsys):
    out = tmp_path / "set"
    assert main(["views", *meshes, "--orbit", "3", "--out", str(out), "--width", "40", "--height", "30"]) == 0
    assert "wrote 3 views" in capsys.readouterr().out
    rec = ck.io.read_colmap(out / "colmap")
    cams, sizes = ck.io.read_transforms(out / "transforms.json")
    assert sorted(rec.cameras) == sorted(cams) == ["000000.png", "000001.png", "000002.png"]
    scene = ck.Scene(device="cpu")
    for p in meshes:
        m = trimesh.load(p)
        scene.add(m.vertices, m.faces)
    for name, cam in rec.cameras.items():
        got = np.load(out / name.replace(".png", ".npz"))
        want = scene.render(cam, 40, 30)
        np.testing.assert_array_equal(got["instance"], want.instance)
        np.testing.assert_array_equal(got["depth"], want.depth)
        assert (want.instance == 0).any() and (want.instance == 1).any()  # both objects in view


def test_views_bop_and_png_formats(tmp_path, meshes):
    assert main(["views", *meshes, "--sphere", "2", "--out", str(tmp_path / "b"), "--format", "bop",
                 "--width", "32", "--height", "24"]) == 0
    for f in ("scene_camera.json", "scene_gt.json", "scene_gt_info.json", "depth/000001.png",
              "mask_visib/000001_000001.png", "colmap/cameras.txt"):
        assert (tmp_path / "b" / f).is_file(), f
    assert main(["views", *meshes, "--orbit", "1", "--out", str(tmp_path / "p"), "--format", "png",
                 "--width", "32", "--height", "24"]) == 0
    assert (tmp_path / "p" / "000000_depth.png").is_file() and (tmp_path / "p" / "000000_instance.png").is_file()


def test_views_bad_input_exits_2_with_one_line(tmp_path, meshes, capsys):
    assert main(["views", str(tmp_path / "missing.obj"), "--orbit", "2", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "missing.obj" in err[0]
    (tmp_path / "junk.glb").write_bytes(b"not a mesh")
    assert main(["views", str(tmp_path / "junk.glb"), "--orbit", "2", "--out", str(tmp_path / "o")]) == 2
    assert "junk.glb" in capsys.readouterr().err
    assert main(["views", meshes[0], "--orbit", "0", "--out", str(tmp_path / "o")]) == 2
    assert main(["views", meshes[0], "--orbit", "2", "--out", str(tmp_path / "o"), "--device", "gpu:9"]) == 2
    with pytest.raises(SystemExit) as e:  # argparse: neither --orbit nor --sphere
        main(["views", meshes[0], "--out", str(tmp_path / "o")])
    assert e.value.code == 2
