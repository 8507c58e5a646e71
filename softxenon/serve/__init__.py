"""``softxenon serve``: the viewer in a web browser, for machines with no display.

The frames are rendered on the server's CPU and streamed to a page that takes the same
keys and mouse as the GLFW window, through the same controls module:
``keys`` (the browser's key codes as the controls name them), ``session`` (the shared
state and the pages' messages), ``stream`` (the frame loop), ``server`` (aiohttp: the
page, its script and the frames), ``command`` (the command line); ``page.html`` and
``viewer.js`` are the page, plain HTML and JavaScript with no build step.
"""
