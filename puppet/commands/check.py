"""`puppet check FILE...`: validate character and armature files, told apart by content.
One line a file: what it is and what it holds, or the first thing wrong with it."""
from __future__ import annotations

from pathlib import Path

NAME = "check"
HELP = "validate character and armature files (and takes)"


def register(parser) -> None:
    parser.add_argument("files", nargs="+", metavar="FILE", help="character.toml, armature .toml or .jsonl take")


def run(args) -> int:
    import sys

    from puppet.errors import user_error_types

    failed = 0
    good: dict[str, list[Path]] = {"character": [], "armature": []}
    for name in args.files:
        try:
            line = check(Path(name))
            print(f"{name}: ok: {line}")
            good.setdefault(line.split(" ", 1)[0], []).append(Path(name))
        except user_error_types() as exc:
            message = str(exc)
            message = message if message.startswith(name) else f"{name}: {message}"
            print(f"puppet {NAME}: {message}", file=sys.stderr)
            failed += 1
    for armature in good["armature"]:
        for character in good["character"]:
            line, ok = _pair(armature, character)
            print(line)
            failed += not ok
    return 2 if failed else 0


def _pair(armature_path: Path, character_path: Path) -> tuple[str, bool]:
    """Does every channel of the armature drive a joint the character has?"""
    import difflib

    from devices.armature_file import load_armature
    from rig.character import Character

    character = Character.load(character_path)
    joints = character.joint_names
    armature = load_armature(armature_path)
    channels = armature.joints
    head = f"{armature_path} with {character_path}:"
    swap_problem = _swap_channels_problem(armature, character)
    if swap_problem:
        return f"{head} {swap_problem}", False
    unknown = [j for j in channels if j not in joints]
    if not unknown:
        idle = len([j for j in joints if j not in channels])
        swaps = "" if not armature.swaps else \
            f" or a swap set ({', '.join(repr(c.swap) for c in armature.swaps)})"
        return (f"{head} ok: every channel drives a joint{swaps}"
                + (f" ({idle} joints no channel drives: the mouse moves them)" if idle else "")), True
    said = []
    for j in unknown:
        near = difflib.get_close_matches(j, joints, n=1)
        said.append(f"{j!r}" + (f" (did you mean {near[0]!r}?)" if near else ""))
    return (f"{head} the character has no joint {', '.join(said)}: "
            f"{'that channel would do' if len(unknown) == 1 else 'those channels would do'} nothing"), False


def _swap_channels_problem(armature, character) -> str | None:
    """A swap channel naming a set the character lacks, or a shape its set lacks."""
    sets = {s.name: s for s in character.swaps.swaps}
    for c in armature.swaps:
        where = f"channel[{c.position}] (swap {c.swap})"
        spec = sets.get(c.swap)
        if spec is None:
            have = ", ".join(map(repr, sets)) or "none"
            return f"{where}: the character has no swap set {c.swap!r} (its sets: {have})"
        missing = [s for s in c.shapes if s not in spec.names]
        if missing:
            return (f"{where}: the set {c.swap!r} has no shape {', '.join(map(repr, missing))} "
                    f"(its shapes: {', '.join(spec.names)})")
    return None


def check(path: Path) -> str:
    from puppet.errors import UserError
    from rig import user_file

    if path.suffix == ".jsonl":
        return _take(path)
    doc = user_file.read_toml(path, "character or armature", UserError)
    if "root" in doc or "limb" in doc:
        return _character(path)
    if "device" in doc or "channel" in doc:
        return _armature(path)
    raise UserError(f"{path}: neither a character file ([root], [[limb]]) "
                    "nor an armature file ([device], [[channel]])")


def _character(path: Path) -> str:
    from puppet.draw.picture import c_stderr
    from puppet.draw.renderer import load_rgba
    from puppet.errors import UserError
    from rig.character import Character

    ch = Character.load(path)
    said: list[str] = []
    try:
        with c_stderr(said):                    # the picture decodes as `live` will load it
            load_rgba(ch.image_path, ch.image_size)
    except UserError as exc:
        why = " ".join(said).split("libpng error:")[-1].strip()
        raise UserError(f"{exc}{f' (libpng: {why})' if why else ''}") from None
    mesh = ch.pose()
    radial = sum(p.kind == "radial" for p in ch.parts)
    line = (f"character {ch.name!r}: {len(ch.joint_names)} joints ({radial} radial), "
            f"{len(ch.parts)} parts, {len(ch.layout.quads)} quads, picture {ch.picture_size[0]}x{ch.picture_size[1]}")
    layers = sum(limb.texture != (0.0, 0.0) for limb in ch.spec.limbs)
    if layers:
        line += f" in a {ch.image_size[0]}x{ch.image_size[1]} image with {layers} limb{'s' * (layers > 1)} in layers"
    return line + _outside_the_picture(ch, mesh)


def _outside_the_picture(ch, mesh) -> str:
    """Parts whose mesh reaches past the picture's edge: they show its edge texels there, so
    the file is usable, but the skeleton is probably misplaced."""
    import numpy as np

    # at rest: the picture's area of the image (the rest of it holds layers, if any)
    outside = ((mesh.uv < 0) | (mesh.uv > 1)).any(axis=1)
    outside |= ((mesh.vertices < -0.5) | (mesh.vertices > np.add(ch.picture_size, 0.5))).any(axis=1)
    quads = outside[ch.layout.quads].any(axis=1)
    if not quads.any():
        return ""
    names = sorted({ch.parts[i].name for i in ch.layout.quad_part[quads]})
    return f"; warning: {', '.join(names)} reach{'es' if len(names) == 1 else ''} past the picture's edge"


def _armature(path: Path) -> str:
    from devices.armature_file import load_armature

    a = load_armature(path)
    port = a.device.port or "port given at run time"
    swaps = f" and {len(a.swaps)} swap channel{'s' if len(a.swaps) > 1 else ''}" if a.swaps else ""
    return (f"armature {a.name!r}: {a.device.kind}, {port}, {a.device.baud} baud, "
            f"{len(a.joints)} channels{swaps}")


def _take(path: Path) -> str:
    from takes.reader import read_take

    take = read_take(path)
    note = f" ({'; '.join(w.split(': ', 1)[-1] for w in take.warnings)})" if take.warnings else ""
    sets = sorted({e.set for e in take.swaps})
    swaps = f", {len(take.swaps)} swap lines ({', '.join(sets)})" if sets else ""
    sound = take.header.get("audio")
    if isinstance(sound, str) and sound:
        from takes.audio import take_audio
        sound = f", its sound {sound}" + ("" if take_audio(take) else " (missing)")
    else:
        sound = ""
    return (f"take: {len(take.joints)} joints, {take.frames} samples, {take.duration:.2f} s"
            f" at {take.rate_hz:g} Hz{swaps}{sound}{note}")
