"""The README as a front door that stays true: at most 200 lines; every command in its code
blocks parses as mjchain's own parser reads it and the cheap ones run; its plugin is a real
plugin; every number it quotes is in the committed results; every link resolves."""

from __future__ import annotations

import bisect
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from mjchain.cli import build_parser

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
TEXT = README.read_text(encoding="utf-8")
BLOCKS = re.findall(r"^```(\w*)\n(.*?)^```", TEXT, re.M | re.S)
# commands cheap enough to run here (in a copy of results/); the others are parsed only
CHEAP = ("mjchain report", "mjchain check-controller")
# numbers in the README that are not results, each with its reason
NOT_RESULTS = {
    "3": "'3-D chained systems' (the paper's title)",
    "12": "the paper's journal volume, IJMUE 12(1)",
    "1": "the paper's journal issue, IJMUE 12(1)",
    "2017": "the paper's year",
    "3.11": "the Python version required",
    "19.6": "mjchain reproduce's measured wall time (docs/usage.md says how it was measured)",
    "21.9": "mjchain reproduce's measured wall time",
    "7.2": "mjchain reproduce's measured CPU time",
    "7.4": "mjchain reproduce's measured CPU time",
    "2026": "the date of that measurement (2026-12-22; 12 is also the journal's volume)",
    "22": "the date of that measurement",
    "8": "the machine's load during that measurement",
    "10": "the machine's load during that measurement",
}


def commands() -> list[str]:
    """Every command line of the README's bash blocks, `&&` chains split."""
    out = []
    for lang, body in BLOCKS:
        if lang not in ("bash", "sh"):
            continue
        for line in body.splitlines():
            line = line.split(" #")[0].strip()
            out += [c.strip() for c in line.split("&&") if c.strip()]
    return out


def test_the_readme_is_a_front_door():
    assert len(TEXT.splitlines()) <= 200
    assert "results/peaking/circle-full.gif" in TEXT  # the GIF
    assert "(results/leaderboard/report.html)" in TEXT and "(results/paper/report.html)" in TEXT
    (shot,) = re.findall(r"!\[[^\]]*\]\((docs/[^)]+\.png)\)", TEXT)  # one screenshot, small
    assert (ROOT / shot).stat().st_size < 100_000
    assert (ROOT / "results/leaderboard/report.html").stat().st_size <= 5_000_000
    plugin = _plugin()
    assert 15 <= len(plugin.strip().splitlines()) <= 25


def _plugin() -> str:
    (code,) = [b for lang, b in BLOCKS if lang == "python" and "def command" in b]
    return code


def test_every_command_parses():
    """The setup, the tests, the plugin's and the report's commands: mjchain's by its own
    parser (the exact arguments, not only --help), pip's install by the files it names."""
    seen = set()
    for cmd in commands():
        argv = shlex.split(cmd)
        env = [a for a in argv if re.match(r"^[A-Z_]+=", a)]
        argv = argv[len(env) :]
        seen.add(argv[0])
        if argv[0] == "mjchain":
            args = build_parser().parse_args(argv[1:])  # SystemExit(2) on a mistake
            assert callable(args.func)
        elif argv[0] == "pip":
            assert argv[1] == "install" and (ROOT / argv[argv.index("-c") + 1]).is_file()
            extras = re.search(r"\[(.*)\]", argv[-1]).group(1).split(",")
            pyproject = (ROOT / "pyproject.toml").read_text()
            assert all(re.search(rf"^{e} = \[", pyproject, re.M) for e in extras), extras
        elif argv[:3] == ["python", "-m", "pytest"]:
            assert (
                subprocess.run(
                    [sys.executable, *argv[1:], "--help"], capture_output=True
                ).returncode
                == 0
            )
        elif argv[:3] == ["python3", "-m", "venv"] or argv[0] == ".":
            assert shutil.which("python3")
        else:
            pytest.fail(f"README command not checked: {cmd}")
    assert {"mjchain", "pip", "python"} <= seen


