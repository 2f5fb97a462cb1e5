"""The show: `puppet live` and `puppet play` in a window (or headless). live.py runs the loop —
the newest pose, posed, drawn, presented — and play.py adds a player's keys. What drives it:
inputs.py (the --device that is opened into an Input), mouse.py (dragged limbs), sim_armature.py
(the simulated armature's process). What it shows and keeps: hud.py, overlays.py, meters.py,
tweaks.py (rod parameters live), blinks.py, voice_link.py (the mouth from the voice) and
record.py (takes)."""
