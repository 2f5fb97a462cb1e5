"""puppet: the application, the only package that imports pygame. It wires devices/ to rig/ to
the screen, grouped by subsystem:

- show/      the live and play loops and what feeds them: inputs, the mouse, the HUD, overlays,
             tweaks, blinks, the voice, recording, the simulated armature's process
- draw/      the window and the renderer: the triangle lists, SDL geometry, the view, pictures
- export/    a take written out: BVH, CSV, rendered frames, GIF and MP4
- osc/       OSC and VMC out, show control in
- fit/       `puppet fit`: a character from one picture
- bench/     `puppet bench`: the figures measured on this machine
- commands/  one module a subcommand (cli.py dispatches to them)

At the top, only what every part uses: cli, errors, paths, console, heap, outputs (no file
written over) and take_character (a take in a character's joints, for play and the exports)."""
