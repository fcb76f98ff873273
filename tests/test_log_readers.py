"""Third-party readers accept every run log: the python `mcap` reader and `@mcap/core` (node).

The @mcap/core check needs node and the readers of ``tests/node`` (``npm ci --prefix
tests/node``, which ``.ci/run`` does); without them it is skipped, and says so in the summary,
except in CI (``CI`` set), where it fails.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess

import pytest
from conftest import ROOT, variant
from mcap.reader import make_reader

from mjchain import log as mlog
from mjchain.log import LOG_NAME, read_run
from mjchain.runner import execute

NODE_DIR = ROOT / "tests" / "node"
MODES = ("ideal", "sampled", "mujoco")


@pytest.fixture(scope="module")
def logged(tmp_path_factory):
    """A 3 s run in every mode (the mujoco one has the wheel channels, a boolean among them)."""
    out = tmp_path_factory.mktemp("readers") / "run"
    execute(variant("fig2-circle-kexp", duration=3.0), MODES, out)
    return out / LOG_NAME


def python_reading(path):
    """What the python `mcap` reader sees: per topic its count, schema, channel metadata and
    the sha256 of its messages' data in log-time order; the metadata records' keys."""
    counts, digests, topics = {}, {}, {}
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        header = reader.get_header()
        for schema, channel, message in reader.iter_messages(log_time_order=True):
            t = channel.topic
            counts[t] = counts.get(t, 0) + 1
            digests.setdefault(t, hashlib.sha256()).update(message.data)
            topics[t] = {
                "schema": schema.name,
                "encoding": schema.encoding,
                "messageEncoding": channel.message_encoding,
                "metadata": dict(channel.metadata),
            }
        metadata = {m.name: sorted(m.metadata) for m in reader.iter_metadata()}
    return header, counts, {t: h.hexdigest() for t, h in digests.items()}, topics, metadata


def test_the_python_mcap_reader_reads_every_message_with_its_crcs(logged):
    header, counts, _, topics, metadata = python_reading(logged)
    assert header.profile == mlog.PROFILE
    assert set(counts) == {f"/{m}/{k}" for m in MODES for k in ("tick", "tf", "paths")}
    for m in MODES:
        assert counts[f"/{m}/tick"] == 301 and counts[f"/{m}/tf"] == 101
        assert topics[f"/{m}/tick"]["schema"] == "mjchain.Tick"
        assert topics[f"/{m}/tick"]["metadata"]["mode"] == m
    assert list(metadata) == [
        "mjchain.run",
        *(f"mjchain.mode.{m}" for m in MODES),
        "mjchain.summary",
    ]
    run = read_run(logged)
    assert run.complete and [run.modes[m].n for m in MODES] == [301] * 3


def test_mcap_core_reads_what_the_python_reader_reads(logged):
    """@mcap/core's indexed reader gives the same topics, schemas, channel metadata, message
    counts and message bytes (sha256 per topic) and metadata records; its stream reader reads
    every record with CRCs validated, to the end."""
    node = shutil.which("node")
    if node is None or not (NODE_DIR / "node_modules" / "@mcap" / "core").is_dir():
        what = "needs node and `npm ci --prefix tests/node` (.ci/run does it)"
        if os.environ.get("CI"):
            pytest.fail(f"@mcap/core: the reader check must run in CI: {what}")
        pytest.skip(f"@mcap/core NOT CHECKED: {what}")
    done = subprocess.run(
        [node, str(NODE_DIR / "read_mcap.mjs"), str(logged)],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    got = json.loads(done.stdout)
    header, counts, digests, topics, metadata = python_reading(logged)
    assert got["profile"] == header.profile == "mjchain"
    assert got["library"] == header.library
    assert got["topics"] == topics
    assert got["counts"] == counts and got["messages"] == got["statistics"] == sum(counts.values())
    assert got["digests"] == digests
    assert {k: sorted(v) for k, v in got["metadata"].items()} == metadata
    assert got["firstTick"] == {"topic": "/ideal/tick", "logTime": "0", "t": 0}
    assert got["done"] is True and got["records"] > sum(counts.values())
    assert got["dataSectionCrc"] != 0
