"""Fault injection, foreign files: a log of another program with mjchain's metadata names
(fields missing, tick counts that disagree, no scenario, text where numbers go), a
``summary.json`` nested deeper than a parser goes or of another shape, a scenario's absurd
noise. Each is one line naming the file (exit 2), in every command that reads it. Recorded in
the table of docs/faults.md with the cases of tests/test_faults.py."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap.writer import Writer
from test_faults import RECORD, Case, cli, table, text_of

import mjchain
from mjchain.errors import MjchainError

FAMILY = "foreign logs and summaries"


@pytest.fixture(scope="module", autouse=True)
def _write_table():
    yield
    where = os.environ.get("MJCHAIN_FAULT_TABLE")
    if where and RECORD:
        Path(where).write_text(table())


def rewrite(src: Path, dst: Path, meta=None, channel=None, message=None) -> Path:
    """``src``'s records written to ``dst`` by another program (mcap's own Writer), with
    ``meta(name, fields)``, ``channel(topic, fields)``, ``message(topic, data)`` applied."""
    with open(src, "rb") as f:
        r = make_reader(f)
        summary = r.get_summary()
        metas = list(r.iter_metadata())
        msgs = list(r.iter_messages())
    with open(dst, "wb") as out:
        w = Writer(out)
        w.start(profile="", library="another program")
        sid = {i: w.register_schema(s.name, s.encoding, s.data) for i, s in summary.schemas.items()}
        cid = {}
        for i, c in summary.channels.items():
            md = channel(c.topic, dict(c.metadata)) if channel else dict(c.metadata)
            cid[i] = w.register_channel(c.topic, c.message_encoding, sid[c.schema_id], md)
        for m in metas:
            w.add_metadata(m.name, meta(m.name, dict(m.metadata)) if meta else dict(m.metadata))
        for _, ch, msg in msgs:
            data = message(ch.topic, msg.data) if message else msg.data
            if data is not None:
                w.add_message(cid[ch.id], msg.log_time, data, msg.publish_time)
        w.finish()
    return dst


def _run_field(key, value):
    def f(name, md):
        if name == "mjchain.run":
            md.pop(key, None) if value is None else md.update({key: value})
        return md

    return f


def _modes(change):
    return lambda name, md: change(md) if name.startswith("mjchain.mode.") else md


def _ticks(change):
    return lambda topic, x: change(x) if topic.endswith("/tick") else x


FOREIGN = {
    # name: (what is changed, what the one line says)
    "no scenario": (dict(meta=_run_field("scenario_text", None)), "scenario_text"),
    "scenario not one": (
        dict(meta=_run_field("scenario_text", "::: {")),
        "its scenario does not load",
    ),
    "seed not JSON": (dict(meta=_run_field("seed", "{")), "mjchain.run: Expecting"),
    "mode record without end_time": (
        dict(meta=_modes(lambda md: {"status": "ok"})),
        "expected end_time a number of seconds, got None",
    ),
    "end_time text": (
        dict(meta=_modes(lambda md: {**md, "end_time": '"soon"'})),
        "expected end_time a number of seconds, got 'soon'",
    ),
    "tick count wrong": (
        dict(meta=_modes(lambda md: {**md, "ticks": "999"})),
        "its record says 999 ticks, the log holds 31",
    ),
    "no ticks": (dict(message=_ticks(lambda d: None)), "the log holds 0"),
    "tick channel without mode": (
        dict(channel=_ticks(lambda md: {k: v for k, v in md.items() if k != "mode"})),
        "'mode' missing",
    ),
    "channels not a list": (
        dict(channel=_ticks(lambda md: {**md, "channels": "7"})),
        "expected channels, a list of names, got 7",
    ),
    "tick without its groups": (
        dict(message=_ticks(lambda d: b'{"t": 0.0}')),
        "'robot' missing",
    ),
    "t not a number": (
        dict(message=_ticks(lambda d: d.replace(b'"t":', b'"t":"x","t0":', 1))),
        "could not convert string to float",
    ),
    "summary not JSON": (
        dict(meta=lambda n, md: {**md, "summary": "{{"} if n == "mjchain.summary" else md),
        "mjchain.summary: Expecting",
    ),
}


@pytest.fixture(scope="module")
def real(tmp_path_factory) -> Path:
    """A real run's log (sampled, 0.3 s: 31 ticks)."""
    folder = tmp_path_factory.mktemp("real")
    path = folder / "s.yaml"
    path.write_text(text_of("line-exp", 0.3))
    return mjchain.run(path, modes=["sampled"], log_dir=folder / "run").path / "run.mcap"


