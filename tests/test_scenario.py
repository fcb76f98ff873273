"""Scenario files: every bundled one validates and runs; bad ones exit 2 naming the field."""

import json

import pytest
from conftest import PAPER, SCENARIOS

from mjchain.cli import main
from mjchain.runner import run_scenario
from mjchain.scenario import Scenario, load_scenario
from mjchain.schema import scenario_json_schema
from mjchain.sweep import SweepError, load_sweep
from mjchain.yamlsafe import MAX_FILE_BYTES, ScenarioError

GOOD = PAPER["fig2-circle-kexp"].read_text()


def _replace(old: str, new: str) -> str:
    assert old in GOOD, old
    return GOOD.replace(old, new, 1)


# (id, YAML text, fragments the message must contain)
BAD = [
    ("yaml-syntax", "name: [unclosed\n", ["YAML syntax error", "line 2"]),
    ("empty", "", ["empty document"]),
    ("not-a-mapping", "- 1\n- 2\n", ["expected a YAML mapping, got list"]),
    ("unknown-key", GOOD + "colour: red\n", ["colour", "unknown key 'colour'"]),
    (
        "unknown-nested-key",
        _replace("  k3: 1.5\n", "  k3: 1.5\n  k5: 1.0\n"),
        ["controller.k5", "unknown key"],
    ),
    ("missing-field", _replace("duration: 30.0  # s\n", ""), ["duration", "required", "nothing"]),
    (
        "wrong-type",
        _replace("duration: 30.0", "duration: long"),
        ["duration", "a number", "'long'"],
    ),
    ("string-number", _replace("duration: 30.0", "duration: '30.0'"), ["duration", "a number"]),
    ("bool-as-number", _replace("k1: 0.2", "k1: true"), ["controller.k1", "a number"]),
    ("duration-zero", _replace("duration: 30.0", "duration: 0.0"), ["duration", "greater than 0"]),
    ("rate-negative", _replace("control_rate: 100.0", "control_rate: -5.0"), ["control_rate"]),
    ("radius-zero", _replace("radius: 1.0", "radius: 0.0"), ["reference.radius", "nonzero"]),
    (
        "epsilon-one",
        _replace("epsilon: 0.5", "epsilon: 1.0"),
        ["controller.epsilon", "less than 1"],
    ),
    ("nan", _replace("k3: 1.5", "k3: .nan"), ["controller.k3", "finite"]),
    ("inf", _replace("duration: 30.0", "duration: .inf"), ["duration", "finite"]),
    ("gain-condition", _replace("k2: 2.0", "k2: 0.3"), ["controller", "k2 > 2 k1"]),
    ("bad-kind", _replace("kind: k_exponential", "kind: pid"), ["controller.kind", "pid"]),
    ("bad-reference-kind", _replace("kind: circle", "kind: spiral"), ["reference.kind"]),
    ("bad-name", _replace("name: paper-fig2-circle-kexp", "name: Has Spaces"), ["name"]),
    (
        "bad-mode",
        _replace("control_rate: 100.0", "control_rate: 100.0\nmodes: [ideal, fast]"),
        ["modes.1", "fast"],
    ),
    (
        "too-many-ticks",
        _replace("control_rate: 100.0", "control_rate: 1.0e+7"),
        ["duration", "control ticks"],
    ),
    (
        "python-tag",
        _replace("duration: 30.0", "duration: !!python/object/apply:os.system [id]"),
        ["unsupported YAML", "safe loading"],
    ),
    ("duplicate-key", GOOD + "duration: 5.0\n", ["duplicate key 'duration'"]),
    (
        "alias-bomb",
        "a: &a [x, x, x, x, x, x, x, x, x, x]\nb: &b [*a, *a, *a, *a, *a, *a, *a, *a, *a, *a]\n"
        "c: &c [*b, *b, *b, *b, *b, *b, *b, *b, *b, *b]\n"
        "d: &d [*c, *c, *c, *c, *c, *c, *c, *c, *c, *c]\n"
        "e: &e [*d, *d, *d, *d, *d, *d, *d, *d, *d, *d]\n",
        ["alias"],
    ),
    (
        "k4-negative",
        _replace("kind: k_exponential\n", "kind: practical\n  k4: -1.0\n").replace(
            "  epsilon: 0.5\n", ""
        ),
        ["controller.k4", "greater than or equal to 0"],
    ),
    (
        "settle-negative",
        _replace("settle_time: 5.0", "settle_time: -1.0"),
        ["analysis.settle_time"],
    ),
    (
        "rate-zero",
        _replace("control_rate: 100.0", "control_rate: 0.0"),
        ["control_rate", "greater than 0"],
    ),
    (
        "epsilon-zero",
        _replace("epsilon: 0.5", "epsilon: 0.0"),
        ["controller.epsilon", "greater than 0"],
    ),
    (
        "k4-above-bound",
        _replace("kind: k_exponential\n", "kind: practical\n  k4: 2.0\n  delta: 0.1\n").replace(
            "  epsilon: 0.5\n", ""
        ),
        ["controller", "k4"],
    ),
    ("nan-nested", _replace("x: -1.0", "x: .NaN"), ["robot.start.x", "finite"]),
    ("minus-inf", _replace("settle_time: 5.0", "settle_time: -.inf"), ["analysis.settle_time"]),
    ("diverge-error-zero", GOOD + "  diverge_error: 0.0\n", ["analysis.diverge_error"]),
    (
        "custom-tag",
        _replace("duration: 30.0", "duration: !seconds 30.0"),
        ["unsupported YAML", "!seconds"],
    ),
    ("set-tag", _replace("duration: 30.0", "duration: !!set {a, b}"), ["duration"]),
    (
        "no-modes",
        _replace("control_rate: 100.0", "control_rate: 100.0\nmodes: []"),
        ["modes", "at least 1"],
    ),
    (
        "repeated-mode",
        _replace("control_rate: 100.0", "control_rate: 100.0\nmodes: [ideal, ideal]"),
        ["modes", "each mode at most once"],
    ),
    ("seed-float", GOOD + "seed: 1.5\n", ["seed", "an integer"]),
    ("latency-negative", GOOD + "mujoco: {latency_ticks: -1}\n", ["mujoco.latency_ticks"]),
    # what the mujoco mode needs (run with --mode mujoco): timestep, model file
    (
        "mujoco-timestep",
        GOOD + "mujoco: {timestep: 0.003}\n",
        ["mujoco.timestep", "dividing the control period 0.01 s", "3.333 steps"],
    ),
    (
        "mujoco-rate",
        _replace("control_rate: 100.0", "control_rate: 300.0"),
        ["control_rate", "model's physics timesteps (0.002 s)", "300 Hz"],
    ),
    (
        "mujoco-missing-model",
        GOOD + "mujoco: {model: no-such-robot.xml}\n",
        ["mujoco.model", "no-such-robot.xml", "Error opening file"],
    ),
    (
        "mujoco-invalid-model",
        GOOD + "mujoco: {model: mujoco-invalid-model.yaml}\n",
        ["mujoco.model", "a valid MJCF model", "XML"],
    ),
]


