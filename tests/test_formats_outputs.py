"""The documents of the experiment commands and of the URDF export (docs/formats.md): what
``reproduce`` (summary.json), ``compare`` (compare.json), ``batch`` (run.json and
proposals/<object>.json) and ``export --grasp --format urdf`` (the joint positions) write, on
tiny budgets, validates against its schema and reads back through its owner; a document with a
field missing or of the wrong type fails validation, and its owner's reader refuses what it
cannot read."""

from __future__ import annotations

import json

import numpy as np
import pytest
from schemas import errors, validate

from handgrasp import Hand
from handgrasp.cli import main
from handgrasp.experiments.batch.proposals_file import (
    PROPOSALS_FORMAT,
    proposals_path,
    read_proposals,
)
from handgrasp.experiments.batch.run_file import RUN_FORMAT, read_run
from handgrasp.experiments.compare_file import COMPARE_FORMAT, read_compare
from handgrasp.experiments.summary_file import SUMMARY_FORMAT, read_summary
from handgrasp.hand.export import JOINTS_FORMAT, read_joints
from handgrasp.util.validation import InputError


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    """summary.json, compare.json, run.json and the batch's proposals file as the commands
    write them (tiny budgets)."""
    root = tmp_path_factory.mktemp("outputs")
    (root / "objects").mkdir()
    (root / "objects" / "ball.json").write_text('{"shape": "sphere", "radius_m": 0.035}')
    commands = {
        "summary": (["reproduce", "--seeds", "2", "--steps", "20"], "summary.json"),
        "compare": (["compare", "--scenario", "ball", "--methods", "random,cmaes",
                     "--noise", "0,0.1", "--seeds", "2", "--steps", "20", "--jobs", "1"],
                    "compare.json"),
        "run": (["batch", "--objects", str(root / "objects"), "--fingers", "thumb,index",
                 "--contacts-per-object", "1", "--seeds", "1", "--steps", "20",
                 "--candidates", "200", "--workers", "1"], "run.json"),
    }
    out = {}
    for kind, (argv, name) in commands.items():
        folder = root / kind
        assert main([*argv, "--out", str(folder), "--quiet"]) == 0, kind
        out[kind] = (folder / name, json.loads((folder / name).read_text()))
    proposals = proposals_path(root / "run", "ball.json")
    out["proposals"] = (proposals, json.loads(proposals.read_text()))
    result = root / "ball.json"
    assert main(["solve", "--scenario", "ball", "--steps", "30", "--out", str(result),
                 "--quiet"]) == 0
    urdf = root / "joints" / "grasp.urdf"
    assert main(["export", "--format", "urdf", "--grasp", str(result), "--out", str(urdf)]) == 0
    out["joints"] = (urdf.parent / "grasp_grasp.json",
                     json.loads((urdf.parent / "grasp_grasp.json").read_text()))
    return out


READERS = {"summary": read_summary, "compare": read_compare, "run": lambda p: read_run(p)[0],
           "joints": read_joints, "proposals": read_proposals}
FORMATS = {"summary": SUMMARY_FORMAT, "compare": COMPARE_FORMAT, "run": RUN_FORMAT,
           "joints": JOINTS_FORMAT, "proposals": PROPOSALS_FORMAT}


@pytest.mark.parametrize("kind", list(READERS))
def test_what_the_command_writes_validates_and_reads_back(written, kind):
    path, doc = written[kind]
    validate(doc, kind)
    assert doc["format"] == FORMATS[kind]
    assert READERS[kind](path) == doc


def test_the_summary_holds_each_noise_level_and_the_figure_trial(written):
    _, doc = written["summary"]
    assert [lv["noise"] for lv in doc["noise_levels"]] == doc["config"]["noise_levels"]
    assert doc["total_wall_s"] == pytest.approx(sum(lv["wall_s"] for lv in doc["noise_levels"]))
    assert doc["fig8_trial"]["noise"] == doc["config"]["figure_noise"]
    assert doc["fig8_trial"]["seed"] in range(doc["config"]["seeds"])


