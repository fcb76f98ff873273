"""The package as a user installs it: the robot inside the wheel, light commands stay light."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

from conftest import ROOT


def _clean_tree(dest):
    """The project's files (tracked, or new and not ignored) copied to ``dest``: no build/,
    egg-info or other leftovers of earlier builds that setuptools would reuse."""
    files = subprocess.run(
        ["git", "ls-files", "--cached", "--others", "--exclude-standard", "-z"],
        cwd=ROOT,
        check=True,
        capture_output=True,
        text=True,
    ).stdout.split("\0")
    for name in filter(None, files):
        src = ROOT / name
        if src.is_file():
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / name)
    return dest


def test_the_wheel_ships_the_robot_and_runs_it_from_any_folder(tmp_path):
    """A non-editable build from a clean copy holds models/diffdrive.xml as mjchain/models;
    installed on its own (``--target``) and run from an unrelated folder by an interpreter that
    cannot see the editable install (``-S``, no .pth files), the bundled robot loads and runs,
    and every mjchain module comes from the wheel."""
    tree = _clean_tree(tmp_path / "tree")
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", str(tree), "-w", str(tmp_path)],
        check=True,
        capture_output=True,
    )
    (wheel,) = tmp_path.glob("mjchain-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    assert "mjchain/models/diffdrive.xml" in names
    for robot in ("burger", "husky"):  # every bundled robot class
        assert f"mjchain/models/{robot}.xml" in names
    # the Foxglove layout (`mjchain layout`) and the licence pyproject.toml names
    assert "mjchain/foxglove/mjchain-layout.json" in names
    assert any(n.endswith(".dist-info/licenses/LICENSE") for n in names)
    # the report's templates, styles and script (`mjchain report`)
    for name in ("report.html.j2", "blocks.html.j2", "report.css", "sort.js"):
        assert f"mjchain/report/templates/{name}" in names
    # the studies' scenarios, every one of the checkout's
    shipped = {n.removeprefix("mjchain/scenarios/") for n in names if n.endswith(".yaml")}
    assert shipped == {
        p.relative_to(ROOT / "scenarios").as_posix() for p in ROOT.glob("scenarios/**/*.yaml")
    }
    packages = {p.parent.relative_to(ROOT).as_posix() for p in ROOT.glob("mjchain/**/__init__.py")}
    assert {f"{p}/__init__.py" for p in packages} <= set(names)
    site = tmp_path / "site"
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(site), wheel],
        check=True,
        capture_output=True,
    )
    work = tmp_path / "elsewhere"
    work.mkdir()
    text = (ROOT / "scenarios" / "validation" / "line-gentle.yaml").read_text()
    (work / "s.yaml").write_text(text.replace("duration: 30.0", "duration: 1.0"))
    code = (
        "import json, sys; from mjchain.cli import main; code = main(sys.argv[1:]); "
        "print(json.dumps({m.__name__: m.__file__ for m in list(sys.modules.values()) "
        "if m.__name__.split('.')[0] == 'mjchain' and getattr(m, '__file__', None)})); "
        "sys.exit(code)"
    )
    deps = [p for p in sys.path if p.endswith("site-packages")]  # mujoco, numpy, … (no .pth)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(site), *deps]), "MPLBACKEND": "Agg"}
    proc = subprocess.run(
        [sys.executable, "-S", "-c", code, "run", "s.yaml", "--mode", "mujoco", "--out", "out"],
        cwd=work,
        env=env,
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stderr
    modules = json.loads(proc.stdout.splitlines()[-1])
    assert "mjchain.modes.mujoco_mode" in modules
    outside = {m: f for m, f in modules.items() if not f.startswith(str(site))}
    assert not outside, outside
    summary = json.loads((work / "out" / "summary.json").read_text())
    assert summary["modes"]["mujoco"]["status"] == "ok"
    assert summary["modes"]["mujoco"]["info"]["model"] == "bundled:diffdrive.xml"
    # the peaking study reads its scenarios from the wheel, whatever the working folder
    proc = subprocess.run(
        [
            sys.executable,
            "-S",
            "-c",
            "from mjchain.studies.peaking import STUDY_DIR; print(STUDY_DIR)",
        ],
        cwd=work,
        env=env,
        capture_output=True,
        text=True,
    )
    study = Path(proc.stdout.strip())
    assert proc.returncode == 0 and study.is_relative_to(site), proc.stderr
    assert len(list(study.glob("*.yaml"))) == len(list((ROOT / "scenarios/peaking").glob("*.yaml")))
    # `mjchain layout`: the Foxglove layout inside the wheel, the checkout's file byte for byte
    proc = subprocess.run(
        [sys.executable, "-S", "-c", code, "layout"], cwd=work, env=env, capture_output=True,
        text=True,
    )  # fmt: skip
    layout = Path(proc.stdout.splitlines()[0])
    assert proc.returncode == 0 and layout.is_relative_to(site), proc.stderr
    checkout = ROOT / "mjchain" / "foxglove" / "mjchain-layout.json"
    assert layout.read_bytes() == checkout.read_bytes()
    # the robots from the wheel, and a user's own MJCF (written by the docs'
    # conventions: a copy of the Burger class under another name) checked and run by path
    proc = subprocess.run(
        [sys.executable, "-S", "-c", code, "robots", "--json"],
        cwd=work,
        env=env,
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stderr
    listed = json.loads("\n".join(proc.stdout.splitlines()[:-1]))
    assert {r["name"] for r in listed} >= {"diffdrive", "burger", "husky"}
    mine = (ROOT / "models" / "burger.xml").read_text().replace("mjchain_burger", "my_robot")
    (work / "my_robot.xml").write_text(mine)
    proc = subprocess.run(
        [sys.executable, "-S", "-c", code, "check-robot", "my_robot.xml"],
        cwd=work,
        env=env,
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stderr
    assert "my_robot.xml: conforms (differential, 2 wheels" in proc.stdout
    (work / "t.yaml").write_text((work / "s.yaml").read_text() + "mujoco:\n  model: my_robot.xml\n")
    proc = subprocess.run(
        [sys.executable, "-S", "-c", code, "run", "t.yaml", "--mode", "mujoco", "--out", "t"],
        cwd=work,
        env=env,
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stderr
    info = json.loads((work / "t" / "summary.json").read_text())["modes"]["mujoco"]["info"]
    assert (info["wheel_radius"], info["track_width"]) == (0.033, 0.16)
    # the studies from the wheel: a cut-down leaderboard (a one-task leaderboard file given
    # explicitly) on another robot, its tasks scaled from the wheel's models
    (work / "board.yaml").write_text(
        "tasks:\n  circle:\n    duration: 1.0\n    control_rate: 100.0\n"
        "    robot: {start: {x: -1.0, y: -1.0, theta: 0.0}}\n"
        "    reference: {kind: circle, start: {x: 0.0, y: 0.0, theta: 0.0}, speed: 1.0, "
        "radius: 1.0}\ncontrollers:\n  kanayama: {controller: {kind: kanayama}}\n"
    )
    args = ["leaderboard", "--file", "board.yaml", "--robot", "husky", "--mode", "sampled"]
    proc = subprocess.run(
        [sys.executable, "-S", "-c", code, *args, "--out", "lb", "--jobs", "1"],
        cwd=work,
        env=env,
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stderr
    modules = json.loads(proc.stdout.splitlines()[-1])
    assert "mjchain.studies.leaderboard" in modules
    assert all(f.startswith(str(site)) for f in modules.values()), modules
    rows = (work / "lb" / "instances.csv").read_text().splitlines()
    assert rows[1].startswith("circle,kanayama,sampled,husky,0,0,ok,")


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


def import_cycles(package: Path, functions: bool = True) -> list[tuple[str, ...]]:
    """The import circles among a package's modules: each set of modules that import one
    another round (a strongly connected component of the import graph, sorted), counting the
    imports inside functions (``functions``; they run when called) or only the module-level
    ones. Imports in ``if TYPE_CHECKING:`` blocks never run and are not counted."""
    import ast

    mods = {}
    for f in package.rglob("*.py"):
        parts = f.relative_to(package.parent).with_suffix("").parts
        mods[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = f
    graph: dict[str, set[str]] = {}
    for name, f in mods.items():
        pkg = name if f.name == "__init__.py" else name.rpartition(".")[0]
        tree = ast.parse(f.read_text())
        typing_only = {
            id(n)
            for node in ast.walk(tree)
            if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test)
            for b in node.body
            for n in ast.walk(b)
        }
        nodes = [n for n in ast.walk(tree) if id(n) not in typing_only] if functions else tree.body
        deps = set()
        for node in nodes:
            if isinstance(node, ast.ImportFrom):
                base = pkg.split(".")[: len(pkg.split(".")) - max(node.level - 1, 0)]
                target = ".".join([*base, node.module] if node.module else base)
                if not node.level:
                    target = node.module or ""
                for alias in node.names:  # a submodule, or a name of the module itself
                    sub = f"{target}.{alias.name}"
                    deps.add(sub if sub in mods else target)
            elif isinstance(node, ast.Import):
                deps.update(a.name for a in node.names)
        graph[name] = {d for d in deps if d in mods and d != name}
    # Tarjan's strongly connected components, iteratively
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[tuple[str, ...]] = []
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            w = next(it, None)
            if w is None:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = []
                    while True:
                        u = stack.pop()
                        on.discard(u)
                        comp.append(u)
                        if u == v:
                            break
                    if len(comp) > 1:
                        out.append(tuple(sorted(comp)))
            elif w not in index:
                index[w] = low[w] = len(index)
                stack.append(w)
                on.add(w)
                work.append((w, iter(sorted(graph[w]))))
            elif w in on:
                low[v] = min(low[v], index[w])
    return sorted(out)


def test_no_import_cycle(tmp_path):
    """No module of mjchain imports one that imports it back, at import time or inside a
    function (the check finds a planted circle of each kind)."""
    planted = tmp_path / "pkg"
    (planted / "sub").mkdir(parents=True)
    (planted / "__init__.py").write_text("from .a import x\n")
    (planted / "a.py").write_text("from .sub.b import y\nx = 1\n")
    (planted / "sub" / "__init__.py").write_text("")
    (planted / "sub" / "b.py").write_text(
        "from .. import a\ny = 2\n\ndef f():\n    from ..c import z\n"
    )
    (planted / "c.py").write_text("from .sub import b\nz = 3\n")
    (planted / "d.py").write_text("if TYPE_CHECKING:\n    from .e import w\n")
    (planted / "e.py").write_text("from .d import v\n")  # (d's import never runs)
    assert import_cycles(planted, functions=False) == [("pkg.a", "pkg.sub.b")]
    assert import_cycles(planted) == [("pkg.a", "pkg.c", "pkg.sub.b")]  # b's f() imports c
    assert import_cycles(ROOT / "mjchain") == []
