"""The show: `puppet live` and `puppet play` in a window (or headless). live.py runs the loop —
the newest pose, posed, drawn, presented — and play.py adds a player's keys.

What drives it is an Input (inputs.py: a --device opened, read by a reader thread; mouse.py:
dragged limbs), held as `drive` wherever it is passed — a devices Source is what an Input
reads, never the Input itself. sim_armature.py runs the simulated armature's process.
What the show draws over the puppet and keeps: hud.py, overlays.py, meters.py, tweaks.py (rod
parameters live), blinks.py, voice_link.py (the mouth from the voice) and record.py (takes)."""