@pytest.mark.parametrize("case_id, text, fragments", BAD, ids=[b[0] for b in BAD])
def test_bad_scenarios_exit_2_and_name_the_field(tmp_path, capsys, case_id, text, fragments):
    path = tmp_path / f"{case_id}.yaml"
    path.write_text(text)
    out = tmp_path / "out"
    mode = "mujoco" if case_id.startswith("mujoco-") else "sampled"
    code = main(["run", str(path), "--mode", mode, "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    assert str(path) in err
    for frag in fragments:
        assert frag in err, err
    assert "Traceback" not in err
    assert len(err.strip().splitlines()) == 1, err  # one message, one line
    assert not out.exists() and not list(tmp_path.glob(".out*"))
    assert main(["validate", str(path)]) == 2


def test_missing_file_and_directory(tmp_path, capsys):
    assert main(["validate", str(tmp_path / "nope.yaml")]) == 2
    assert "no such file" in capsys.readouterr().err
    assert main(["validate", str(tmp_path)]) == 2  # a folder with no scenarios
    assert "found none" in capsys.readouterr().err


FILE_MISTAKES = {  # how to make the file, the message after "FILE: "
    "no such file": (lambda p: None, "no such file"),
    "a folder": (lambda p: p.mkdir(), "is a directory, not a file"),
    "not UTF-8": (
        lambda p: p.write_bytes("name: caf\xe9\n".encode("latin-1")),
        "expected UTF-8 text, got invalid continuation byte",
    ),
    "too large": (
        lambda p: p.write_text("# " + "x" * MAX_FILE_BYTES + "\n"),
        f"expected at most {MAX_FILE_BYTES} bytes, got {MAX_FILE_BYTES + 3}",
    ),
}


@pytest.mark.parametrize("case", sorted(FILE_MISTAKES))
def test_a_sweep_file_is_read_as_a_scenario_file_is(tmp_path, case):
    """One set of file checks: a sweep file's mistakes read exactly as a scenario file's."""
    make, says = FILE_MISTAKES[case]
    path = tmp_path / "file.yaml"
    make(path)
    with pytest.raises(ScenarioError) as as_scenario:
        load_scenario(path)
    with pytest.raises(SweepError) as as_sweep:
        load_sweep(path)
    assert str(as_scenario.value) == str(as_sweep.value) == f"{path}: {says}"


def test_field_errors_carry_line_and_column(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(_replace("radius: 1.0", "radius: 0.0"))
    with pytest.raises(ScenarioError) as e:
        load_scenario(path)
    line = next(i for i, s in enumerate(path.read_text().splitlines(), 1) if "radius" in s)
    assert f"(line {line}, column 11)" in str(e.value)


def test_unproven_gains_allowed_with_a_warning(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(_replace("k2: 2.0", "k2: 0.3") + "allow_unproven_gains: true\n")
    s = load_scenario(path)
    assert s.warnings and "k2 > 2 k1" in s.warnings[0]
    summary = run_scenario(s, ["sampled"]).summary
    assert summary["warnings"] == list(s.warnings)


# scenarios/diverging/ holds scenarios built to diverge (tests/test_reliability.py runs them)
CONVERGING = [p for p in SCENARIOS if p.parent.name != "diverging"]


@pytest.mark.parametrize("path", CONVERGING, ids=lambda p: p.stem)
def test_every_bundled_scenario_validates_and_runs(path):
    """Short (≤ 2 s) runs of every bundled scenario in the kinematic modes: finite, ok."""
    import math
    import re

    s = load_scenario(path)
    assert not s.warnings
    s.check_mujoco()  # what its own modes need (model, timestep) is there too
    if s.spec.duration > 2.0:
        s = Scenario.from_text(re.sub(r"^duration: .*$", "duration: 2.0", s.text, flags=re.M), path)
    short = s
    summary = run_scenario(short, ["ideal", "sampled"]).summary
    for mode in ("ideal", "sampled"):
        m = summary["modes"][mode]
        assert m["status"] == "ok"
        assert m["end_time"] == pytest.approx(short.spec.duration)
        assert math.isfinite(m["final_position_error"])
    json.dumps(summary, allow_nan=False)


def test_cli_run_writes_summary(tmp_path, capsys):
    out = tmp_path / "run"
    assert (
        main(["run", str(PAPER["fig3-line-practical"]), "--mode", "sampled", "--out", str(out)])
        == 0
    )
    summary = json.loads((out / "summary.json").read_text())
    assert summary["scenario"]["name"] == "paper-fig3-line-practical"
    m = summary["modes"]["sampled"]
    for key in (
        "status",
        "end_time",
        "final_pose",
        "final_chained_error",
        "final_position_error",
        "final_heading_error",
        "lyapunov",
        "peaking_onset",
        "max_control_deviation",
        "max_oscillator_rate",
        "wall_time",
    ):
        assert key in m
    assert "sampled" in capsys.readouterr().out
    # an existing folder is kept without --force, replaced with it
    assert (
        main(["run", str(PAPER["fig3-line-practical"]), "--mode", "sampled", "--out", str(out)])
        == 2
    )
    assert (
        main(
            [
                "run",
                str(PAPER["fig3-line-practical"]),
                "--mode",
                "sampled",
                "--out",
                str(out),
                "--force",
            ]
        )
        == 0
    )


def test_schema_is_json_schema(capsys):
    assert main(["schema"]) == 0
    schema = json.loads(capsys.readouterr().out)
    assert schema["additionalProperties"] is False
    assert {"name", "duration", "control_rate", "robot", "reference", "controller"} <= set(
        schema["required"]
    )
    assert schema == json.loads(json.dumps(scenario_json_schema()))
