"""The Python examples of the repository (examples/*.py) run against the
installed bindings and exit 0 (pictures are skipped without matplotlib)."""

import subprocess
import sys

import pytest

from oracle import REPO

# The push-recovery scripts take no --out and run for minutes; test_push_recovery.py runs their loop.
SEPARATE = {"push_recovery.py", "push_evidence.py"}
EXAMPLES = sorted(p for p in (REPO / "examples").glob("*.py") if not p.name.startswith("_") and p.name not in SEPARATE)


@pytest.mark.parametrize("script", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_runs(script, tmp_path):
    env = {"MPLBACKEND": "Agg", "PATH": "/usr/bin:/bin", "PYTHONDONTWRITEBYTECODE": "1"}
    proc = subprocess.run([sys.executable, str(script), "--out", str(tmp_path)], cwd=script.parent,
                          capture_output=True, text=True, timeout=300, env=env)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert proc.stdout.strip(), "an example prints its progress"
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        return
    assert list(tmp_path.glob("*.png")), f"no picture saved: {proc.stdout[-1000:]}"