def test_the_comparison_holds_every_run_and_a_row_per_method_and_noise(written):
    _, doc = written["compare"]
    runs = [(r["method"], r["noise"], r["seed"]) for r in doc["runs"]]
    assert runs == [(m, s, k) for m in ("random", "cmaes") for s in (0.0, 0.1) for k in (0, 1)]
    assert {(r["method"], r["noise"]) for r in doc["summary"]} == {
        (m, s) for m in ("random", "cmaes") for s in (0.0, 0.1)}
    assert all(r["final_objective_m"] >= r["final_error_m"] for r in doc["runs"])  # the ball


def test_the_joint_positions_are_the_results_qpos_by_name(written):
    from handgrasp.hand.export import joint_names
    from handgrasp.scenarios.result_file import angles_of, pose_of, read_result

    _, doc = written["joints"]
    res = read_result(written["joints"][0].parent.parent / "ball.json")
    qpos = np.r_[pose_of(res), angles_of(res["joint_angles_deg"]).ravel()]
    assert list(doc["joint_positions"]) == joint_names(Hand())
    assert np.array_equal(list(doc["joint_positions"].values()), qpos)
    assert doc["urdf"] == "grasp.urdf"


def test_the_run_file_holds_the_settings_and_a_finished_invocation(written):
    _, doc = written["run"]
    assert doc["settings"]["fingers"] == ["thumb", "index"]
    assert doc["settings"]["method"] == "robust"  # the default
    (inv,) = doc["invocations"]
    assert inv["workers"] == 1 and inv["written"] == 1 and inv["wall_s"] > 0


def test_the_proposals_file_holds_what_the_batch_searched(written):
    """The sets that held are the contacts the records searched (this tiny batch's proposer
    finds none: its one record says so)."""
    _, doc = written["proposals"]
    assert doc["name"] == "ball.json" and doc["error"] is None and doc["tries"] >= 1
    assert doc["spec"] == {"format": "handgrasp.object/2", "shape": "sphere", "radius_m": 0.035}
    assert len(doc["contacts"]) <= doc["screened"]["held"] <= doc["screened"]["tested"]
    assert all(c["quality"]["reference_holds"] is True for c in doc["contacts"])
    (record,) = [json.loads(line) for line in
                 (written["run"][0].parent / "grasps.jsonl").read_text().splitlines()]
    if doc["contacts"]:
        assert record["contacts"] == doc["contacts"][0]
    else:
        assert record["contacts"] is None
        assert record["error"].startswith("contacts: the proposer found 0 of 1 contact sets")


#: Marks a field to delete in :func:`_changed`.
DELETE = object()


def _changed(doc: dict | list, path: tuple[str | int, ...], value: object) -> dict | list:
    """A copy of ``doc`` with the field at ``path`` set to ``value`` (a function: of the field's
    value), or deleted."""
    doc = json.loads(json.dumps(doc))
    node = doc
    for key in path[:-1]:
        node = node[key]
    if value is DELETE:
        del node[path[-1]]
    else:
        node[path[-1]] = value(node[path[-1]]) if callable(value) else value
    return doc


