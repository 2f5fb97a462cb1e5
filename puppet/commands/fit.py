"""`puppet fit IMAGE.png [--out DIR]`: make a character from one picture. The standard
skeleton is laid over the figure with widths measured from it; drag, scroll and pose it in
the editor, then press S. `--auto` writes the proposal without a window. Reopening the
saved folder (or its character.toml) goes on with the edit."""
from __future__ import annotations

import sys

NAME = "fit"
HELP = "make a character from one picture: lay the skeleton over it, fit widths, save character.toml"


def register(parser) -> None:
    from puppet.commands._args import colour, size_from

    parser.add_argument("image", metavar="IMAGE",
                        help="a picture of the character (PNG with a transparent background, or any "
                        "image with --key-colour), or a character folder / character.toml to go on editing")
    parser.add_argument("--out", metavar="DIR",
                        help="the character's folder (default: config/characters/NAME/ for a picture, "
                        "the same folder for a saved character)")
    parser.add_argument("--auto", action="store_true",
                        help="no window: propose the skeleton and widths, write the folder and exit")
    parser.add_argument("--key-colour", "--key-color", dest="key", type=colour, metavar="#RRGGBB",
                        help="the picture's background colour, keyed out (for pictures with no alpha)")
    parser.add_argument("--size", type=size_from((320, 240)), default=(1280, 720), metavar="WxH",
                        help="window size (default 1280x720, at least 320x240)")
    parser.add_argument("--force", action="store_true",
                        help="replace a character already saved in the folder (never the picture)")


def run(args) -> int:
    from puppet.errors import UserError
    from puppet.fit.session import open_session
    from puppet.fit.toml_out import character_file

    if args.auto and character_file(args.image) is not None:
        raise UserError(f"{args.image}: --auto makes a new character from a picture, and this is a saved "
                        "character (give its picture to start afresh, or leave out --auto to edit it)")
    if character_file(args.image) is None:
        _new_character_ok(args)
    session = open_session(args.image, args.out, args.key, strict=args.auto)
    try:
        if args.auto:
            path = session.save()
            for note in session.notes:
                print(f"note: {note}", file=sys.stderr)
            print(f"wrote {path}")
            return 0
        from puppet.draw.window import display_available, open_screen
        from puppet.fit.editor import Editor

        if not display_available():
            raise UserError("no display to open the editor on: use --auto, or run it where there is one")
        screen = open_screen(args.size, title=f"puppet fit — {session.out}", vsync=True)
        try:
            Editor(screen, session).run()
        finally:
            screen.close()
        return 0
    finally:
        session.close()


def _new_character_ok(args) -> None:
    """A new character from a picture: a picture of a size that can be used (checked from
    its header: a 20000x20000 PNG is refused before anything decodes it), and a folder that
    holds no character yet, unless --force (a second `fit --auto` would replace the saved
    character.toml, and the edits in it)."""
    from pathlib import Path

    from puppet.draw.picture import check_picture
    from puppet.errors import UserError
    from puppet.fit.session import CHARACTERS, character_name

    picture = Path(args.image)
    if picture.is_dir():
        return                     # the session says what is missing there
    check_picture(picture, decode=False)
    out = Path(args.out) if args.out else CHARACTERS / character_name(picture.stem)
    stem = character_name(picture.stem)
    there = [p for p in (out / "character.toml", out / f"{stem}.png", out / f"{stem}_fit.png")
             if p.exists() and p.resolve() != picture.resolve()]
    if there and not args.force:
        raise UserError(f"{out}: already holds {there[0].name}; reopen it to go on editing "
                        f"(puppet fit {out}), name another --out, or give --force to replace it")

