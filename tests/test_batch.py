"""`handgrasp batch`: records, resuming after kills, lost workers, bad input.

Every run here is tiny (two primitives and a broken mesh, 2 contact sets, 2 seeds, 60 steps);
the clean run of the module's fixture is the reference the interrupted runs must equal, key
for key and number for number (timings aside)."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from schemas import validate

from handgrasp.cli import main
from handgrasp.experiments.backends import dask_client
from handgrasp.experiments.batch import BatchSettings, discover_objects, grasp_key, run_batch
from handgrasp.experiments.batch.proposals_file import proposals_path
from handgrasp.experiments.batch.records import RecordLog, encode
from handgrasp.experiments.batch.settings import derived_seed
from handgrasp.util.validation import InputError

FINGERS = ("thumb", "index", "middle")
K, S, STEPS = 2, 2, 60
TIMING = ("wall_s", "search_s", "verify_s")


def make_objects(folder: Path) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "ball.json").write_text('{"shape": "sphere", "radius_m": 0.035}')
    (folder / "box.json").write_text('{"shape": "box", "size_m": [0.05, 0.05, 0.08]}')
    (folder / "broken.stl").write_text("solid broken\nendsolid broken\n")
    (folder / "notes.txt").write_text("not an object")
    return folder


def settings_for(folder: Path, **kw) -> BatchSettings:
    args = dict(objects=discover_objects([folder]), fingers=FINGERS, contacts_per_object=K,
                seeds=S, method="srv", noise=0.1, steps=STEPS)
    return BatchSettings(**{**args, **kw})


def cli_args(folder: Path, out: Path, *extra: str) -> list[str]:
    return ["batch", "--objects", str(folder), "--fingers", ",".join(FINGERS),
            "--contacts-per-object", str(K), "--seeds", str(S), "--steps", str(STEPS),
            "--method", "srv", "--noise", "0.1", "--out", str(out), "--quiet", *extra]


def records_of(out: Path) -> dict[str, dict]:
    """The records of a batch folder by key, timings dropped; every line parsed."""
    lines = (out / "grasps.jsonl").read_bytes().split(b"\n")
    assert lines[-1] == b"", "the file ends with a complete line"
    recs = [json.loads(line) for line in lines[:-1]]
    by_key = {r["key"]: {k: v for k, v in r.items() if k not in TIMING} for r in recs}
    assert len(by_key) == len(recs), "no key twice"
    return by_key


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    """An uninterrupted run in this process: its folder, settings and records."""
    root = tmp_path_factory.mktemp("batch")
    folder = make_objects(root / "objects")
    settings = settings_for(folder)
    report = run_batch(settings, root / "clean")
    return folder, settings, root / "clean", report, records_of(root / "clean")


# ---------------------------------------------------------------------------- records


def test_clean_run_records_every_grasp_once(clean):
    folder, settings, out, report, recs = clean
    expected = {grasp_key(o, k, s) for o in ("ball.json", "box.json", "broken.stl")
                for k in range(K) for s in range(S)}
    assert set(recs) == expected and report.complete and report.written == len(expected)
    for key, r in recs.items():
        assert r["method"] == "srv" and r["noise"] == 0.1 and r["package_version"]
        if r["object"] == "broken.stl":  # skipped with its reason; the others went on
            assert "verify" not in r and r["contacts"] is None
            assert r["error"].startswith("object: mesh file") and "broken.stl" in r["error"]
            continue
        assert "error" not in r, r.get("error")
        res, ver = r["result"], r["verify"]
        assert "history" not in res and res["seed"] == r["seed"]
        assert res["object"]["shape"] in ("sphere", "box")
        assert set(res["errors_m"]) == set(FINGERS) == set(r["contacts"]["contacts"])
        assert isinstance(ver["hold"]["passed"], bool) and len(ver["hold"]["directions"]) == 6
        assert ver["penetration_m"]["max"] >= 0 and "epsilon" in ver["quality"]
        # the seed derives from the run's seed and the key alone
        k, s = r["contact_set"], r["seed_index"]
        assert key == grasp_key(r["object"], k, s)
        assert r["seed"] == derived_seed(0, r["object"], "contacts", k, "seed", s)
    for line in (out / "grasps.jsonl").read_text().splitlines():  # timings too
        validate(json.loads(line), "record")
    for name in ("ball.json", "box.json", "broken.stl"):  # the failed object's too
        validate(json.loads(proposals_path(out, name).read_text()), "proposals")
    run_json = json.loads((out / "run.json").read_text())
    assert BatchSettings.from_json(run_json["settings"]) == settings
    assert (out / "summary.png").stat().st_size > 0
    md = (out / "summary.md").read_text()
    assert "`ball.json`" in md and "`broken.stl`" in md and "answers hold" in md
    assert "proposals held" in md
    # only contact sets that held in the proposer's screening are searched
    for r in recs.values():
        if r["contacts"] is not None:
            assert r["contacts"]["quality"]["reference_holds"] is True


def test_summary_counts_match_the_records(clean):
    _, _, out, report, recs = clean
    rows = {row["object"]: row for row in report.summary["objects"]}
    for name, row in rows.items():
        mine = [r for r in recs.values() if r["object"] == name]
        verified = [r for r in mine if "verify" in r]
        assert row["grasps"] == len(mine) and row["verified"] == len(verified)
        assert row["held"] == sum(r["verify"]["hold"]["passed"] for r in verified)
        if verified:
            pen = np.median([r["verify"]["penetration_m"]["max"] for r in verified]) * 1e3
            assert row["penetration_median_mm"] == pytest.approx(pen)
    assert rows["broken.stl"]["failed"] == K * S and rows["broken.stl"]["hold_rate"] is None
    for name in ("ball.json", "box.json"):
        props = json.loads(proposals_path(out, name).read_text())
        assert rows[name]["proposals_tested"] == props["screened"]["tested"] > 0
        assert rows[name]["proposals_held"] == props["screened"]["held"] >= K


def test_rerun_does_nothing_and_a_lost_seed_is_redone_exactly(clean, tmp_path):
    folder, settings, out, _, recs = clean
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    assert run_batch(settings, copy).written == 0
    # drop one seed of a contact set (what a write cut short by a crash could leave): the
    # contact set is searched again in its whole batch, and only that seed is written
    lines = (copy / "grasps.jsonl").read_text().splitlines(keepends=True)
    gone = grasp_key("ball.json", 1, 0)
    (copy / "grasps.jsonl").write_text("".join(ln for ln in lines if gone not in ln))
    report = run_batch(settings, copy)
    assert report.written == 1 and report.before == len(recs) - 1
    assert records_of(copy) == recs


def test_record_log_truncates_a_cut_short_last_line(tmp_path):
    log = RecordLog(tmp_path / "g.jsonl")
    base = {"object": "o", "contacts": None, "method": "srv", "noise": 0.0, "seed": 1,
            "package_version": "x", "wall_s": 0.0, "error": "e"}
    log.append([{**base, "key": "a"}, {**base, "key": "b", "value": np.float64(np.nan)}])
    log.close()
    whole = (tmp_path / "g.jsonl").read_bytes()
    torn = encode({**base, "key": "c"})[:-7]
    with open(tmp_path / "g.jsonl", "ab") as f:
        f.write(torn)
    again = RecordLog(tmp_path / "g.jsonl")
    recs = again.recover()
    assert [r["key"] for r in recs] == ["a", "b"] and recs[1]["value"] is None  # strict JSON
    assert again.truncated_bytes == len(torn)
    assert (tmp_path / "g.jsonl").read_bytes() == whole
    (tmp_path / "g.jsonl").write_bytes(whole + b"garbage\n" + whole)
    with pytest.raises(InputError, match="line 3 is not a batch record"):
        RecordLog(tmp_path / "g.jsonl").recover()


def test_robust_batch_records_verified_grasps(clean, tmp_path):
    folder = clean[0]
    settings = settings_for(folder, objects=discover_objects([folder / "ball.json"]),
                            contacts_per_object=1, method="robust", steps=200)
    report = run_batch(settings, tmp_path / "robust")
    recs = records_of(tmp_path / "robust")
    assert report.complete and len(recs) == S
    for r in recs.values():
        assert r["method"] == "robust" and "verify" in r, r.get("error")
        assert r["result"]["total_error_m"] < 0.02 and r["result"]["steps"] == 200


# ---------------------------------------------------------------------------- kills


def _wait_for_lines(path: Path, n: int, proc: subprocess.Popen, timeout: float = 60) -> None:
    """Until ``path`` holds ``n`` lines, or the process has ended."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout and proc.poll() is None:
        if path.exists() and path.read_bytes().count(b"\n") >= n:
            return
        time.sleep(0.005)