def test_the_cheap_commands_run(tmp_path):
    """The plugin block saved as mylaws.py conforms (check-controller), and the report is
    made (in a copy of results/, so the committed pages stay as they are)."""
    shutil.copytree(ROOT / "results" / "leaderboard", tmp_path / "results" / "leaderboard")
    (tmp_path / "mylaws.py").write_text(_plugin())
    exe = Path(sys.executable).parent / "mjchain"
    ran = 0
    for cmd in commands():
        argv = shlex.split(cmd)
        env = dict(a.split("=", 1) for a in argv if re.match(r"^[A-Z_]+=", a))
        argv = argv[len(env) :]
        if not any(
            cmd.removeprefix(" ".join(f"{k}={v}" for k, v in env.items())).strip().startswith(c)
            for c in CHEAP
        ):
            continue
        if argv[:2] == ["mjchain", "report"] and not (tmp_path / argv[2]).is_dir():
            continue  # a folder an earlier, long command would have made
        import os

        proc = subprocess.run(
            [str(exe), *argv[1:]],
            cwd=tmp_path,
            env={**os.environ, **env},
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert proc.returncode == 0, (cmd, proc.stdout[-2000:], proc.stderr[-2000:])
        ran += 1
    assert ran >= 2
    assert (tmp_path / "results" / "leaderboard" / "report.html").is_file()


# --------------------------------------------------------------------------- numbers

NUMBER = re.compile(r"(?<![\w.\-])[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?(?![\w])")


def _prose() -> str:
    """The README without code blocks, inline code, link targets and picture paths."""
    text = re.sub(r"^```.*?^```", "", TEXT, flags=re.M | re.S)
    text = re.sub(r"`[^`]*`", "", text)
    text = re.sub(r"\]\([^)]*\)", "]", text)
    return text


def _committed_numbers() -> list[float]:
    """The numbers of the committed results' tables as people read them (``results/**/*.md``,
    to the digits they show: the full-precision CSVs would match nearly any number)."""
    values = set()
    for path in (ROOT / "results").rglob("*.md"):
        if path.is_file():
            for m in NUMBER.finditer(path.read_text(encoding="utf-8")):
                try:
                    values.add(float(m.group(0)))
                except ValueError:
                    pass
    return sorted(values)


def _found(token: str, values: list[float]) -> bool:
    """Whether a committed value shows as ``token`` at its precision (0.0584 is 0.05837…)."""
    x = float(token)
    mantissa = token.lower().split("e")[0]
    decimals = len(mantissa.split(".")[1]) if "." in mantissa else 0
    half = 0.5 * 10.0 ** (-decimals)
    if "e" in token.lower():
        half *= 10.0 ** int(token.lower().split("e")[1])
    lo = bisect.bisect_left(values, x - half * (1 + 1e-9))
    return lo < len(values) and values[lo] <= x + half * (1 + 1e-9)


def test_every_number_is_a_committed_result():
    values = _committed_numbers()
    missing = [
        t for t in NUMBER.findall(_prose()) if t not in NOT_RESULTS and not _found(t, values)
    ]
    assert not missing, f"numbers in the README not in results/: {missing}"


def test_the_number_check_catches_a_made_up_number():
    values = _committed_numbers()
    assert _found("25.55", values) and _found("0.638", values) and _found("0.057", values)
    # each README figure's neighbour at the digits shown is in no committed table
    for made_up in ("25.56", "0.639", "2.49", "0.0585", "1016", "0.867", "42.35"):
        assert not _found(made_up, values), made_up


# --------------------------------------------------------------------------- links


def _slug(heading: str) -> str:
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


@pytest.mark.parametrize("md", ["README.md", "docs/results.md", "docs/usage.md", "docs/report.md"])
def test_links_resolve(md):
    path = ROOT / md
    text = re.sub(r"^```.*?^```", "", path.read_text(encoding="utf-8"), flags=re.M | re.S)
    bad = []
    for link in re.findall(r"\]\(([^)\s]+)\)", text):
        if link.startswith(("http://", "https://")):
            continue
        target, _, anchor = link.partition("#")
        file = (path.parent / target).resolve() if target else path
        if not file.exists():
            bad.append(link)
        elif anchor and file.suffix == ".md":
            heads = re.findall(r"^#+ (.*)$", file.read_text(encoding="utf-8"), re.M)
            if anchor not in {_slug(h) for h in heads}:
                bad.append(link)
    assert not bad, bad
