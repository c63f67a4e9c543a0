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


def docs_example():
    """The Python block of docs/python.md's "Ten lines"."""
    text = (ROOT / "docs" / "python.md").read_text()
    part = text[text.index("## Ten lines"):]
    return re.search(r"```python\n(.*?)```", part, re.S).group(1)


def test_docs_example_repeats_its_numbers():
    # Probe D12: the example kept its state in a module-global dict, so a second run in the
    # same session (a notebook cell run again) started from the previous run's last pose: rms
    # 0.28045 m instead of 0.28001 m on planar, a first torque of -9.95 N m instead of 2.05.
    # The documented numbers are 8.5 cm final on rapier (rms 0.294 m), 9.3 cm on planar
    # (0.280 m), measured 0.08492 / 0.09320 m; here each to the documented millimetre, and the
    # second run (again the documented lines, and the same object reused) equal to the bit.
    code = docs_example()
    again = code[code.index("r = skidlab.run("):]
    for plant, rms_doc, final_doc in (("rapier", 0.294, 0.085), ("planar", 0.280, 0.093)):
        c = code.replace('plant="rapier"', f'plant="{plant}"')
        ns = {}
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            exec(compile(c, "docs/python.md", "exec"), ns)
            exec(again.replace('plant="rapier"', f'plant="{plant}"'), ns)
            ns["ctl"] = ns["MyController"]()
            reuse = again.replace('plant="rapier"', f'plant="{plant}"').replace(
                "MyController()", "ctl")
            exec(reuse, ns)
            exec(reuse, ns)
        lines = out.getvalue().splitlines()
        assert len(lines) == 4 and len(set(lines)) == 1, (plant, lines)
        rms, final = map(float, lines[0].split())
        assert round(rms, 3) == rms_doc and round(final, 3) == final_doc, (plant, rms, final)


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
