"""The README's Python example runs as written (with a real dump for its file name)."""

import re
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

README = Path(__file__).resolve().parents[2] / "README.md"


def test_the_readme_example_runs(dumps, tmp_path, monkeypatch):
    text = README.read_text()
    section = text[text.index("## Python"):]
    blocks = re.findall(r"```python\n(.*?)```", section, re.S)
    assert blocks, "the README's Python section has no example"
    code = blocks[0].replace('"dump_00010"', repr(str(dumps / "sod_nx32_00020")))
    monkeypatch.chdir(tmp_path)
    space = {}
    exec(compile(code, "README.md (Python example)", "exec"), space)
    assert (tmp_path / "sigma.png").is_file()
    assert (tmp_path / "out" / "sod128" / "summary.json").is_file()
    assert space["sigma"].shape == (1024, 1024)
