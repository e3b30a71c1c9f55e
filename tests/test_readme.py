"""The README's Python examples and its main job run as written."""

import pathlib
import re

import pytest

import camkernels as ck
from camkernels.__main__ import main

from _impls import DEVICES

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_readme_examples_run():
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert blocks, "README has no python example"
    for code in blocks:
        exec(compile(code, "README.md", "exec"), {})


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
