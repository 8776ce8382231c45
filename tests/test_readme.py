"""The README's Python examples run as written."""

from __future__ import annotations

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_python_example_runs():
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert blocks, "the README has a Python example"
    namespace: dict = {}
    exec(compile(blocks[0], "README.md", "exec"), namespace)  # noqa: S102
    res = namespace["res"]
    assert res.final_pose.shape == (3, 6) and res.final_q.shape == (3, 5, 4)
    assert (res.final_error_m < 0.05).all()


def test_readme_object_example_runs():
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    objects = [b for b in blocks if "handgrasp.objects" in b]
    assert objects, "the README has an objects example"
    namespace: dict = {}
    exec(compile(objects[0], "README.md", "exec"), namespace)  # noqa: S102
    assert namespace["obj"].signed_distance(namespace["p"]).shape == (4,)
