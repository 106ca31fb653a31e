"""``swarm run`` on a terminal (a pseudo-terminal here): one updating line, then where the report and the
recording went, after Ctrl-C too; on a pipe, the plain lines of old."""

import json
import re
import subprocess

import pytest

from tests.support.procs import ROOT, SWARM
from tests.support.pty_run import PtyRun

THREE = str(ROOT / "tests" / "scenarios" / "three.toml")
FRAME = re.compile(r"\r\x1b\[Ktick (\d+)/200 · caught (\d)/3 · collisions: \d+ obstacle, \d+ robot–robot · ")
# realtime at 20 ms a tick: the three robots take about a second, several frames
PACED = ["--mode", "realtime", "--tick-period", "0.02"]


def frames(text: str) -> list[int]:
    return [int(m.group(1)) for m in FRAME.finditer(text)]


@pytest.mark.parametrize("tls", [[], ["--tls"]], ids=["tcp", "tls"])
def test_one_updating_line_then_where_the_report_and_recording_went(tmp_path, tls):
    report, recording = tmp_path / "run.json", tmp_path / "run.rrd"
    run = PtyRun(["run", THREE, *PACED, "--report", str(report), "--record", str(recording), *tls])
    try:
        assert run.wait(timeout=60) == 0
    finally:
        run.close()
    text = run.text()
    ticks = frames(text)
    assert len(set(ticks)) >= 3 and ticks == sorted(ticks), text
    assert "[world] tick " not in text  # the world's 5 s progress lines give way to the line
    tail = text.rsplit("run run-", 1)[1].splitlines()
    assert f"report: {report}" in tail and any(line.startswith(f"recording: {recording} ") for line in tail)
    assert "\r\x1b[K" not in "".join(tail)  # the report is plain lines under the last frame
    assert json.loads(report.read_text())["outcome"] == "caught"


def test_after_ctrl_c_the_report_says_interrupted_and_the_paths_are_printed(tmp_path):
    report, recording = tmp_path / "run.json", tmp_path / "run.rrd"
    slow = ["--mode", "realtime", "--tick-period", "0.1"]
    run = PtyRun(["run", THREE, *slow, "--report", str(report), "--record", str(recording)])
    try:
        assert run.read_until(lambda out: any(t >= 3 for t in frames(out.decode(errors="replace"))), timeout=60)
        run.interrupt()
        assert run.wait(timeout=60) == 130
    finally:
        run.close()
    text = run.text()
    assert "[run] SIGINT: stopping the world" in text
    assert f"report: {report}" in text and f"recording: {recording} " in text
    data = json.loads(report.read_text())
    assert data["outcome"] == "interrupted" and 3 <= data["ticks"] < 40
    assert recording.stat().st_size > 0


def test_on_a_pipe_no_carriage_returns(tmp_path):
    report = tmp_path / "run.json"
    done = subprocess.run(
        SWARM + ["run", THREE, "--insecure", "--report", str(report)],
        cwd=ROOT,
        stdin=subprocess.DEVNULL,
        capture_output=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert b"\r" not in done.stdout + done.stderr
    assert f"report: {report}".encode() in done.stdout
