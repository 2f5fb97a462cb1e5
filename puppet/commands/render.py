"""`puppet render TAKE --out OUT [--fps N] [--size WxH]`: a take drawn offline, frame by
frame, into a folder of numbered PNGs, a .gif or an .mp4 (the optional extra `mp4`)."""
from __future__ import annotations

from puppet.commands._args import add_drawing_options, add_take_character_option, size, window_fps
from puppet.outputs import add_force_option

NAME = "render"
HELP = "render a take offline to a folder of PNGs, a GIF or an MP4"


def register(parser) -> None:
    parser.add_argument("take", metavar="TAKE", help="the take file (.take.jsonl)")
    parser.add_argument("--out", required=True, metavar="OUT",
                        help="a folder (numbered PNGs), a .gif or an .mp4")
    parser.add_argument("--fps", type=window_fps, metavar="N",
                        help="frames a second (default 25 for GIF, 30 otherwise)")
    parser.add_argument("--size", type=size, metavar="WxH",
                        help="frame size (default 640x360 for GIF, 1280x720 otherwise)")
    add_take_character_option(parser)
    add_drawing_options(parser, "background colour (default: the live window's)")
    add_force_option(parser)


def run(args) -> int:
    from puppet.export.render import (
        DEFAULT_FPS,
        DEFAULT_SIZE,
        Progress,
        out_path_ok,
        output_kind,
        render_frames,
    )
    from puppet.take_character import load_for_character, stderr_warner
    from takes.swap_track import SwapTrack

    warn = stderr_warner(NAME)
    kind = output_kind(args.out)
    out_path_ok(args.out, args.force, [args.take, args.character])
    fps = args.fps or DEFAULT_FPS[kind]
    frame_size = args.size or DEFAULT_SIZE[kind]
    if kind == "gif" and abs(100.0 / fps - round(100.0 / fps)) > 1e-9:
        warn(f"GIF keeps frame times in 1/100 s: {fps:g} fps plays at "
             f"{100.0 / round(100.0 / fps):.4g} fps (25, 20 or 50 fit exactly)")
    take, character, q = load_for_character(args.take, args.character, warn)
    out_path_ok(args.out, args.force, [character.spec.source, character.image_path])
    times, poses = take.resample(fps, q)
    swaps = SwapTrack(take.swaps).at_times(times) if take.swaps else None
    audio = _sound(take, kind, warn)
    progress = Progress(f"puppet {NAME}", len(poses))
    n = render_frames(character, poses, args.out, fps, frame_size, args.mapping,
                      args.background, progress, force=args.force,
                      swaps=swaps, audio=audio)
    print(f"puppet {NAME}: wrote {args.out}: {n} frames, {frame_size[0]}x{frame_size[1]} "
          f"at {fps:g} fps" + (f", with the sound of {audio.name}" if audio else ""))
    return 0


def _sound(take, kind: str, warn):
    """The take's WAV for an MP4 (a GIF or PNGs have no sound); a named file that is not
    there is a warning, and the MP4 is made without it."""
    from takes.audio import AUDIO_KEY, take_audio

    named = take.header.get(AUDIO_KEY)
    if not named:
        return None
    path = take_audio(take)
    if path is None:
        warn(f"the take's sound {named!r} is not beside it: rendering without sound")
        return None
    if kind != "mp4":
        return None
    from devices.voice import read_wav

    read_wav(path)                      # a broken WAV: one line here, not ffmpeg's
    return path
