"""Reading the scene in a thread while the display stays live: the viewer's window
(``softxenon view``) and the browser page (``softxenon serve``) both show how far it got."""

from __future__ import annotations

import threading
import time


class SceneLoad:
    """The scene's meshes and textures, read in a thread (the loader's kernels release
    the GIL) once the OBJ loader a warm-up compiles is ready; :meth:`text` says how far
    it got, :meth:`result` is (scene, draws) or raises what the load raised."""

    def __init__(self, renderer, scene=None, size=None, shading=None):
        from softxenon import progress

        self._result, self._told = {}, {}
        self._renderer = renderer
        self._start = time.perf_counter()
        progress.listen(lambda label, fraction: self._told.update(now=(label, fraction)))
        self._thread = threading.Thread(target=self._load, args=(scene, size, shading),
                                        name="softxenon-load", daemon=True)
        self._thread.start()

    def _load(self, scene, size, shading):
        from softxenon.scene import load_scene_or_obj, prepare

        try:
            self._renderer.wait_for_loader()
            loaded = load_scene_or_obj(scene).with_options(size=size, shading=shading)
            self._result["loaded"] = loaded, prepare(loaded, self._renderer.resources)
        except BaseException as exc:  # noqa: BLE001 - raised again in the caller's thread
            self._result["error"] = exc

    @property
    def loading(self) -> bool:
        return self._thread.is_alive()

    def text(self) -> str:
        """What the display says meanwhile: the loader compiling, or the load's progress."""
        if self._renderer.compiling_loader():
            return f"softxenon: compiling the OBJ loader... {time.perf_counter() - self._start:.0f} s"
        if "now" in self._told:
            label, fraction = self._told["now"]
            return f"softxenon: {label}: {100 * fraction:.0f}%"
        return "softxenon: loading the scene..."

    def stop_listening(self) -> None:
        """No more progress reports (the display is done with them)."""
        from softxenon import progress

        progress.listen(None)

    def result(self):
        """(scene, draws), once the load is over (waits for it)."""
        self._thread.join()
        if "error" in self._result:
            raise self._result["error"]
        return self._result["loaded"]
