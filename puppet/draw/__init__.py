"""Drawing a posed character: window.py (the window or headless surface and its SDL renderer),
renderer.py (the character's texture on its posed mesh), triangles.py and perspective.py (the
triangle list of each texture mapping), sdl_geometry.py (one SDL call a triangle list), view.py
(where the picture sits on the screen) and picture.py (a user's picture, checked before it is
decoded)."""

BACKGROUND = (58, 84, 110)       # slate blue behind the puppet, live and rendered (--background)
