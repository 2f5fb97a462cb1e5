"""A take written out for other programs: bvh.py (BVH motion capture, for Blender), csv.py (one
column a joint) and render.py (the take drawn by the live renderer into PNG frames, a GIF or an
MP4)."""
