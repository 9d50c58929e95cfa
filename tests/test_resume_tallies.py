"""``sweep --resume`` answers for the whole grid: a run continued from its state reports the
failed points and the failed requirements of the points before the interruption too.

Used to: the state kept the verdict counts only, so the failure tally and the requirement
tally counted the points of the last run alone.  A sweep whose failing points all lay before
the interruption, once resumed, printed no failure line and exited 0: input failures went
unreported, a numerical failure exited 0 instead of 3, and ``--fail-on requirement`` exited
0 instead of 1 (a CI gate passed a design that fails).  The interruptions are the in-process
ones of test_hostile_resume (the engine raises the ``Interrupted`` a SIGTERM would).
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from test_hostile_resume import interrupt_after, side_files
from test_sweep import fail_at_speed
from vehstab.cli.app import app

ROOT = Path(__file__).resolve().parent.parent
TRIAXIAL = str(ROOT / "configs" / "triaxial_intermediate.yaml")
REMUS = str(ROOT / "configs" / "remus100.yaml")
AUTOPILOT = ROOT / "configs" / "remus100_autopilot.yaml"
REQUIREMENTS = ("  requirements:\n    all: {gain_margin_db: 6, phase_margin_deg: 45, disk_alpha: 1.5, "
                "min_decay_rate: 0.005}\n    rudder: {delay_margin_s: 0.15}\nequilibria:")
runner = CliRunner()
# cg_offset = 0.1 is no vehicle with inertia: uniform ((m l)^2 >= I1 m2): the first chunk's
# two points fail for their inputs, the next chunk's are fine.
INPUTS = (REMUS, "-e", "cruise-1.0", "--grid", "cg_offset=0.1,0.02", "--grid", "speed=0.5,1", "--chunk-size", "2")


def sweep(out: Path, *args: str):
    return runner.invoke(app, ["sweep", *args, "-o", str(out)])


def requirement_config(tmp_path: Path) -> str:
    """The autopilot with docs/autopilot.md's requirements: they fail at 0.5 m/s, pass at 1 m/s."""
    config = tmp_path / "req.yaml"
    config.write_text(AUTOPILOT.read_text().replace("equilibria:", REQUIREMENTS, 1))
    return str(config)


def failure_lines(stderr: str) -> list[str]:
    """The stderr lines but the summary and the resuming note."""
    return [line for line in stderr.splitlines() if not line.startswith(("vehstab: swept", "vehstab: resuming"))]


def verdicts(stderr: str) -> str:
    """The summary's verdict counts (not its timing or its output)."""
    (summary,) = [line for line in stderr.splitlines() if line.startswith("vehstab: swept")]
    return summary.split(" engine): ", 1)[1].split("; wrote", 1)[0]


def interrupted(out: Path, monkeypatch: pytest.MonkeyPatch, chunks: int, *args: str) -> None:
    with monkeypatch.context() as m:
        interrupt_after(m, chunks)
        res = sweep(out, *args, "--resume")
    assert res.exit_code == 143, res.output


def assert_same_answer(reference, resumed, reference_rows: Path, rows: Path) -> None:
    assert resumed.exit_code == reference.exit_code, resumed.output
    assert failure_lines(resumed.stderr) == failure_lines(reference.stderr)
    assert verdicts(resumed.stderr) == verdicts(reference.stderr)
    assert rows.read_bytes() == reference_rows.read_bytes()
    assert not any(p.exists() for p in side_files(rows))