@pytest.mark.parametrize("case", sorted(FOREIGN))
def test_a_foreign_log_is_one_line_in_every_reader(case, real, tmp_path):
    change, says = FOREIGN[case]
    log = rewrite(real, tmp_path / "foreign.mcap", **change)
    for args in (("verify", log), ("render", log, "-o", tmp_path / "v.mp4")):
        r = cli(FAMILY, f"{args[0]}: {case}", *args)
        assert str(log) in r.err and says in r.err, (args[0], r.err)
    if case not in ("scenario not one",):  # (plot draws the stored summary and series)
        r = cli(FAMILY, f"plot: {case}", "plot", log, "-o", tmp_path / "f.png")
        assert str(log) in r.err and says in r.err, r.err
    try:
        mjchain.load_run(log)
    except MjchainError as exc:
        ok = str(log) in str(exc) and says in str(exc) and "\n" not in str(exc)
    except Exception as exc:  # a raw error: the case is a defect
        ok = False
        exc_text = f"{type(exc).__name__}: {exc}"
        RECORD.append(Case(FAMILY, f"load_run: {case}", False, True, False))
        raise AssertionError(exc_text) from exc
    else:
        ok = False
    RECORD.append(Case(FAMILY, f"load_run: {case}", ok, False, False))
    assert ok


# --------------------------------------------------------------------------- summaries


@pytest.fixture(scope="module")
def results(tmp_path_factory) -> Path:
    """A results folder of one run."""
    folder = tmp_path_factory.mktemp("results")
    path = folder / "s.yaml"
    path.write_text(text_of("line-exp", 0.3))
    mjchain.run(path, modes=["sampled"], log_dir=folder / "a" / "runs" / "line")
    return folder / "a"


def _deep(depth: int) -> str:
    return "[" * depth + "]" * depth


ODD = {
    # name: the summary's text, what the one line says
    "nested 100000 deep": (
        lambda t: t.replace('"modes": {', f'"deep": {_deep(100_000)}, "modes": {{', 1),
        "RecursionError",
    ),
    "nested 5000 deep": (
        lambda t: t.replace('"modes": {', f'"deep": {_deep(5000)}, "modes": {{', 1),
        "RecursionError",
    ),
    "a list": (lambda t: "[1, 2]", "expected a run summary"),
    "a string": (lambda t: '"x"', "expected a run summary"),
    "modes a number": (
        lambda t: json.dumps({**json.loads(t), "modes": 5}),
        "expected a run summary",
    ),
}


@pytest.mark.parametrize("case", sorted(ODD))
def test_an_odd_summary_is_one_line_in_diff_and_reproduce(case, results, tmp_path):
    change, says = ODD[case]
    b = tmp_path / "b"
    shutil.copytree(results, b)
    f = b / "runs" / "line" / "summary.json"
    f.write_text(change(f.read_text()))
    r = cli(FAMILY, f"diff: {case}", "diff", results, b)
    assert str(f) in r.err and says in r.err, r.err
    r = cli(FAMILY, f"reproduce --against: {case}", "reproduce", "--against", b, "--out",
            tmp_path / "rerun")  # fmt: skip
    assert str(f) in r.err, r.err
    # a file that is no JSON object (or too deep to read) is no summary: exit 2, one line
    # (mjchain.verify); a summary whose figures differ from the log's: exit 1
    r = cli(FAMILY, f"verify --summary: {case}", "verify", results / "runs" / "line",
            "--summary", f, code=1 if case == "modes a number" else 2)  # fmt: skip


@pytest.mark.parametrize(
    ("field", "value", "says"),
    [
        ("heading", "1.0e308", "mujoco.pose_noise.heading"),
        ("position", "1.0e308", "mujoco.pose_noise.position"),
    ],
)
def test_an_absurd_pose_noise_is_refused_at_load(field, value, says, tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(text_of("line-exp", 1.0) + f"mujoco:\n  pose_noise: {{{field}: {value}}}\n")
    r = cli(FAMILY, f"validate: pose_noise.{field} {value}", "validate", path)
    assert says in r.err and "1e+308" in r.err, r.err
    r = cli(FAMILY, f"run: pose_noise.{field} {value}", "run", path, "--out", tmp_path / "o")
    assert says in r.err and not (tmp_path / "o").exists()