#: Per schema, documents that must fail (a required field missing, a field of the wrong type
#: or out of range, an unknown field, another format): the field, its new value, and the
#: reason the validator must give.
BROKEN = {
    "summary": [
        (("noise_levels",), DELETE, "'noise_levels' is a required"),
        (("noise_levels", 0, "share_within_1cm"), DELETE, "'share_within_1cm' is a required"),
        (("total_wall_s",), "1.5", "not of type 'number'"),
        (("noise_levels", 0, "share_within_1cm"), 1.5, "greater than the maximum"),
        (("config", "seeds"), 2.5, "not of type 'integer'"),
        (("noise_levels",), [], "non-empty"),
        (("noise_levels", 0, "extra"), 0, "'extra' was unexpected"),
        (("format",), "handgrasp.summary/1", "'handgrasp.summary/2' was expected"),
        (("fig8_trial", "seed"), DELETE, "'seed' is a required"),
    ],
    "compare": [
        (("runs",), DELETE, "'runs' is a required"),
        (("runs", 0, "final_objective_m"), DELETE, "'final_objective_m' is a required"),
        (("runs", 0, "final_error_m"), "0.01", "not of type 'number'"),
        (("runs", 0, "evaluations"), 0, "less than the minimum of 1"),
        (("runs", 0, "pose"), {"position_m": [0, 0, 0]}, "'rotation_deg' is a required"),
        (("summary", 0, "method"), DELETE, "'method' is a required"),
        (("config", "backend"), "ray", "'ray' is not one of"),
        (("config", "ik"), DELETE, "'ik' is a required"),
        (("format",), "handgrasp.result/2", "'handgrasp.compare/2' was expected"),
    ],
    "run": [
        (("settings",), DELETE, "'settings' is a required"),
        (("settings", "method"), DELETE, "'method' is a required"),
        (("settings", "seeds"), "2", "not of type 'integer'"),
        (("settings", "fingers"), ["thumb", "pinky"], "'pinky' is not one of"),
        (("settings", "objects", 0, "sha256"), "abc", "is not valid under any"),
        # an invocation that ended has every field of its end
        (("invocations", 0, "verified"), DELETE, "'verified' is a dependency"),
        (("invocations", 0, "workers"), 0, "less than the minimum of 1"),
        (("format",), "handgrasp-batch/2", "'handgrasp-batch/1' was expected"),
    ],
    "joints": [
        (("joint_positions",), DELETE, "'joint_positions' is a required"),
        (("joint_positions", "thumb_4"), DELETE, "does not have enough properties"),
        (("joint_positions", "wrist_x"), "0.1", "not of type 'number'"),
        (("joint_positions",), lambda joints: {"pinky_1" if k == "thumb_4" else k: v
                                               for k, v in joints.items()}, "does not match"),
        (("hand",), {"length_m": 0.19}, "'breadth_m' is a required"),
        (("format",), "handgrasp.joints/1", "'handgrasp.joints/2' was expected"),
    ],
    "proposals": [
        (("contacts",), DELETE, "'contacts' is a required"),
        (("name",), 3, "not of type 'string'"),
        (("wall_s",), "1.5", "not of type 'number'"),
        (("tries",), 0, "less than the minimum of 1"),
        (("screened", "held"), "1", "not of type 'integer'"),
        (("screened", "tested"), DELETE, "'tested' is a required"),
        (("contacts",), [{"quality": {"epsilon": 0.1}}], "'contacts' is a required"),
        (("contacts",), {}, "not of type 'array'"),
        (("spec",), {"shape": "ball"}, "is not valid under any"),
        # a proposed object has its screening; a failed one has no contacts
        (("screened",), DELETE, "is not valid under any"),
        (("error",), "object: mesh file", "is not valid under any"),
        (("extra",), 0, "'extra' was unexpected"),
        (("format",), "handgrasp.contacts/2", "'handgrasp.proposals/2' was expected"),
    ],
}


@pytest.mark.parametrize("kind, k", [(kind, k) for kind, bs in BROKEN.items()
                                     for k in range(len(bs))])
def test_a_broken_document_fails_validation(written, kind, k):
    _, doc = written[kind]
    path, value, reason = BROKEN[kind][k]
    found = errors(_changed(doc, path, value), kind)
    assert found and all(reason in e for e in found), found


def test_a_killed_invocation_still_validates(written):
    """A run killed on the way leaves its invocation as it started: valid, but incomplete."""
    _, doc = written["run"]
    inv = {k: doc["invocations"][0][k] for k in ("started", "backend", "workers", "scheduler",
                                                 "package_version")}
    validate(_changed(doc, ("invocations",), [doc["invocations"][0], inv]), "run")


