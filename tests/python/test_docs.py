"""docs/python.md's worked example runs as written, on the demo."""

import re
import runpy
import shutil
import sys
from pathlib import Path

DOC = Path(__file__).resolve().parents[2] / "docs" / "python.md"


def test_worked_example(demo, tmp_path, capsys):
    block = re.search(r"```python\n(.*?)```", DOC.read_text(), re.S).group(1)
    script = tmp_path / "example.py"
    script.write_text(block)
    copy = tmp_path / "demo"
    shutil.copytree(demo, copy)
    argv = sys.argv
    sys.argv = [str(script), str(copy)]
    try:
        runpy.run_path(str(script), run_name="__main__")
    finally:
        sys.argv = argv
    out = capsys.readouterr().out
    assert "['Cs', 'mask']" in out
    assert "mean coverage" in out and "covered pixels" in out
    assert (copy / "bake_py" / "manifest.json").exists()
