"""`robot-agent cpg-figures OUTDIR` writes every figure of seed 001 that the CPG reproduces, as PNGs."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from robot_agent.cpg.figures import FIGURES

AGENT = str(Path(sys.executable).with_name("robot-agent"))


@pytest.mark.slow
def test_the_figures_command_writes_every_figure(tmp_path):
    outdir = tmp_path / "figures"
    proc = subprocess.run([AGENT, "cpg-figures", str(outdir)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    written = sorted(p.name for p in outdir.iterdir())
    assert written == sorted(FIGURES) and len(written) == 7
    for name in written:
        data = (outdir / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000
    assert proc.stdout.split() == [str(outdir / name) for name in FIGURES]


def test_an_unwritable_directory_is_a_clear_error(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    proc = subprocess.run(
        [AGENT, "cpg-figures", str(blocker / "sub")], capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == 2 and "cannot write figures into" in proc.stderr