@pytest.mark.parametrize("kind", list(READERS))
def test_the_readers_refuse_what_they_cannot_read(written, tmp_path, kind):
    path, doc = written[kind]
    required = {"summary": "noise_levels", "compare": "runs", "run": "settings",
                "joints": "joint_positions", "proposals": "contacts"}[kind]
    for bad, needle in ((_changed(doc, (required,), DELETE),
                         required if kind != "run" else "cannot read"),
                        (_changed(doc, ("format",), "handgrasp.other/9"), "format"),
                        ([doc], "top level")):
        (tmp_path / "bad.json").write_text(json.dumps(bad))
        with pytest.raises(InputError, match=needle) as exc:
            READERS[kind](tmp_path / "bad.json")
        assert "\n" not in str(exc.value)
    (tmp_path / "torn.json").write_text(json.dumps(doc)[:-5])
    with pytest.raises(InputError, match="not valid JSON"):
        READERS[kind](tmp_path / "torn.json")


def test_a_failed_object_validates_and_the_reader_refuses_a_file_without_format(written,
                                                                             tmp_path):
    """A failed object's proposals validate (no spec, no contacts, no screening); a proposals
    file without ``format`` (written before 0.3) is refused, as one of a proposed object
    without its screening (the batch then proposes the object again)."""
    _, doc = written["proposals"]
    failed = {k: doc[k] for k in ("format", "name", "wall_s")}
    failed.update(spec=None, contacts=[], error="object: mesh file has no faces")
    validate(failed, "proposals")
    for bad, needle in ((_changed(doc, ("format",), DELETE), "format None"),
                        (_changed(doc, ("screened",), DELETE), "'screened' must be")):
        (tmp_path / "bad.json").write_text(json.dumps(bad))
        with pytest.raises(InputError, match=needle):
            read_proposals(tmp_path / "bad.json")


def test_grasp_types_json_validates_and_reads_back(capsys):
    """What ``grasp-types --json`` prints (and the shipped data it comes from) validates, each
    type reads back as itself; a type with a part that is none, or a field missing, fails."""
    from importlib import resources

    from handgrasp.scenarios.grasp_types import grasp_type_from_dict

    assert main(["grasp-types", "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    validate(printed, "grasp_types")
    shipped = json.loads((resources.files("handgrasp.scenarios") / "data" /
                          "grasp_types.json").read_text())["types"]
    validate(shipped, "grasp_types")
    assert [grasp_type_from_dict(t).to_json() for t in printed] == printed
    for path, value, reason in (((0, "touch"), ["palm", "pinky_2"], "does not match"),
                                ((0, "fingers", "thumb"), "grab", "is not one of"),
                                ((0, "size_m"), [0.01], "is too short"),
                                ((0, "category"), DELETE, "'category' is a required")):
        found = errors(_changed(printed, path, value), "grasp_types")
        assert found and all(reason in e for e in found), found


def test_formats_md_names_every_schema_and_an_owner_that_exists():
    """Each schema of docs/formats/ has its row in docs/formats.md's table, whose owner module
    exists and defines the functions the row names."""
    import importlib
    import re
    from pathlib import Path

    docs = Path(__file__).resolve().parents[1] / "docs"
    rows = [ln for ln in (docs / "formats.md").read_text().splitlines()
            if ln.startswith("| [")]
    schemas = {p.name for p in (docs / "formats").glob("*.schema.json")} - {"common.schema.json"}
    listed = set()
    for row in rows:
        owner, schema = row.split(" | ")[2:4]
        module, names = re.match(r"`([\w/]+)\.py` \((.*)\)", owner).groups()
        mod = importlib.import_module("handgrasp." + module.replace("/", "."))
        for name in re.findall(r"`(\w+)(?:\.\w+)?`", names):
            assert name in vars(mod), (module, name)
        listed |= set(re.findall(r"\(formats/([\w.]+)\)", schema))
    assert listed == schemas
