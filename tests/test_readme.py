"""The README as a user reads it: its Python examples run as written on every device under test,
its set-up commands are the ones CI runs, its model table lists every registered camera class,
its API summary names every public name, and its main job runs."""

import pathlib
import re

import pytest

import camkernels as ck
from camkernels.__main__ import main
from camkernels.cameras import registry

from _impls import DEVICES

ROOT = pathlib.Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
DEVICE_LINE = 'device = "cpu"  # or "cuda:0"'


def _section(title: str) -> str:
    m = re.search(rf"^## {re.escape(title)}\n(.*?)(?=^## |\Z)", README, re.S | re.M)
    assert m, f"README has no section {title!r}"
    return m.group(1)


@pytest.mark.parametrize("device", DEVICES)
def test_readme_examples_run(device):
    """Every python block, in order in one namespace (as a reader pastes them into one session),
    with the device line set to ``device``; their asserts are the checks."""
    blocks = re.findall(r"```python\n(.*?)```", README, re.S)
    assert len(blocks) >= 3, "README should show points, meshes and many cameras"
    assert blocks[0].count(DEVICE_LINE) == 1, f"the first example should set {DEVICE_LINE!r}"
    assert all(DEVICE_LINE not in b for b in blocks[1:])
    blocks[0] = blocks[0].replace(DEVICE_LINE, f"device = {device!r}")
    namespace: dict = {}
    for i, code in enumerate(blocks):
        exec(compile(code, f"README.md python block {i + 1}", "exec"), namespace)
    assert namespace["device"] == device


def test_readme_setup_commands_are_what_ci_runs():
    install_run = "python -m pip install -e . && python -m camkernels"
    install_test = 'python -m pip install -e ".[test]" && python -m pytest -q'
    setup = _section("Set-up")
    assert install_run in setup and install_test in setup
    assert install_test in (ROOT / ".ci" / "run").read_text()


def test_readme_model_table_lists_every_registered_class():
    rows = [ln for ln in _section("Camera models").splitlines() if ln.startswith("| `")]
    listed = [re.match(r"\| `(\w+)`", ln).group(1) for ln in rows]
    assert sorted(listed) == sorted(registry.CLASSES), "README's model table and the registry differ"
    assert len(set(listed)) == len(listed)
    assert "camkernels/cameras/registry.py" in _section("Camera models")  # the recipe's link
    assert (ROOT / "camkernels" / "cameras" / "registry.py").is_file()


def test_readme_api_table_names_every_public_name():
    api = _section("API")
    for name in ck.__all__:
        if name in registry.CLASSES or name == "Camera":
            continue  # the model table's
        assert re.search(rf"\b{name}\b", api), f"README's API summary does not name {name}"
    for name in ck.reference.__all__:
        assert f"reference.{name}" in api, name


def test_main_job_runs_and_checks_every_model(capsys):
    """``python -m camkernels`` (the README's first command) at a small size: every model is
    rendered on the Warp CPU kernels and agrees with the reference (exit status 0)."""
    if "cpu" not in DEVICES:
        pytest.skip("the cpu device is not under test (CAMKERNELS_DEVICES, or no CPU compiler)")
    assert main(["--width", "40", "--height", "30", "--points", "3000"]) == 0
    out = capsys.readouterr().out
    for name in ck.scenes.default_cameras(8, 8):
        line = next(ln for ln in out.splitlines() if ln.startswith(name + " "))
        assert line.count("yes") == 2, line


def test_main_job_names_a_bad_device(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--device", "gpu:7"])
    assert e.value.code == 2 and "device must be a Warp device" in capsys.readouterr().err


def test_main_job_writes_previews_contact_sheet_and_summary(tmp_path, capsys):
    """``--out``: each 2D model's previews, the contact sheet of all of them and a summary that
    agrees with the printed checks; the console script ``camkernels`` runs the same job."""
    import json

    from PIL import Image

    if "cpu" not in DEVICES:
        pytest.skip("the cpu device is not under test (CAMKERNELS_DEVICES, or no CPU compiler)")
    assert main(["--width", "40", "--height", "30", "--points", "2000", "--out", str(tmp_path / "demo")]) == 0
    out = tmp_path / "demo"
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary["models"]) == set(ck.scenes.default_cameras(8, 8))
    assert all(m["points_match_reference"] and m["mesh_matches_reference"] for m in summary["models"].values())
    two_d = [n for n, c in ck.scenes.default_cameras(8, 8).items() if c.image_dim == 2]
    for name in two_d:
        stem = name.replace("(", "_").replace(")", "").replace(" ", "_")
        for kind in ("points_depth", "mesh_depth", "mesh_faces", "mesh_normals"):
            im = Image.open(out / f"{stem}_{kind}.png")
            assert im.size == (40, 30) and im.mode == "RGB"
    sheet = Image.open(out / "contact_sheet.png")
    assert sheet.size[0] == 4 * 40 and sheet.size[1] > 2 * len(two_d) // 4 * 30
    scripts = re.search(r"^\[project\.scripts\]\n(.*?)(?=^\[)", (ROOT / "pyproject.toml").read_text(), re.S | re.M)
    assert scripts and 'camkernels = "camkernels.__main__:cli"' in scripts.group(1)