def _case(name: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> tuple[tuple[str, ...], int, str]:
    """The sweep's arguments, the uninterrupted run's exit code and the start of its last
    stderr line (the failures, or the summary when only --fail-on speaks)."""
    if name == "inputs":
        return INPUTS, 0, ("vehstab: 2 of 4 points failed: non-physical: kinetic energy not positive definite at 2 "
                           "points, first at cg_offset=0.1, speed=0.5: (m l)^2 >= I1 m2")
    if name == "numerical":
        fail_at_speed(monkeypatch, 0.7)
        return ((TRIAXIAL, "-e", "sway-slow", "--grid", "speed=0.7,0.1,0.4,1.0", "--chunk-size", "2"), 3,
                "vehstab: numerical failure: 1 of 4 points failed: computation failed at 1 point, first at "
                "speed=0.7: LinAlgError: eigenvalues did not converge; every output was written")
    return ((requirement_config(tmp_path), "-e", "cruise-1.0", "--grid", "speed=0.5,1.0", "--chunk-size", "1",
             "--fail-on", "requirement"), 1, "vehstab: swept 2 points")


@pytest.mark.parametrize("case", ["inputs", "numerical", "requirement"])
def test_a_resumed_run_reports_the_failures_before_the_interruption(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                                   case: str) -> None:
    """Every failing point (or failed requirement) lies in the first chunk; the run stops
    after it and is resumed: the failure line, the summary and the exit code are the
    uninterrupted run's (old code: no failure line and exit 0 in all three)."""
    args, code, last = _case(case, tmp_path, monkeypatch)
    reference_rows = tmp_path / "reference.csv"
    reference = sweep(reference_rows, *args)
    assert reference.exit_code == code, reference.output
    assert reference.stderr.splitlines()[-1].startswith(last), reference.stderr
    rows = tmp_path / "rows.csv"
    interrupted(rows, monkeypatch, 1, *args)
    state = json.loads(side_files(rows)[1].read_text())
    resumed = sweep(rows, *args, "--resume")
    assert "resuming" in resumed.stderr and "before it" in resumed.stderr
    assert_same_answer(reference, resumed, reference_rows, rows)
    assert (state["failures"]["points"], state["requirements_failed"]) == {
        "inputs": (2, 0), "numerical": (1, 0), "requirement": (0, 1)}[case]


def test_failures_on_both_sides_of_two_interruptions_add_up(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Failing points in the first and the last chunk; the run is stopped after the first
    chunk, resumed and stopped again after the second (its state must carry the restored
    tally), then resumed to the end: 4 of 6 points failed, the first of them at point 0."""
    args = (REMUS, "-e", "cruise-1.0", "--grid", "cg_offset=0.1,0.02,0.095", "--grid", "speed=0.5,1",
            "--chunk-size", "2")
    reference_rows = tmp_path / "reference.jsonl"
    reference = sweep(reference_rows, *args)
    assert reference.exit_code == 0 and "4 of 6 points failed" in reference.stderr, reference.output
    rows = tmp_path / "rows.jsonl"
    interrupted(rows, monkeypatch, 1, *args)
    interrupted(rows, monkeypatch, 1, *args, "-q")
    state = json.loads(side_files(rows)[1].read_text())
    resumed = sweep(rows, *args, "--resume")
    assert_same_answer(reference, resumed, reference_rows, rows)
    assert failure_lines(resumed.stderr)[0].startswith(
        "vehstab: 4 of 6 points failed: non-physical: kinetic energy not positive definite at 4 points, first at "
        "cg_offset=0.1, speed=0.5")
    assert state["points"] == 4 and state["failures"]["points"] == 2
    assert [(k["count"], k["first"], k["numerical"]) for k in state["failures"]["kinds"]] == [(2, 0, False)]


INPUT_LABEL = "non-physical: kinetic energy not positive definite"
DAMAGED = "--resume: the state of the interrupted run {state!r} is damaged: "


def _kind(**change) -> dict:
    return {"failures": {"points": 2, "kinds": [{"label": INPUT_LABEL, "numerical": False, "count": 2, "first": 0,
                                                  "message": "non-physical", **change}]}}


FIELD_EDITS = {                          # edit -> what the refusal says is wrong
    "no failures": ({"failures": None}, "it has no 'failures'"),
    "no requirements_failed": ({"requirements_failed": None}, "it has no 'requirements_failed'"),
    "requirements_failed -1": ({"requirements_failed": -1},
                               "'requirements_failed' must be a whole number from 0 to 2 (got -1)"),
    "requirements_failed above points": ({"requirements_failed": 3},
                                         "'requirements_failed' must be a whole number from 0 to 2 (got 3)"),
    "requirements_failed true": ({"requirements_failed": True},
                                 "'requirements_failed' must be a whole number from 0 to 2 (got True)"),
    "failures a list": ({"failures": [2]},
                        "'failures' must hold the failed 'points' and the list of their 'kinds' (got [2])"),
    "failed points above points": ({"failures": {"points": 3, "kinds": []}},
                                   "'failures' 'points' must be a whole number from 0 to the 2 points done (got 3)"),
    "failed points 1.5": ({"failures": {"points": 1.5, "kinds": []}},
                          "'failures' 'points' must be a whole number from 0 to the 2 points done (got 1.5)"),
    "failed points, no kinds": ({"failures": {"points": 2, "kinds": []}},
                                "'failures' counts 2 failed points, more than its kinds hold (0)"),
    "kind without first": ({"failures": {"points": 2, "kinds": [{"label": INPUT_LABEL, "numerical": False,
                                                                 "count": 2, "message": ""}]}},
                           "each of the 'failures' 'kinds' must hold 'label', 'numerical', 'count', 'first', "
                           "'message' (got {'label': '" + INPUT_LABEL + "', 'numerical': False, 'count': 2, "
                           "'message': ''})"),
    "unknown label": (_kind(label="wobbly"), "'failures' has a label 'wobbly' this run does not have"),
    "layer of another run": (_kind(label="the closed_loop layer's computation failed"),
                             "'failures' has a label \"the closed_loop layer's computation failed\" this run does "
                             "not have"),
    "label twice": ({"failures": {"points": 2, "kinds": [_kind()["failures"]["kinds"][0]] * 2}},
                    f"'failures' has the label {INPUT_LABEL!r} twice"),
    "input failure made numerical": (_kind(numerical=True),
                                     f"'failures' of {INPUT_LABEL!r}: 'numerical' must be false (got True)"),
    "numerical flag a number": (_kind(numerical=0), f"'failures' of {INPUT_LABEL!r}: 'numerical' must be false "
                                                    "(got 0)"),
    "count 0": (_kind(count=0), f"'failures' of {INPUT_LABEL!r}: 'count' must be a whole number from 1 to the 2 "
                                "failed points (got 0)"),
    "count above failed points": (_kind(count=3), f"'failures' of {INPUT_LABEL!r}: 'count' must be a whole number "
                                                  "from 1 to the 2 failed points (got 3)"),
    "first beyond the points done": (_kind(first=2), f"'failures' of {INPUT_LABEL!r}: 'first' must be the index of "
                                                     "one of the 2 points done (got 2)"),
    "first -1": (_kind(first=-1), f"'failures' of {INPUT_LABEL!r}: 'first' must be the index of one of the 2 "
                                  "points done (got -1)"),
    "message null": (_kind(message=None), f"'failures' of {INPUT_LABEL!r}: 'message' must be a string (got None)"),
}


def refused_resume(out: Path, monkeypatch: pytest.MonkeyPatch, edit) -> tuple[Path, list[str]]:
    """Interrupt the input-failure sweep after its first chunk, ``edit`` its state (a JSON
    document, in place), resume: refused with exit 2 and nothing touched.  The state's path
    and the stderr lines."""
    interrupted(out, monkeypatch, 1, *INPUTS)
    partial, state = side_files(out)
    document = json.loads(state.read_text())
    edit(document)
    state.write_text(json.dumps(document))
    rows, saved = partial.read_bytes(), state.read_text()
    res = sweep(out, *INPUTS, "--resume")
    assert res.exit_code == 2, res.output
    assert partial.read_bytes() == rows and state.read_text() == saved and not out.exists()
    return state, res.stderr.splitlines()


@pytest.mark.parametrize("edit", list(FIELD_EDITS))
def test_a_damaged_tally_is_refused(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, edit: str) -> None:
    """The new fields are checked as the counts are: one line, exit 2, nothing touched."""
    changes, expected = FIELD_EDITS[edit]

    def edit_state(document: dict) -> None:
        assert document["points"] == 2 and document["failures"]["kinds"][0]["label"] == INPUT_LABEL
        for key, value in changes.items():
            if value is None:
                del document[key]
            else:
                document[key] = value

    out = tmp_path / "rows.csv"
    state, stderr = refused_resume(out, monkeypatch, edit_state)
    assert stderr == [
        f"vehstab: error: {DAMAGED.format(state=str(state))}{expected}, so the run cannot be continued; expected "
        "the state vehstab wrote, or run without --resume to start over"]


def test_a_state_of_an_older_vehstab_is_refused(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A version-3 state (vehstab before the tallies were kept) cannot say which points
    failed, so it is refused (exit 2, nothing touched; old code resumed it and forgot the
    two failed points); a run without --resume starts over and clears it."""
    def older(document: dict) -> None:
        for key in ("failures", "requirements_failed"):
            document.pop(key, None)
        document["state_version"] = 3

    out = tmp_path / "rows.csv"
    state, stderr = refused_resume(out, monkeypatch, older)
    assert stderr == [
        f"vehstab: error: --resume: {str(state)!r} is the state of a run by an older vehstab (state version 3, "
        "which does not keep the failed points; this vehstab reads version 4), so the run cannot be continued; "
        "run without --resume to start over"]
    res = sweep(out, *INPUTS)
    assert res.exit_code == 0 and "2 of 4 points failed" in res.stderr, res.output
    assert sorted(p.name for p in tmp_path.iterdir()) == [out.name]
