"""The README's ten-line example and the notebook-style example run as documented."""

import contextlib
import io
import re
import subprocess
import sys

from conftest import ROOT


def readme_example():
    """The Python block of the README's "Python, in process" paragraph."""
    text = (ROOT / "README.md").read_text()
    part = text[text.index("**Python, in process.**"):]
    return re.search(r"```python\n(.*?)```", part, re.S).group(1)


def test_readme_example_tracks():
    code = readme_example()
    assert 'plant="rapier"' in code and "skidlab.run(" in code
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, "README.md", "exec"), {})
    rms, final = map(float, out.getvalue().split())
    # Measured: rms 0.294 m, final 0.085 m over 30 s on rapier (0.280 / 0.093 on planar), from
    # a 1.94 m initial error. A law that stopped tracking would end near that initial error.
    assert final < 0.2 and rms < 0.5, (rms, final)


def test_notebook_example(tmp_path):
    png = tmp_path / "pd.png"
    p = subprocess.run(
        [sys.executable, str(ROOT / "python" / "examples" / "notebook_pd.py"), "--duration", "2",
         "--out", str(png)],
        cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert "python:PdOnD: rms" in p.stdout and "robust: rms" in p.stdout
    # The plot is optional (matplotlib may be absent, as in CI): then the script says so.
    assert png.exists() or "matplotlib is not installed" in p.stdout