def _children(pid: int) -> list[int]:
    """Processes whose parent is ``pid`` (Linux /proc)."""
    kids = []
    for d in Path("/proc").iterdir():
        try:
            fields = (d / "stat").read_text().rsplit(")", 1)[1].split()
            if d.name.isdigit() and int(fields[1]) == pid:
                kids.append(int(d.name))
        except (OSError, ValueError, IndexError):
            continue
    return kids


def _alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def test_kill_9_at_random_moments_then_resume_equals_a_clean_run(clean, tmp_path):
    folder, _, _, _, recs = clean
    out = tmp_path / "killed"
    rng = np.random.default_rng(13)
    cmd = [sys.executable, "-m", "handgrasp.cli", *cli_args(folder, out)]
    grasps = out / "grasps.jsonl"
    # kill -9 at a random moment of the start (imports, proposals), then, with two worker
    # processes, a random moment after the next append (between two appends, or during one,
    # with work left): the workers must not outlive their driver
    partial, orphans = [], []
    for kill, workers in ((0, "1"), (1, "2")):
        proc = subprocess.Popen([*cmd, "--workers", workers], stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)
        try:
            if kill == 0:
                time.sleep(rng.uniform(0.0, 1.5))
            else:
                _wait_for_lines(grasps, partial[0] + 1, proc)
                time.sleep(rng.uniform(0.0, 0.05))
            kids = _children(proc.pid)
            proc.send_signal(signal.SIGKILL)
        finally:
            proc.wait(timeout=60)
        partial.append(grasps.read_bytes().count(b"\n") if grasps.exists() else 0)
        t0 = time.monotonic()
        while any(_alive(k) for k in kids) and time.monotonic() - t0 < 5:
            time.sleep(0.05)
        orphans += [k for k in kids if _alive(k)]
    assert kids and not orphans, "the workers exit with their driver"
    assert partial[-1] < len(recs), "the second kill landed before the end"
    with open(grasps, "ab") as f:  # and a write cut short, as a crash mid-write leaves it
        f.write(b'{"key": "ball.json::contacts_000::seed_0')
    r = subprocess.run([*cmd, "--workers", "1"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert records_of(out) == recs
    assert f"{len(recs)} of {len(recs)} grasps" in r.stdout


def test_a_dask_worker_killed_mid_run_changes_nothing(clean, tmp_path):
    folder, settings, _, _, recs = clean
    killed: list[str] = []
    with dask_client(n_workers=2, processes=True) as client:  # the batch's own LocalCluster

        def kill_a_busy_worker(records):
            if killed:
                return
            busy = [w for w, keys in client.processing().items() if keys]
            if busy:  # kill -9 the worker's process while it runs a task (its nanny restarts it)
                pid = client.run(os.getpid, workers=busy[:1])[busy[0]]
                os.kill(pid, signal.SIGKILL)
                killed.append(busy[0])

        report = run_batch(settings, tmp_path / "dask", backend="dask", client=client,
                           on_written=kill_a_busy_worker)
    assert killed and report.lost == 0 and report.complete
    assert records_of(tmp_path / "dask") == recs


def test_a_local_worker_killed_mid_run_changes_nothing(clean, tmp_path):
    import multiprocessing

    folder, settings, _, _, recs = clean
    killed: list[int] = []

    def kill_a_worker(records):
        children = multiprocessing.active_children()
        if not killed and children:
            os.kill(children[0].pid, signal.SIGKILL)
            killed.append(children[0].pid)

    report = run_batch(settings, tmp_path / "local", workers=2, on_written=kill_a_worker)
    assert killed and report.restarts >= 1 and report.lost == 0 and report.complete
    assert records_of(tmp_path / "local") == recs


# ---------------------------------------------------------------------------- bad input


def test_objects_discovery(tmp_path):
    folder = make_objects(tmp_path / "objs")
    (folder / "sub").mkdir()
    (folder / "sub" / "cup.PLY").write_text("x")
    (folder / ".hidden.json").write_text("{}")
    (folder / "out").mkdir()
    (folder / "out" / "run.json").write_text("{}")
    names = [o.name for o in discover_objects([folder], exclude=folder / "out")]
    assert names == ["ball.json", "box.json", "broken.stl", "sub/cup.PLY"]
    files = discover_objects([folder / "ball.json", folder / "sub" / "cup.PLY"])
    assert [o.name for o in files] == ["ball.json", "cup.PLY"]
    assert all(Path(o.path).is_absolute() and len(o.sha256) == 64 for o in files)
    with pytest.raises(InputError, match="two objects are named"):
        discover_objects([folder / "ball.json", folder / "ball.json"])
    with pytest.raises(InputError, match="mesh .* or JSON"):
        discover_objects([folder / "notes.txt"])


def _one_line_error(capsys, argv: list[str], needle: str) -> None:
    assert main(argv) == 2
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(err) == 1 and err[0].startswith("handgrasp: error:") and needle in err[0], err


def test_bad_input_one_line_exit_2(clean, tmp_path, capsys):
    folder, _, out, _, recs = clean
    (tmp_path / "empty").mkdir()
    _one_line_error(capsys, cli_args(tmp_path / "empty", tmp_path / "o1"), "no meshes")
    _one_line_error(capsys, cli_args(tmp_path / "none", tmp_path / "o2"), "not found")
    _one_line_error(capsys, cli_args(folder, tmp_path / "o3", "--scheduler", "tcp://x:1"),
                    "--scheduler needs --backend dask")
    assert not (tmp_path / "o1").exists() and not (tmp_path / "o3").exists()
    bad = [*cli_args(folder, tmp_path / "o4")]
    bad[bad.index("--fingers") + 1] = "thumb,pinky"
    _one_line_error(capsys, bad, "unknown finger 'pinky'")
    # another run's records: refused, and left as they were
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    other = cli_args(folder, copy)
    other[other.index("--seeds") + 1] = "1"
    _one_line_error(capsys, other, "holds a batch with other settings (seeds)")
    assert records_of(copy) == recs
    with pytest.raises(InputError, match="another batch is writing"):
        import fcntl

        with open(copy / ".lock") as held:
            fcntl.flock(held, fcntl.LOCK_EX)
            run_batch(settings_for(folder), copy)


def test_force_replaces_another_runs_records(clean, tmp_path, capsys):
    folder, _, out, _, _ = clean
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    argv = ["batch", "--objects", str(folder / "ball.json"), "--fingers", ",".join(FINGERS),
            "--contacts-per-object", "1", "--seeds", "1", "--steps", "20", "--method", "srv",
            "--out", str(copy), "--workers", "1", "--quiet", "--force"]
    assert main(argv) == 0
    assert list(records_of(copy)) == [grasp_key("ball.json", 0, 0)]
    assert "1 of 1 grasps" in capsys.readouterr().out
