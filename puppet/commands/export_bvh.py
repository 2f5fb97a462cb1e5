"""`puppet export-bvh TAKE OUT.bvh [--fps N] [--character FILE] [--scale S]`: a take as BVH."""
from __future__ import annotations

NAME = "export-bvh"
HELP = "write a take as BVH motion capture (Blender's importer reads it)"
DEFAULT_FPS = 30.0
DEFAULT_SCALE = 0.01      # puppet.export.bvh.DEFAULT_SCALE, without numpy for --help


def register(parser) -> None:
    from puppet.commands._args import add_take_character_option, between, export_fps
    from puppet.outputs import add_force_option

    parser.add_argument("take", metavar="TAKE", help="the take file (.take.jsonl)")
    parser.add_argument("out", metavar="OUT.bvh", help="the BVH file to write")
    parser.add_argument("--fps", type=export_fps, default=DEFAULT_FPS, metavar="N",
                        help=f"frames a second; the take is resampled to it (default {DEFAULT_FPS:g})")
    add_take_character_option(parser)
    parser.add_argument("--scale", type=between(0.0, 1e6), default=DEFAULT_SCALE, metavar="S",
                        help=f"BVH units per image pixel (default {DEFAULT_SCALE:g})")
    add_force_option(parser)


def run(args) -> int:
    from puppet.export.bvh import write_bvh
    from puppet.outputs import check_output
    from puppet.take_character import character_file, check_joints, load_take, stderr_warner
    from rig.character import Character

    warn = stderr_warner(NAME)
    check_output(args.out, args.force, [args.take, args.character])
    take = load_take(args.take, warn, lazy=True)          # read as it is written
    character = Character.load(character_file(take, args.character, warn))
    check_joints(take.joints, character, warn)
    check_output(args.out, args.force, [character.spec.source, character.image_path])
    n = write_bvh(character, take, args.fps, args.out, args.scale, args.force)
    print(f"puppet {NAME}: wrote {args.out}: {n} frames at {args.fps:g} fps, "
          f"{len(character.joint_names)} joints of {character.name}")
    return 0
