"""The viewer's controls, as pure functions: input events -> changes to a ViewerState.

Nothing here knows about GLFW or OpenGL.  The window layer (:mod:`softxenon.viewer.window`)
translates its events into the plain key names below and calls :func:`key_down`,
:func:`key_up`, :func:`scroll`, :func:`mouse_move`, :func:`mouse_button`, :func:`click`, :func:`resize`
and, once per frame, :func:`update` (which applies the held keys, scaled by the frame
time), then :func:`apply_to_scene` to hand the state to the renderer.

Keys are strings: letters and top-row digits as themselves ("W", "1"), the keypad as
"KP_0".."KP_9", arrows as "UP"/"DOWN"/"LEFT"/"RIGHT", and "F1", "F12", "ESCAPE", "TAB".

The control scheme is the course report's ("Control Scheme" table), plus a few keys the
report does not name (marked * below):

    W / S            move forward / backward along the horizontal front (hfront)
    A / D            move left / right
    E / Q            move up / down (world y)
    scroll up/down   zoom in / out (field of view, 1..90 degrees)
    I / K            light forward (-z) / backward (+z), relative to the world origin
    J / L            light left (-x) / right (+x)
    O / U            light up (+y) / down (-y)
    KP_1 KP_2 KP_3   select the ambient / diffuse / specular component   (* also 1 2 3)
    R G B (held)     pick the colour channel(s) the arrows change
      + UP / DOWN    raise / lower that channel of the LIGHT's colour (0..2)
      + RIGHT / LEFT raise / lower that channel of the MATERIAL coefficient (0..1)
    KP_0 + UP / DOWN raise / lower shininess                              (* also 0)
    * F              switch Phong / Gouraud
    * M              toggle mouse look (or hold the right mouse button)
    * H / F1         help overlay
    * P / F12        save a screenshot PNG
    * left click     the pixel's history beside it (softxenon.pixel_history); a click on
                     the same pixel, or ESCAPE, hides it
    * ESCAPE         hide the pixel history if it is shown, else quit

The component keys select: the selection stays until another component key is pressed,
so holding KP_1 while pressing R and UP (the report's chord) works, and so does pressing
KP_1 once and then R + UP.

Material edits apply to every object's material at once (the course edits one shared
material set; a scene here gives each object its own): a coefficient edit is an OFFSET
added to each object's own coefficient (then clamped to 0..1), and a shininess edit is a
FACTOR each object's own shininess is multiplied by (then clamped to 1..1024).  Objects
not yet edited keep their values exactly, so the first frame equals ``softxenon render``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields, replace

COMPONENTS = ("ambient", "diffuse", "specular")
CHANNELS = ("R", "G", "B")
SHADINGS = ("phong", "gouraud")

FOV_MIN, FOV_MAX = 1.0, 90.0
PITCH_LIMIT = 89.0
COLOUR_MIN, COLOUR_MAX = 0.0, 2.0        # the light's colours
COEFFICIENT_MIN, COEFFICIENT_MAX = 0.0, 1.0  # the materials' (after the offset)
SHININESS_MIN, SHININESS_MAX = 1.0, 1024.0
MAX_DT = 0.5  # seconds: a longer frame (a stall) moves no further than this

ZOOM_PER_NOTCH = 1.0       # degrees of fov per scroll notch (the course camera's)
MOUSE_SENSITIVITY = 0.1    # degrees per pixel (the course camera's)
COLOUR_RATE = 0.5          # colour units per second while held
COEFFICIENT_RATE = 0.5     # coefficient units per second while held
SHININESS_DOUBLINGS = 1.0  # shininess doubles (or halves) per second while held

SELECT_KEYS = {"KP_1": "ambient", "KP_2": "diffuse", "KP_3": "specular", "KP_0": "shininess",
               "1": "ambient", "2": "diffuse", "3": "specular", "0": "shininess"}
SHADING_KEYS = ("F",)
HELP_KEYS = ("H", "F1")
SCREENSHOT_KEYS = ("P", "F12")
MOUSE_LOOK_KEYS = ("M",)
QUIT_KEYS = ("ESCAPE",)

# (keys, what they do) for the help overlay and the docs
HELP = [
    ("W S A D", "move forward/back/left/right (horizontal)"),
    ("E Q", "move up/down"),
    ("scroll", "zoom (fov 1..90)"),
    ("M / right mouse", "mouse look (toggle / hold)"),
    ("I K J L", "light -z/+z/-x/+x"),
    ("O U", "light up/down"),
    ("KP1 KP2 KP3", "select ambient/diffuse/specular (or 1 2 3)"),
    ("R G B + Up/Down", "light colour channel"),
    ("R G B + Right/Left", "material coefficient"),
    ("KP0 + Up/Down", "shininess (or 0)"),
    ("F", "Phong / Gouraud"),
    ("P / F12", "screenshot PNG"),
    ("left click", "pixel history (again or Esc: hide)"),
    ("H / F1", "this help"),
    ("Esc", "quit"),
]


def _clamp(x, lo, hi):
    return lo if x < lo else hi if x > hi else x


def _vec(v):
    return tuple(float(x) for x in v)


@dataclass
class ViewerState:
    # camera (the course camera: a position, yaw and pitch in degrees, world up = +y)
    position: tuple = (0.0, 1.0, 6.0)
    yaw: float = -90.0     # -90 looks down -z
    pitch: float = 0.0
    fov: float = 45.0
    near: float = 0.1
    far: float = 100.0
    speed: float = 2.5     # camera and light, units per second
    # the light
    light_position: tuple = (2.0, 2.0, 2.0)
    light_ambient: tuple = (1.0, 1.0, 1.0)
    light_diffuse: tuple = (1.0, 1.0, 1.0)
    light_specular: tuple = (1.0, 1.0, 1.0)
    # material edits, applied to every object (see the module docstring)
    ambient_offset: tuple = (0.0, 0.0, 0.0)
    diffuse_offset: tuple = (0.0, 0.0, 0.0)
    specular_offset: tuple = (0.0, 0.0, 0.0)
    shininess_factor: float = 1.0
    shading: str = "phong"
    selected: str = "ambient"  # a COMPONENTS entry or "shininess"
    # the window
    width: int = 800
    height: int = 600
    held: set = field(default_factory=set)
    mouse_look: bool = False        # toggled with M
    mouse_look_button: bool = False  # the right mouse button is down
    help_visible: bool = False
    inspect: tuple | None = None    # the pixel (x, y from the top-left) whose history is shown
    running: bool = True
    requests: list = field(default_factory=list)  # one-shot actions for the window: "screenshot"

    # -- derived ---------------------------------------------------------------------
    @property
    def looking(self) -> bool:
        return self.mouse_look or self.mouse_look_button

    @property
    def paused(self) -> bool:
        """A zero-sized (minimised) window: nothing to render."""
        return self.width <= 0 or self.height <= 0

    def front(self) -> tuple:
        y, p = math.radians(self.yaw), math.radians(self.pitch)
        return (math.cos(y) * math.cos(p), math.sin(p), math.sin(y) * math.cos(p))

    def hfront(self) -> tuple:
        """The view direction projected on the x-z plane, normalized (the report's hfront)."""
        y = math.radians(self.yaw)
        return (math.cos(y), 0.0, math.sin(y))

    def right(self) -> tuple:
        fx, _, fz = self.hfront()
        return (-fz, 0.0, fx)  # cross(hfront, world up), already unit length

    def target(self) -> tuple:
        f = self.front()
        return tuple(p + d for p, d in zip(self.position, f))

    def light_colour(self, component: str) -> tuple:
        return getattr(self, f"light_{component}")

    def offset(self, component: str) -> tuple:
        return getattr(self, f"{component}_offset")

    # -- (de)serialising, for the test hook ------------------------------------------
    def to_dict(self) -> dict:
        d = asdict(self)
        d["held"] = sorted(self.held)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "ViewerState":
        names = {f.name for f in fields(cls)}
        kw = {k: v for k, v in d.items() if k in names}
        for k, v in kw.items():
            if isinstance(v, list) and k not in ("requests",):
                kw[k] = set(v) if k == "held" else tuple(v)
        return cls(**kw)


def from_scene(scene, speed: float | None = None) -> ViewerState:
    """The state that shows ``scene`` as ``softxenon render`` would."""
    cam, light = scene.camera, scene.light
    pos = _vec(cam.position)
    d = [t - p for t, p in zip(cam.target, pos)]
    n = math.sqrt(sum(x * x for x in d)) or 1.0
    f = [x / n for x in d]
    pitch = _clamp(math.degrees(math.asin(_clamp(f[1], -1.0, 1.0))), -PITCH_LIMIT, PITCH_LIMIT)
    yaw = math.degrees(math.atan2(f[2], f[0])) if abs(f[0]) + abs(f[2]) > 1e-12 else -90.0
    if speed is None:
        speed = max(0.25 * n, 1e-3)  # a quarter of the distance to the target per second
    w, h = scene.size
    return ViewerState(
        position=pos, yaw=yaw, pitch=pitch,
        fov=_clamp(float(cam.fov), FOV_MIN, FOV_MAX), near=float(cam.near), far=float(cam.far),
        speed=float(speed),
        light_position=_vec(light.position), light_ambient=_vec(light.ambient),
        light_diffuse=_vec(light.diffuse), light_specular=_vec(light.specular),
        shading=scene.shading, width=int(w), height=int(h),
    )


# --- events -------------------------------------------------------------------------------

def key_down(state: ViewerState, key: str) -> None:
    """A key went down (not a repeat).  One-shot keys act now; the rest act in update()."""
    key = key.upper()
    state.held.add(key)
    if key in SELECT_KEYS:
        state.selected = SELECT_KEYS[key]
    elif key in SHADING_KEYS:
        state.shading = "gouraud" if state.shading == "phong" else "phong"
    elif key in HELP_KEYS:
        state.help_visible = not state.help_visible
    elif key in SCREENSHOT_KEYS:
        state.requests.append("screenshot")
    elif key in MOUSE_LOOK_KEYS:
        state.mouse_look = not state.mouse_look
    elif key in QUIT_KEYS:
        if state.inspect is not None:
            state.inspect = None  # Esc hides the pixel history first
        else:
            state.running = False


def key_up(state: ViewerState, key: str) -> None:
    state.held.discard(key.upper())


def focus_lost(state: ViewerState) -> None:
    """The window lost focus: its key-up events will not come, so nothing stays held."""
    state.held.clear()
    state.mouse_look_button = False


def scroll(state: ViewerState, dy: float) -> None:
    """Scroll up (dy > 0) zooms in: a smaller field of view."""
    state.fov = _clamp(state.fov - ZOOM_PER_NOTCH * float(dy), FOV_MIN, FOV_MAX)


def mouse_button(state: ViewerState, button: str, pressed: bool) -> None:
    if button.upper() == "RIGHT":
        state.mouse_look_button = bool(pressed)


def click(state: ViewerState, x: int, y: int) -> None:
    """A left click on pixel (x, y) of the frame (from its top-left): show that pixel's
    history, or hide it when it is the pixel already shown.  Ignored during mouse look,
    whose cursor is hidden."""
    if state.looking:
        return
    pixel = (int(x), int(y))
    state.inspect = None if state.inspect == pixel else pixel


def mouse_move(state: ViewerState, dx: float, dy: float) -> None:
    """The cursor moved by (dx, dy) pixels (y down, as windows count).  Turns the camera
    only while mouse look is on (M, or the right mouse button held)."""
    if not state.looking:
        return
    state.yaw = (state.yaw + MOUSE_SENSITIVITY * float(dx) + 180.0) % 360.0 - 180.0
    state.pitch = _clamp(state.pitch - MOUSE_SENSITIVITY * float(dy), -PITCH_LIMIT, PITCH_LIMIT)


def resize(state: ViewerState, width: int, height: int) -> None:
    """The framebuffer's new size; zero (minimised) pauses rendering."""
    state.width, state.height = max(int(width), 0), max(int(height), 0)


def take_requests(state: ViewerState) -> list:
    r, state.requests = state.requests, []
    return r


# --- held keys, once per frame ------------------------------------------------------------

def _axis(held, plus, minus) -> float:
    return (1.0 if plus in held else 0.0) - (1.0 if minus in held else 0.0)


def update(state: ViewerState, dt: float) -> None:
    """Apply the held keys for ``dt`` seconds (clamped to MAX_DT): rates are per second,
    so speed does not depend on the frame rate."""
    dt = _clamp(float(dt), 0.0, MAX_DT)
    if dt == 0.0:
        return
    held = state.held
    step = state.speed * dt

    fwd, side, up = _axis(held, "W", "S"), _axis(held, "D", "A"), _axis(held, "E", "Q")
    if fwd or side or up:
        hf, r = state.hfront(), state.right()
        state.position = tuple(
            p + step * (fwd * hf[i] + side * r[i]) + (step * up if i == 1 else 0.0)
            for i, p in enumerate(state.position)
        )

    lx, ly, lz = _axis(held, "L", "J"), _axis(held, "O", "U"), _axis(held, "K", "I")
    if lx or ly or lz:
        x, y, z = state.light_position
        state.light_position = (x + step * lx, y + step * ly, z + step * lz)

    if state.selected == "shininess":
        s = _axis(held, "UP", "DOWN")
        if s:
            f = state.shininess_factor * 2.0 ** (s * SHININESS_DOUBLINGS * dt)
            state.shininess_factor = _clamp(f, SHININESS_MIN / SHININESS_MAX, SHININESS_MAX)
        return

    channels = [i for i, c in enumerate(CHANNELS) if c in held]
    if not channels:
        return
    comp = state.selected
    colour_dir = _axis(held, "UP", "DOWN")
    if colour_dir:
        c = list(state.light_colour(comp))
        for i in channels:
            c[i] = _clamp(c[i] + colour_dir * COLOUR_RATE * dt, COLOUR_MIN, COLOUR_MAX)
        setattr(state, f"light_{comp}", tuple(c))
    coef_dir = _axis(held, "RIGHT", "LEFT")
    if coef_dir:
        o = list(state.offset(comp))
        span = COEFFICIENT_MAX - COEFFICIENT_MIN
        for i in channels:
            o[i] = _clamp(o[i] + coef_dir * COEFFICIENT_RATE * dt, -span, span)
        setattr(state, f"{comp}_offset", tuple(o))


# --- to the renderer ----------------------------------------------------------------------

def edited_coefficient(base, offset) -> tuple:
    """One object's coefficient after the shared offset (unchanged where the offset is 0)."""
    return tuple(float(b) if o == 0.0 else _clamp(float(b) + o, COEFFICIENT_MIN, COEFFICIENT_MAX)
                 for b, o in zip(base, offset))


def edited_shininess(base, factor) -> float:
    if factor == 1.0:
        return float(base)
    return _clamp(float(base) * factor, SHININESS_MIN, SHININESS_MAX)


def apply_to_scene(state: ViewerState, scene, draws=None) -> None:
    """Write the state into ``scene`` (camera, light, shading, size) and, if given, into
    the prepared ``draws`` in place: the light marker's model matrix and colour, and every
    lit draw's material (from the material it had when first seen here, kept on the draw
    as ``base_material``; ``material_edits`` records the edits its material has)."""
    from softxenon import transforms
    from softxenon.scene import Camera, MaterialParams

    scene.camera = Camera(position=tuple(state.position), target=state.target(), up=(0.0, 1.0, 0.0),
                          fov=float(state.fov), near=float(state.near), far=float(state.far))
    scene.light = replace(scene.light, position=tuple(state.light_position),
                          ambient=tuple(state.light_ambient), diffuse=tuple(state.light_diffuse),
                          specular=tuple(state.light_specular))
    scene.shading = state.shading
    if not state.paused:
        scene.size = (int(state.width), int(state.height))
    if draws is None:
        return
    edits = (tuple(state.ambient_offset), tuple(state.diffuse_offset), tuple(state.specular_offset),
             state.shininess_factor)
    for d in draws:
        if d.unlit:
            if d.name == "light":
                d.model = transforms.translate(state.light_position)
                d.colour = tuple(state.light_diffuse)
            continue
        base = getattr(d, "base_material", None)
        if base is None:
            base = d.base_material = d.material
        elif getattr(d, "material_edits", None) == edits:
            continue  # this material already has these edits (the viewer calls this every frame)
        d.material = MaterialParams(
            ambient=edited_coefficient(base.ambient, state.ambient_offset),
            diffuse=edited_coefficient(base.diffuse, state.diffuse_offset),
            specular=edited_coefficient(base.specular, state.specular_offset),
            shininess=edited_shininess(base.shininess, state.shininess_factor),
        )
        d.material_edits = edits


def render_key(state: ViewerState) -> tuple:
    """Everything a frame depends on: the viewer re-renders only when this changes."""
    return (tuple(state.position), state.yaw, state.pitch, state.fov, tuple(state.light_position),
            state.light_ambient, state.light_diffuse, state.light_specular, state.ambient_offset,
            state.diffuse_offset, state.specular_offset, state.shininess_factor, state.shading,
            state.width, state.height)
