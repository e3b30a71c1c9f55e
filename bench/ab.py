"""Interleaved A/B of a benchmark between two checkouts (e.g. a change against its parent), so that
both see the same machine state: rounds alternate A, B, B, A, ... and each row's median and range
over the rounds are printed side by side.

    git worktree add /tmp/base HEAD~1 && python -m venv /tmp/basevenv \\
        && /tmp/basevenv/bin/pip install -e /tmp/base
    python bench/ab.py --a /tmp/basevenv/bin/python:/tmp/base --b python:. --rounds 5 -- \\
        points.py --device cpu --n 4000000 --repeats 5 --baselines none

Each side runs its own checkout's ``bench/<script>`` with its own Python (``PYTHON:DIR``) and
``--json``; rows are matched by their ``what`` field (and ``n``), and the ratio is B / A of the
medians of the per-round medians.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile


def run(side: str, script: str, args: list[str], path: str | None = None) -> list[dict]:
    """One run of ``script`` on a side ``PYTHON:DIR`` (``path``: put first on PYTHONPATH, for a
    checkout used without installing it): its JSON rows."""
    python, _, root = side.partition(":")
    root = os.path.abspath(root or ".")
    env = dict(os.environ)
    if path:
        env["PYTHONPATH"] = os.pathsep.join([os.path.abspath(path), *filter(None, [env.get("PYTHONPATH")])])
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "rows.json")
        cmd = [python, os.path.join(root, "bench", script), *args, "--json", out]
        subprocess.run(cmd, check=True, cwd=root, stdout=subprocess.DEVNULL, env=env)
        with open(out) as f:
            data = json.load(f)
    return data["rows"] if isinstance(data, dict) else data


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--a", required=True, help="PYTHON:DIR of side A (the baseline)")
    ap.add_argument("--b", required=True, help="PYTHON:DIR of side B (the change)")
    ap.add_argument("--a-path", help="a directory to put first on side A's PYTHONPATH")
    ap.add_argument("--b-path", help="a directory to put first on side B's PYTHONPATH")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--json", help="write both sides' per-round rows to this file")
    ap.add_argument("script", help="bench script name, e.g. points.py")
    ap.add_argument("args", nargs=argparse.REMAINDER, help="its arguments (after --)")
    a = ap.parse_args(argv)
    args = [x for x in a.args if x != "--"]
    got: dict[str, dict[tuple, list[float]]] = {"A": {}, "B": {}}
    for r in range(a.rounds):
        order = ("A", "B") if r % 2 == 0 else ("B", "A")
        for s in order:
            for row in run(a.a if s == "A" else a.b, a.script, args, a.a_path if s == "A" else a.b_path):
                got[s].setdefault((row["what"], row.get("n")), []).append(row["ms"])
        print(f"round {r + 1}/{a.rounds} done", file=sys.stderr)
    print(f"{'what':48s} {'n':>11s} {'A ms (range)':>24s} {'B ms (range)':>24s} {'B/A':>6s}")
    for key, ta in got["A"].items():
        tb = got["B"].get(key)
        if not tb:
            continue
        ma, mb = statistics.median(ta), statistics.median(tb)
        print(f"{key[0][:48]:48s} {str(key[1]):>11s} {ma:9.2f} ({min(ta):.2f}-{max(ta):.2f})"
              f" {mb:9.2f} ({min(tb):.2f}-{max(tb):.2f}) {mb / ma:6.3f}")
    if a.json:
        with open(a.json, "w") as f:
            json.dump({s: {f"{k[0]}|{k[1]}": v for k, v in d.items()} for s, d in got.items()}, f, indent=1)


if __name__ == "__main__":
    main()
