"""``handgrasp export``: the hand model as MJCF (MuJoCo) or URDF; with ``--grasp``, a MuJoCo
scene of a result: the hand at its posture and the object."""

from __future__ import annotations

import argparse
from pathlib import Path

from .args import add_hand_args, argtype, hand_from_args


def _out_path(value: str) -> Path:
    """A file path whose folder need not exist yet (``export`` creates it)."""
    from ..util.validation import InputError

    path = Path(value)
    if path.is_dir() or value.endswith("/"):
        raise InputError(f"--out {value} is a folder, expected a file path")
    if any(p.exists() and not p.is_dir() for p in path.parents):
        raise InputError(f"--out {value}: a file stands where its folder should be")
    return path


out_path_arg = argtype(_out_path)


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("export", help="export the hand model (MJCF, URDF) or a grasp's scene",
                       description="Write the hand model as MJCF (MuJoCo) or URDF (the "
                       "folder of FILE is created if missing). With --grasp RESULT, MJCF: FILE "
                       "is a scene that includes the hand (written beside it as <FILE "
                       "stem>_hand.xml, with a position servo on each joint), the object as a "
                       "free 100 g body named 'object' (mesh files beside FILE) and a keyframe "
                       "'grasp' with the result's qpos and servo targets that hold the object "
                       "under gravity; MuJoCo loads FILE as it is. URDF: FILE holds the hand "
                       "and a fixed link 'object' (its surface as <FILE stem>_object.stl, in "
                       "W), and <FILE stem>_grasp.json the joint positions of the grasp by "
                       "joint name (URDF has no place for a posture). With --grasp and "
                       "--format glb|obj|stl: the posed hand's surface (capsules and palm as "
                       "triangles) and the object, for Blender, Unity, three.js (glb nodes and "
                       "OBJ groups named 'hand' and 'object'; STL: one surface).")
    p.add_argument("--format", choices=("mjcf", "urdf", "glb", "obj", "stl"), required=True)
    p.add_argument("--out", type=out_path_arg, required=True, metavar="FILE")
    p.add_argument("--grasp", type=Path, metavar="RESULT",
                   help="result JSON (with an object) whose scene to write")
    add_hand_args(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..hand.mjcf import mjcf_string
    from ..hand.urdf import urdf_string
    from ..util.files import write_text_atomic

    args.out.parent.mkdir(parents=True, exist_ok=True)
    if args.grasp is not None:
        if args.format in SURFACES:
            return _grasp_surfaces(args)
        return _grasp_urdf(args) if args.format == "urdf" else _grasp_scene(args)
    if args.format in SURFACES:
        from ..util.validation import InputError

        raise InputError(f"--format {args.format} writes a grasp's surfaces: add --grasp "
                         "RESULT (the hand model alone is --format mjcf or urdf)")
    hand = hand_from_args(args)
    text = mjcf_string(hand) if args.format == "mjcf" else urdf_string(hand)
    write_text_atomic(args.out, text)
    print(f"wrote {args.format.upper()} model to {args.out}")
    return 0


SURFACES = ("glb", "obj", "stl")


def _grasp_surfaces(args: argparse.Namespace) -> int:
    from ..scenarios.result_file import check_result
    from ..util.files import atomic_path, read_json
    from ..util.validation import InputError
    from ..view.surfaces import grasp_surfaces, surface_file

    if args.hand is not None or args.length is not None or args.breadth is not None:
        raise InputError("--grasp uses the hand the result records: drop --hand/--length/"
                         "--breadth")
    doc = check_result(read_json(args.grasp, "result file"), args.grasp)
    hand, obj = grasp_surfaces(doc, args.grasp.parent)
    data = surface_file(hand, obj, args.format)
    with atomic_path(args.out, suffix=f".{args.format}") as tmp:
        tmp.write_bytes(data)
    what = "the hand" if obj is None else "the hand and the object"
    print(f"wrote {what} as {args.format.upper()} to {args.out}")
    return 0


def _grasp_result(args: argparse.Namespace) -> dict:
    """The checked result of ``--grasp`` (it must have an object; no hand options)."""
    from ..scenarios.result_file import check_result
    from ..util.files import read_json
    from ..util.validation import InputError

    if args.hand is not None or args.length is not None or args.breadth is not None:
        raise InputError("--grasp uses the hand the result records: drop --hand/--length/"
                         "--breadth")
    doc = check_result(read_json(args.grasp, "result file"), args.grasp)
    if not doc.get("object"):
        raise InputError(f"{args.grasp} has no object: export --grasp needs a result of a "
                         "scenario with an object")
    return doc


def _grasp_urdf(args: argparse.Namespace) -> int:
    """The hand and the object as URDF, and the grasp's joint positions as JSON."""
    from ..hand.export import joints_document
    from ..hand.mjcf import to_text
    from ..hand.urdf import add_object_link, urdf_tree
    from ..objects import load_object
    from ..scenarios.result_file import angles_of, hand_of, pose_of
    from ..util.files import atomic_path, write_json_atomic, write_text_atomic

    doc = _grasp_result(args)
    hand, stem, folder = hand_of(doc), args.out.stem, args.out.parent
    surface = load_object(doc["object"], args.grasp.parent).surface_mesh()
    mesh_file, joints_file = f"{stem}_object.stl", f"{stem}_grasp.json"
    robot = urdf_tree(hand)
    add_object_link(robot, mesh_file)
    joints = joints_document(hand, args.out.name, pose_of(doc),
                             angles_of(doc["joint_angles_deg"]))
    with atomic_path(folder / mesh_file, suffix=".stl") as tmp:
        tmp.write_bytes(surface.export(file_type="stl"))
    write_json_atomic(folder / joints_file, joints)
    write_text_atomic(args.out, '<?xml version="1.0"?>\n' + to_text(robot))
    print(f"wrote the grasp as URDF {args.out} (with {mesh_file} and the joint positions in "
          f"{joints_file})")
    return 0


def _grasp_scene(args: argparse.Namespace) -> int:
    from ..hand.mjcf import mjcf_string, to_text
    from ..physics.grip import grip_ctrl
    from ..physics.scene import grasp_scene
    from ..scenarios.result_file import angles_of, hand_of, pose_of
    from ..util.files import atomic_path, write_text_atomic

    doc = _grasp_result(args)
    hand, stem = hand_of(doc), args.out.stem
    hand_file = f"{stem}_hand.xml"
    root, files = grasp_scene(hand, pose_of(doc), angles_of(doc["joint_angles_deg"]),
                              doc["object"], args.grasp.parent, hand_file,
                              prefix=f"{stem}_", ctrl=grip_ctrl(doc, args.grasp.parent))
    folder = args.out.parent
    write_text_atomic(folder / hand_file, mjcf_string(hand))
    for name, data in files.items():
        with atomic_path(folder / name, suffix=".stl") as tmp:
            tmp.write_bytes(data)
    write_text_atomic(args.out, to_text(root))  # last: the scene exists only when complete
    print(f"wrote the grasp scene {args.out} (with {hand_file} and {len(files)} mesh files)")
    return 0
