"""The figure examples of the repository (examples/*.py) run against the
installed bindings and exit 0 (pictures are skipped without matplotlib). The
examples with arguments of their own have their own tests (``DEDICATED``)."""

import subprocess
import sys

import pytest

from oracle import REPO

#: examples tested by their own test files (test_fleet_dask.py, test_push_recovery.py)
DEDICATED = {"fleet_dask", "push_recovery", "push_evidence"}
EXAMPLES = sorted(p for p in (REPO / "examples").glob("*.py")
                  if not p.name.startswith("_") and p.stem not in DEDICATED)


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
