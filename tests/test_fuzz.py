"""Fuzzing the scenario loader: random YAML and random mutations of the bundled
scenarios end in a valid `Scenario` or a `ScenarioError` naming the file, never another
exception. Bounded: 200 examples per property, no deadline, well under 30 s in all."""

from __future__ import annotations

import copy
import math
import os

import pytest
import yaml
from conftest import ROOT, SCENARIOS
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mjchain.scenario import Scenario
from mjchain.yamlsafe import ScenarioError

LABEL = "fuzz.yaml"
BUNDLED = [p.read_text() for p in SCENARIOS]
DOCS = [yaml.safe_load(t) for t in BUNDLED]
FUZZ = settings(
    max_examples=200,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)

scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(10**30), max_value=10**30),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=20),
    st.sampled_from(
        [
            "ideal",
            "mujoco",
            "line",
            "circle",
            "point",
            "practical",
            "k_exponential",
            "exponential",
            "1e400",
            "-0.0",
            "nan",
            "0",
            "0x10",
            "~",
            "yes",
            "no",
        ]
    ),
)
KEYS = st.one_of(
    st.text(max_size=12),
    st.sampled_from(
        [
            "name",
            "duration",
            "control_rate",
            "modes",
            "seed",
            "robot",
            "reference",
            "controller",
            "analysis",
            "ideal",
            "mujoco",
            "kind",
            "start",
            "x",
            "y",
            "theta",
            "k1",
            "k2",
            "k3",
            "k4",
            "delta",
            "epsilon",
            "x2d0",
            "speed",
            "radius",
            "timestep",
            "diverge_error",
        ]
    ),
)
trees = st.recursive(
    scalars,
    lambda kids: st.one_of(st.lists(kids, max_size=5), st.dictionaries(KEYS, kids, max_size=6)),
    max_leaves=30,
)


def outcome(text: str) -> Scenario | ScenarioError:
    """Load ``text``; only a `ScenarioError` may come out, and it must name the file."""
    try:
        s = Scenario.from_text(text, LABEL)
    except ScenarioError as exc:
        msg = str(exc)
        assert msg.startswith(f"{LABEL}: ") and "Traceback" not in msg, msg
        return exc
    assert s.n_ticks >= 1 and math.isfinite(s.spec.duration) and math.isfinite(s.dt)
    return s


@pytest.mark.slow
@FUZZ
@given(trees)
def test_random_yaml_structures(tree):
    outcome(yaml.safe_dump(tree, allow_unicode=True))


@FUZZ
@given(st.text(max_size=300))
def test_random_text(text):
    outcome(text)


def _paths(node, prefix=()):
    """Every key path into a nested document (mappings and lists)."""
    items = (
        node.items()
        if isinstance(node, dict)
        else enumerate(node)
        if isinstance(node, list)
        else ()
    )
    for k, v in items:
        yield (*prefix, k)
        yield from _paths(v, (*prefix, k))


def _mutate(doc, data) -> dict:
    doc = copy.deepcopy(doc)
    for _ in range(data.draw(st.integers(1, 4), label="mutations")):
        paths = list(_paths(doc))
        path = data.draw(st.sampled_from(paths), label="path")
        parent = doc
        for k in path[:-1]:
            parent = parent[k]
        key = path[-1]
        action = data.draw(st.sampled_from(["delete", "replace", "perturb", "add", "retype"]))
        if action == "delete":
            del parent[key]
        elif action == "replace":
            parent[key] = data.draw(trees, label="value")
        elif (
            action == "perturb"
            and isinstance(parent[key], (int, float))
            and not isinstance(parent[key], bool)
        ):
            parent[key] = data.draw(
                st.sampled_from(
                    [
                        0,
                        0.0,
                        -1.0,
                        1e-300,
                        1e300,
                        math.nan,
                        math.inf,
                        -math.inf,
                        10**20,
                        parent[key] * -1,
                        parent[key] * 1e6,
                        parent[key] + 1e-9,
                    ]
                ),
                label="number",
            )
        elif action == "add" and isinstance(parent, dict):
            parent[data.draw(KEYS, label="key")] = data.draw(scalars, label="value")
        elif action == "retype":
            parent[key] = data.draw(
                st.sampled_from([str(parent[key]), [parent[key]], {"v": parent[key]}, None]),
                label="type",
            )
        if not doc:
            break
    return doc


@pytest.mark.slow
@FUZZ
@given(st.data())
def test_mutations_of_the_bundled_scenarios(data):
    doc = _mutate(data.draw(st.sampled_from(DOCS), label="scenario"), data)
    outcome(yaml.safe_dump(doc, allow_unicode=True))


@pytest.mark.slow
@FUZZ
@given(st.data())
def test_text_edits_of_the_bundled_scenarios(data):
    """Characters inserted, deleted or replaced in the file's text (YAML syntax errors)."""
    text = data.draw(st.sampled_from(BUNDLED), label="scenario")
    for _ in range(data.draw(st.integers(1, 3), label="edits")):
        i = data.draw(st.integers(0, len(text)), label="at")
        j = data.draw(st.integers(i, min(len(text), i + 8)), label="to")
        text = (
            text[:i]
            + data.draw(
                st.sampled_from(
                    [
                        "",
                        ":",
                        " ",
                        "\n",
                        "[",
                        "{",
                        "&a",
                        "*a",
                        "!!python/none ",
                        "- ",
                        "\t",
                        "'",
                        "9e999",
                        ".nan",
                        "#",
                    ]
                ),
                label="insert",
            )
            + text[j:]
        )
    outcome(text)


VALID_MODELS = ("diffdrive", "relative")  # a bundled name; a path relative to the scenario file


@pytest.mark.parametrize(
    "value", [*VALID_MODELS, "models/diffdrive.xml", "nope.xml", "", ".", "scenarios"]
)
def test_model_paths_are_checked_as_scenario_errors(value):
    """What `check_mujoco` meets (missing, a folder, a path relative to the checkout rather than
    to the scenario file) is a ScenarioError; a bundled name or a path relative to the scenario
    file loads."""
    if value == "relative":
        value = os.path.relpath(ROOT / "models" / "diffdrive.xml", SCENARIOS[0].parent)
    text = BUNDLED[0] + f"mujoco: {{model: '{value}'}}\n"
    s = Scenario.from_text(text, SCENARIOS[0])
    if value == "diffdrive" or value.endswith("../models/diffdrive.xml"):
        s.check_mujoco(("mujoco",))
        return
    with pytest.raises(ScenarioError, match=r"mujoco\.model"):
        s.check_mujoco(("mujoco",))
