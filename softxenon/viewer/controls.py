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
      + UP / DOWN    raise / lower that channel of the LIGHT's colour (0..2), 0.05 a tap
      + RIGHT / LEFT raise / lower that channel of the MATERIAL coefficient (0..1), 0.02 a tap
    KP_0 + UP / DOWN raise / lower shininess, x1.25 a tap                 (* also 0)
    * F              switch Phong / Gouraud
    * V              the next buffer view: shaded, depth, normals, ..., shaded (softxenon/views.py)
    * M              toggle mouse look (or hold the right mouse button)
    * H / F1         help overlay
    * P / F12        save a screenshot PNG
    * left click     the pixel's history beside it (softxenon.pixel_history); a click on
                     the same pixel, or ESCAPE, hides it
    * ESCAPE         hide the pixel history if it is shown, else quit

The component keys select: the selection stays until another component key is pressed,
so holding KP_1 while pressing R and UP (the report's chord) works, and so does pressing
KP_1 once and then R + UP.

A tap is a step: an arrow's key-down changes the value it edits by one visible step at
once (a colour by 0.05, a coefficient by 0.02, shininess x1.25 or /1.25); held longer than
REPEAT_DELAY (0.35 s), it then moves on continuously, like a key repeat, at rates that
make a one-second hold move a colour or a coefficient by about 0.5 and shininess by about
x2.  So a tap shorter than the delay is exactly one step, whatever the frame rate.  The
arrow is the key that steps: hold the component and colour keys first (the report's
chord reads in that order).  Camera and light keys move continuously from the first frame.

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
COLOUR_STEP = 0.05         # one tap of Up/Down: a light colour channel
COEFFICIENT_STEP = 0.02    # one tap of Right/Left: a material coefficient channel
SHININESS_STEP = 1.25      # one tap of Up/Down with shininess selected: x1.25 or /1.25
REPEAT_DELAY = 0.35        # seconds an arrow is held before it moves continuously
COLOUR_RATE = 0.7          # colour units per second, held past the delay
COEFFICIENT_RATE = 0.75    # coefficient units per second, held past the delay
SHININESS_DOUBLINGS = 1.0  # shininess doubles (or halves) per second, held past the delay
ARROWS = {"UP": 1.0, "DOWN": -1.0, "RIGHT": 1.0, "LEFT": -1.0}  # the keys that edit values

SELECT_KEYS = {"KP_1": "ambient", "KP_2": "diffuse", "KP_3": "specular", "KP_0": "shininess",
               "1": "ambient", "2": "diffuse", "3": "specular", "0": "shininess"}
SHADING_KEYS = ("F",)
VIEW_KEYS = ("V",)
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
    ("R G B + Up/Down", "light colour channel (0.05 a tap)"),
    ("R G B + Right/Left", "material coefficient (0.02 a tap)"),
    ("KP0 + Up/Down", "shininess (or 0; x1.25 a tap)"),
    ("F", "Phong / Gouraud"),
    ("V", "next buffer view (depth, normals, ...)"),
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
    view: str = "shaded"       # "shaded" or a buffer view (softxenon/views.py: CYCLE)
    selected: str = "ambient"  # a COMPONENTS entry or "shininess"
    # the window
    width: int = 800
    height: int = 600
    held: set = field(default_factory=set)
    held_time: dict = field(default_factory=dict)  # arrow -> seconds it has been held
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
    if key in ARROWS:
        state.held_time[key] = 0.0
        _edit(state, key, tap=True)
    elif key in SELECT_KEYS:
        state.selected = SELECT_KEYS[key]
    elif key in SHADING_KEYS:
        state.shading = "gouraud" if state.shading == "phong" else "phong"
    elif key in VIEW_KEYS:
        from softxenon.views import next_view
        state.view = next_view(state.view)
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
    state.held_time.pop(key.upper(), None)


def focus_lost(state: ViewerState) -> None:
    """The window lost focus: its key-up events will not come, so nothing stays held."""
    state.held.clear()
    state.held_time.clear()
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
    so speed does not depend on the frame rate.  An arrow moves its value only for the
    part of its hold past REPEAT_DELAY (its key-down already made one step)."""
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

    for key, t in state.held_time.items():  # past the repeat delay, an arrow moves on
        beyond = t + dt - max(t, REPEAT_DELAY)
        state.held_time[key] = t + dt
        if beyond > 0.0:
            _edit(state, key, tap=False, seconds=beyond)


def _edit(state: ViewerState, arrow: str, tap: bool, seconds: float = 0.0) -> None:
    """What ``arrow`` edits (the selection and the held colour keys say what), moved by
    one step (``tap``) or by its rate for ``seconds``, then clamped to its range."""
    sign = ARROWS[arrow]
    vertical = arrow in ("UP", "DOWN")
    if state.selected == "shininess":
        if vertical:
            f = SHININESS_STEP ** sign if tap else 2.0 ** (sign * SHININESS_DOUBLINGS * seconds)
            state.shininess_factor = _clamp(state.shininess_factor * f, SHININESS_MIN / SHININESS_MAX,
                                            SHININESS_MAX)
        return
    channels = [i for i, c in enumerate(CHANNELS) if c in state.held]
    comp = state.selected
    if vertical:  # the light's colour
        c = list(state.light_colour(comp))
        for i in channels:
            c[i] = _clamp(c[i] + sign * (COLOUR_STEP if tap else COLOUR_RATE * seconds), COLOUR_MIN, COLOUR_MAX)
        setattr(state, f"light_{comp}", tuple(c))
    else:  # the materials' coefficient offset
        o = list(state.offset(comp))
        span = COEFFICIENT_MAX - COEFFICIENT_MIN
        for i in channels:
            o[i] = _clamp(o[i] + sign * (COEFFICIENT_STEP if tap else COEFFICIENT_RATE * seconds), -span, span)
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
