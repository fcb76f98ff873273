"""The package as a user installs it: the robot inside the wheel, light commands stay light."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import zipfile

from conftest import ROOT


def test_the_wheel_ships_the_robot_and_runs_it_from_any_folder(tmp_path):
    """A non-editable build holds models/diffdrive.xml as mjchain/models; installed on its
    own (``--target``) and run from an unrelated folder, the bundled robot loads and runs."""
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", str(ROOT), "-w", str(tmp_path)],
        check=True,
        capture_output=True,
    )
    (wheel,) = tmp_path.glob("mjchain-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    assert "mjchain/models/diffdrive.xml" in names
    site = tmp_path / "site"
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(site), wheel],
        check=True,
        capture_output=True,
    )
    work = tmp_path / "elsewhere"
    work.mkdir()
    scenario = work / "s.yaml"
    text = (ROOT / "scenarios" / "validation" / "line-gentle.yaml").read_text()
    scenario.write_text(text.replace("duration: 30.0", "duration: 1.0"))
    code = (
        "import json, sys; from mjchain.cli import main; import mjchain.assets as a; "
        "print(json.dumps(str(a.DEFAULT_MODEL))); sys.exit(main(sys.argv[1:]))"
    )
    env = {**os.environ, "PYTHONPATH": str(site), "MPLBACKEND": "Agg"}
    proc = subprocess.run(
        [sys.executable, "-c", code, "run", "s.yaml", "--mode", "mujoco", "--out", "out"],
        cwd=work,
        env=env,
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stderr
    model = json.loads(proc.stdout.splitlines()[0])
    assert model.startswith(str(site)), model  # the installed copy, not the source tree
    summary = json.loads((work / "out" / "summary.json").read_text())
    assert summary["modes"]["mujoco"]["status"] == "ok"
    assert summary["modes"]["mujoco"]["info"]["model"] == model


def test_schema_and_validate_import_neither_mujoco_nor_mcap():
    code = (
        "import sys, contextlib, io; from mjchain.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    assert main(['schema']) == 0\n"
        f"    assert main(['validate', {str(ROOT / 'scenarios')!r}]) == 0\n"
        "print(sorted(m for m in ('mujoco', 'mcap') if m in sys.modules))"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]"
