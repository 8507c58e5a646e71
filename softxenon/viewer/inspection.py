"""A clicked pixel's history beside the frame, for the GLFW viewer and ``softxenon serve``
alike: softxenon.pixel_history reading the frame's own renderer and draws, made again only
when the pixel or the frame changes."""

from __future__ import annotations


class Inspector:
    """The history of ``state.inspect`` for the frame last shown."""

    def __init__(self):
        self.made_for = self.shown = None  # (frame key, pixel), and (x, y, text)
        self.history = None                # the PixelHistory behind ``shown``

    def overlay(self, state, scene, renderer, draws, image, frame_key, program, shaded=True):
        """(x, y, text) for overlay.draw_inspection, or None when no pixel is inspected.
        ``image`` is the frame (top-down RGB; None before the first); under a buffer view
        (not ``shaded``) the history is of the shaded image's pixel."""
        pixel = state.inspect  # read once: a page's click may change it meanwhile (serve)
        if pixel is None or image is None:
            self.made_for = self.shown = self.history = None
            return None
        if (frame_key, pixel) != self.made_for:
            from softxenon.errors import SoftxenonError
            from softxenon.pixel_history import overlay_text, pixel_history

            x, y = pixel
            try:
                h = pixel_history(scene, x, y, program, renderer=renderer, draws=draws,
                                  image=image if shaded else None, reference=False)
            except SoftxenonError:  # outside the frame (the black beside a frame still resizing)
                if state.inspect == pixel:
                    state.inspect = None
                self.made_for = self.shown = self.history = None
                return None
            self.made_for, self.shown, self.history = (frame_key, pixel), (x, y, overlay_text(h)), h
        return self.shown
