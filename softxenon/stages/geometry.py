"""The geometry pictures: model, world, view and clip space, screen triangles, the fill rule."""

from __future__ import annotations

import math

import numpy as np

from softxenon.errors import SoftxenonError
from softxenon.raster.conventions import GUARD_BAND, SUBPIXEL
from softxenon.stages.canvas import Canvas, Fit, label, mesh_edges, triangle_edges, wire
from softxenon.stages.captions import NO_SHARED_EDGE
from softxenon.stages.context import clip_draw, object_points, stage_image, transform


def model_space(ctx, shared):
    """Every mesh of the scene in its own coordinates, one cell each."""
    from softxenon.transforms import look_at

    scene, res = ctx.scene, ctx.renderer.resources
    paths = []
    for obj in scene.objects:
        if obj.mesh not in paths:
            paths.append(obj.mesh)
    if scene.light.marker is not None and scene.light.marker not in paths:
        paths.append(scene.light.marker)
    W, H = ctx.width, ctx.height
    n = max(len(paths), 1)
    cols = max(range(1, n + 1), key=lambda c: (min(W / c, H / math.ceil(n / c)), -(math.ceil(n / c) * c - n)))
    rows = math.ceil(n / cols)
    cw, ch = W / cols, H / rows
    canvas = Canvas(W, H)
    inspect = look_at((0.55, 0.45, 1.0), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0))  # an orthographic 3/4 view
    for i, path in enumerate(paths):
        mesh = res.mesh(path)
        pos = mesh.vertices[:, :3].astype(np.float64)
        v = transform(inspect, pos)                     # the mesh's own coordinates, turned
        radius = float(np.linalg.norm(pos, axis=1).max()) if len(pos) else 1.0
        axes = transform(inspect, np.eye(3) * radius * 0.6)
        pts = np.vstack([v[:, :2], [[0.0, 0.0]], axes[:, :2]])
        x0, y0 = (i % cols) * cw, (i // cols) * ch
        fit = Fit(pts, x0, y0 + ch * 0.1, cw, ch * 0.9, margin=0.1)
        wire(canvas, fit, v[:, :2], v[:, 2], mesh_edges(mesh.indices), (200, 205, 215))
        canvas.axes(fit(np.zeros(2)), fit(axes[:, :2]))
        canvas.text((x0 + cw / 2, y0 + 3), path.name, anchor="ma", size=max(9, round(ch / 14)))
        canvas.text((x0 + cw / 2, y0 + ch - 3), f"{len(pos)} v, {len(mesh.indices) // 3} t, r {radius:.2g}",
                    (160, 160, 170), anchor="md", size=max(8, round(ch / 17)))
        if i % cols:
            canvas.line((x0, y0), (x0, y0 + ch), (60, 62, 75))
        if i >= cols:
            canvas.line((x0, y0), (x0 + cw, y0), (60, 62, 75))
    return stage_image("model_wireframe", canvas.image())


def _frustum_world(ctx, depth):
    """The camera's frustum cut at eye distance ``depth``: 8 world-space corners (near 4, far 4),
    from the corners of the NDC cube through the inverse of projection * view."""
    cam = ctx.scene.camera
    from softxenon.transforms import perspective
    P = perspective(cam.fov, ctx.width / ctx.height, cam.near, depth)
    corners = np.array([[x, y, z] for z in (-1, 1) for x, y in ((-1, -1), (1, -1), (1, 1), (-1, 1))], np.float64)
    h = transform(np.linalg.inv(P @ ctx.view), corners)
    return h[:, :3] / h[:, 3:4]


# the frustum's 12 edges between the corners _frustum_world returns
FRUSTUM_EDGES = [(0, 1), (1, 2), (2, 3), (3, 0), (4, 5), (5, 6), (6, 7), (7, 4), (0, 4), (1, 5), (2, 6), (3, 7)]


def _fit_set(ctx, world):
    """Which objects the world and view pictures are framed on: not the backdrops (an object
    more than 4 times the median size, like a starfield quad, is drawn but not framed on)."""
    radii = {name: float(np.ptp(p, axis=0).max()) for name, p in world.items()}
    med = float(np.median(list(radii.values()))) if radii else 1.0
    return [name for name, r in radii.items() if r <= 4 * med] or list(radii)


def _world_points(ctx):
    """Each object's vertices in world space and its edges, over all its parts."""
    world, edges = {}, {}
    for name, draws in ctx.objects:
        world[name] = object_points(draws)[:, :3]
        first = np.cumsum([0] + [len(d.vertices) for d in draws[:-1]])  # each part's first vertex
        edges[name] = mesh_edges(np.concatenate([d.indices.astype(np.int64) + f for d, f in zip(draws, first)]))
    return world, edges


def world_space(ctx, shared):
    """The objects placed by their model matrices, the camera's frustum and the light, seen
    from above and behind the camera."""
    from softxenon.transforms import look_at

    W, H = ctx.width, ctx.height
    cam = ctx.scene.camera
    world, edges = _world_points(ctx)
    framed = _fit_set(ctx, world)
    # eye distance of the farthest framed object: the frustum is drawn that deep
    fwd = np.subtract(cam.target, cam.position)
    fwd /= np.linalg.norm(fwd)
    depth = max(float(((world[n] - cam.position) @ fwd).max()) for n in framed) * 1.1 if framed else cam.far
    depth = min(max(depth, cam.near * 2), cam.far)
    frustum = _frustum_world(ctx, depth)
    pts = np.vstack([world[n] for n in framed] + [frustum, [cam.position]])
    centre = (pts.min(axis=0) + pts.max(axis=0)) / 2
    # an observer above, to the right of and behind the camera, looking at the middle
    right = np.cross(fwd, cam.up)
    right /= np.linalg.norm(right)
    eye = centre + right * 1.0 + np.array([0.0, 1.0, 0.0]) * 0.9 - fwd * 0.55
    observer = look_at(eye, centre, (0.0, 1.0, 0.0))
    allv = transform(observer, pts)
    fit = Fit(allv[:, :2], 0, 0, W, H, margin=0.06)
    canvas = Canvas(W, H)
    # the world axes at the origin
    o = transform(observer, np.zeros((1, 3)))[0, :2]
    unit = 0.12 * float(np.ptp(pts, axis=0).max())
    canvas.axes(fit(o), fit(transform(observer, np.eye(3) * unit)[:, :2]))
    for name, p in world.items():
        v = transform(observer, p)
        wire(canvas, fit, v[:, :2], v[:, 2], edges[name], ctx.colour_of(name))
    f2 = fit(transform(observer, frustum)[:, :2])
    for a, b in FRUSTUM_EDGES:
        canvas.line(f2[a], f2[b], (255, 255, 255), width=1.0)
    camp = fit(transform(observer, np.array([cam.position]))[0, :2])
    canvas.dot(camp, 3, (255, 255, 255))
    canvas.text((camp[0] + 5, camp[1] + 4), "camera", box=True)
    lp = fit(transform(observer, np.array([ctx.scene.light.position]))[0, :2])
    canvas.dot(lp, 3, (255, 240, 120))
    canvas.text((lp[0] + 5, lp[1] - 4), "light", (255, 240, 120), anchor="ld", box=True)
    for i, name in enumerate(framed[:8]):
        canvas.text((4, 4 + i * (canvas.text_size + 2)), name, ctx.colour_of(name), box=True)
    shared["frustum_depth"] = depth
    return stage_image("world_wireframe", canvas.image(), near=cam.near, depth=depth, far=cam.far)


def view_space(ctx, shared):
    """The objects after the view matrix, seen from above: the camera at the origin."""
    W, H = ctx.width, ctx.height
    cam = ctx.scene.camera
    world, edges = _world_points(ctx)
    view = {name: transform(ctx.view, p)[:, :3] for name, p in world.items()}
    framed = _fit_set(ctx, world)
    depth = shared.get("frustum_depth") or max(-float(view[n][:, 2].min()) for n in framed)
    tan_x = math.tan(math.radians(cam.fov) / 2) * W / H
    # top-down plan: x to the right, -z (the view direction) up the picture
    wedge = np.array([[0.0, 0.0], [-tan_x * depth, depth], [tan_x * depth, depth]])
    pts = np.vstack([np.c_[view[n][:, 0], -view[n][:, 2]] for n in framed] + [wedge])
    fit = Fit(pts, 0, 0, W, H, margin=0.06)
    canvas = Canvas(W, H)
    for name, p in view.items():
        wire(canvas, fit, np.c_[p[:, 0], -p[:, 2]], p[:, 1], edges[name], ctx.colour_of(name))
    w2 = fit(wedge)
    canvas.line(w2[0], w2[1], (255, 255, 255))
    canvas.line(w2[0], w2[2], (255, 255, 255))
    near = fit(np.array([[-tan_x * cam.near, cam.near], [tan_x * cam.near, cam.near]]))
    canvas.line(near[0], near[1], (255, 255, 255), width=1.5)
    o = w2[0]
    unit = 0.12 * float(np.ptp(pts, axis=0).max()) * fit.s
    canvas.line(o, (o[0] + unit, o[1]), (255, 80, 80), width=1.5)
    canvas.text((o[0] + unit + 3, o[1]), "x", (255, 80, 80), anchor="lm")
    canvas.line(o, (o[0], o[1] - unit), (90, 140, 255), width=1.5)
    canvas.text((o[0] + 3, o[1] - unit), "-z (looking)", (90, 140, 255), anchor="lm")
    canvas.dot(o, 3, (255, 255, 255))
    canvas.text((o[0] - 5, o[1]), "camera (0, 0, 0)", anchor="rm", box=True)
    lv = transform(ctx.view, np.array([ctx.scene.light.position]))[0]
    lp = fit(np.array([lv[0], -lv[2]]))
    canvas.dot(lp, 3, (255, 240, 120))
    canvas.text((lp[0] + 5, lp[1]), "light", (255, 240, 120), anchor="lm", box=True)
    canvas.text((W - 4, 4), "view space, from above (y towards you)", anchor="ra", box=True)
    return stage_image("view_wireframe", canvas.image())


def clip_space(ctx, shared):
    """The clip stage's counts on the real scene and, with the near plane pushed through the
    nearest object, a picture of what the stage does when something does cross a plane."""
    from softxenon.transforms import perspective

    W, H = ctx.width, ctx.height
    cam = ctx.scene.camera
    real = _clip_counts(ctx)
    demo_near = _demo_near(ctx)
    counts, fills, outlines, dropped = _clip_demo(ctx, perspective(cam.fov, W / H, demo_near, cam.far))
    canvas = Canvas(W, H, background=(8, 9, 14))
    span = 1.3  # the picture shows NDC x, y in [-span, span]
    fit = Fit(np.array([[-span, -span], [span, span]]), 0, 0, W, H, margin=0.0)
    fit.sx, fit.sy = W / (2 * span), H / (2 * span)  # NDC's square is the screen's rectangle
    for tri in outlines:
        canvas.triangle(fit(tri), (150, 155, 165), width=0.4)
    for tri in dropped:
        canvas.triangle(fit(tri), (70, 110, 255), width=0.4)
    for tri in fills:
        canvas.polygon(fit(tri), fill=(255, 60, 60, 120), outline=(255, 90, 90, 255))
    box = fit(np.array([[-1.0, 1.0], [1.0, -1.0]]))
    canvas.rect(box[0][0], box[0][1], box[1][0], box[1][1], (255, 255, 255), width=1.5)
    canvas.text((box[0][0] + 3, box[0][1] + 3), "|x|, |y| <= w: the viewport", box=True)
    legend = [((150, 155, 165), f"passed whole: {counts['whole']}"),
              ((255, 110, 110), f"cut by a plane: {counts['cut']} -> {counts['pieces']} new"),
              ((110, 140, 255), f"dropped (all outside one plane): {counts['dropped']}")]
    for i, (col, s) in enumerate(legend):
        canvas.text((4, H - 4 - (len(legend) - 1 - i) * (canvas.text_size + 3)), s, col, anchor="ld", box=True)
    canvas.text((W - 4, 4), f"NDC x/w, y/w; near plane moved to w = {demo_near:.3g}", anchor="ra", box=True)
    return stage_image("clip_space", canvas.image(), extra=dict(real=real, demo=counts, demo_near=demo_near),
                       passed=real["out"], triangles=real["tris"], made=real["made"], near=cam.near,
                       guard_band=GUARD_BAND, demo_near=demo_near, **counts)


def _clip_counts(ctx):
    """What clip_triangles does to the scene as it is: triangles in, out, and made by cutting."""
    real = dict(tris=0, out=0, made=0)
    for d in ctx.draws:
        clip, tris, n = clip_draw(ctx.projection @ ctx.view @ d.model, d)
        real["tris"] += len(d.indices) // 3
        real["made"] += int((tris >= n).any(axis=1).sum())
        real["out"] += len(tris)
    return real


def _demo_near(ctx):
    """A near plane that cuts something: through the middle (in w) of the nearest lit object."""
    best_w = None
    for _, draws in ctx.objects:
        if draws[0].unlit:
            continue
        c = object_points(draws, ctx.projection @ ctx.view)
        wv = c[:, 3][c[:, 3] > 0]
        if len(wv) and (best_w is None or np.median(wv) < best_w):
            best_w = float(np.median(wv))
    near = ctx.scene.camera.near
    return best_w if best_w and best_w > near else near


def _clip_demo(ctx, projection):
    """The clip stage with ``projection``: its counts, and the triangles in NDC x, y that it
    made by cutting, passed on whole, and dropped (those in front of the eye)."""
    from softxenon.raster.clip import outcode

    counts = dict(whole=0, cut=0, pieces=0, dropped=0)
    fills, outlines, dropped = [], [], []
    for d in ctx.draws:
        clip, tris, n = clip_draw(projection @ ctx.view @ d.model, d)
        ndc = clip[:, :2] / np.where(np.abs(clip[:, 3:4]) > 1e-12, clip[:, 3:4], 1e-12)
        tri_in = np.asarray(d.indices, np.int64).reshape(-1, 3)
        codes = np.array([outcode(clip, i) for i in range(n)], np.int64)
        c = codes[tri_in]
        wholly_out = (c[:, 0] & c[:, 1] & c[:, 2]) != 0
        crossing = ((c[:, 0] | c[:, 1] | c[:, 2]) != 0) & ~wholly_out
        counts["dropped"] += int(wholly_out.sum())
        counts["cut"] += int(crossing.sum())
        counts["whole"] += int(((c[:, 0] | c[:, 1] | c[:, 2]) == 0).sum())
        made = (tris >= n).any(axis=1)
        counts["pieces"] += int(made.sum())
        infront = (clip[:n, 3] > 0)
        for t in tri_in[wholly_out]:
            if infront[t].all():
                dropped.append(ndc[t])
        for k, t in enumerate(tris):
            (fills if made[k] else outlines).append(ndc[t])
    return counts, fills, outlines, dropped


def screen_triangles(ctx, shared):
    """Setup: each triangle a flat random colour, through the debug program's FLAT mode,
    and a zoomed crop that shows the top-left fill rule on a shared edge."""
    W, H = ctx.width, ctx.height
    keys = _triangle_colours(sum(len(d.indices) // 3 for d in ctx.draws))
    rgb = np.stack([(keys >> 16) & 255, (keys >> 8) & 255, keys & 255], axis=1).astype(np.float32) / 255
    pipe, stats, flat = _draw_flat(ctx, rgb)
    setup_counts = _setup_counts(ctx)
    image = pipe.framebuffer.to_image()
    # which triangle drew each pixel (framebuffer rows, bottom-up)
    fb = np.rint(pipe.framebuffer.color * 255).astype(np.int64)
    key_img = (fb[..., 0] << 16) | (fb[..., 1] << 8) | fb[..., 2]
    order = np.argsort(keys)
    pos = np.clip(np.searchsorted(keys[order], key_img), 0, len(keys) - 1)
    ids = np.where(keys[order][pos] == key_img, order[pos], -1)

    zoom = max(3, W // 20)
    cw, ch = math.ceil(W / zoom), math.ceil(H / zoom)
    choice = _pick_shared_edge(ctx, flat, ids, cw, ch)
    zoomed = _fill_rule_zoom(ctx, choice, ids, image, zoom, cw, ch)
    canvas = Canvas(W, H, image=image)
    if choice is not None:
        x0, y0 = choice["crop"]
        canvas.rect(x0 - 0.5, H - y0 - ch - 0.5, x0 + cw + 0.5, H - y0 + 0.5, (255, 255, 255), width=1.5)
        canvas.text((x0 + cw + 3, H - y0 - ch / 2), "zoomed next", anchor="lm", box=True)
    main = stage_image("screen_triangles", canvas.image(), extra=dict(stats=stats, setup=setup_counts),
                       subpixel=SUBPIXEL, clipped=stats.triangles_clipped, set_up=stats.triangles_set_up,
                       back=setup_counts["back"], fragments=stats.fragments)
    return [main, zoomed]


def _triangle_colours(total):
    """``total`` different 24-bit colours, none too dark, in a fixed random order."""
    rng = np.random.default_rng(7)
    keys = np.unique(rng.integers(0, 1 << 24, size=3 * total + 64))
    keys = keys[(((keys >> 16) & 255) + ((keys >> 8) & 255) + (keys & 255)) > 180]
    keys = rng.permutation(keys)[:total]
    if len(keys) < total:
        raise SoftxenonError("too many triangles for one colour each")
    return keys


def _draw_flat(ctx, rgb):
    """The scene through the Pipeline, triangle t of the frame in colour rgb[t]: the pipeline,
    its summed DrawStats, and per draw (its first triangle id, its clip positions)."""
    from softxenon.raster.pipeline import DrawStats, Pipeline
    from softxenon.shaders.debug import DEBUG, FLAT, debug_uniforms

    pipe = Pipeline(ctx.width, ctx.height)
    pipe.clear(ctx.scene.background)
    first = 0
    stats = DrawStats()
    flat = {}
    for di, d in enumerate(ctx.draws):
        t = len(d.indices) // 3
        verts = np.ascontiguousarray(d.vertices[d.indices])   # un-indexed: 3 vertices per triangle
        verts[:, 5:8] = np.repeat(rgb[first:first + t], 3, axis=0)  # FLAT reads the colour here
        idx = np.arange(3 * t, dtype=np.uint32)
        s = pipe.draw(DEBUG, verts, idx, debug_uniforms(ctx.uniforms(d), FLAT), ctx.texture(d))
        for f in ("vertices", "triangles_in", "triangles_clipped", "triangles_set_up", "fragments"):
            setattr(stats, f, getattr(stats, f) + getattr(s, f))
        flat[di] = (first, transform(ctx.projection @ ctx.view @ d.model, d.vertices[:, :3]))
        first += t
    return pipe, stats, flat


def _setup_counts(ctx):
    """The clip and setup stages by hand on every draw, without culling and with back faces
    culled: how many triangles setup keeps, and how many of them face away."""
    from softxenon.raster.setup import CULL_BACK, CULL_NONE, setup_triangles, triangle_buffers

    W, H = ctx.width, ctx.height
    counts = dict(kept=0, back=0)
    for d in ctx.draws:
        clip, tris, n = clip_draw(ctx.projection @ ctx.view @ d.model, d)
        n_tris = len(tris)
        out = triangle_buffers(len(clip), n_tris)
        kept = setup_triangles(tris, n_tris, clip, W, H, CULL_NONE, out)
        front = setup_triangles(tris, n_tris, clip, W, H, CULL_BACK, out)
        counts["kept"] += kept
        counts["back"] += kept - front
    return counts


def _pick_shared_edge(ctx, flat, ids, cw, ch):
    """A long edge shared by two visible triangles, with a crop around its middle that the
    two fill as much as possible."""
    W, H = ctx.width, ctx.height
    best, best_score = None, -1.0
    for di, d in enumerate(ctx.draws):
        if d.unlit:
            continue
        first, clip = flat[di]
        e = triangle_edges(d.indices)
        owner = np.tile(np.arange(len(e) // 3), 3)
        key = e[:, 0] * (len(clip) + 1) + e[:, 1]  # an edge shared by two triangles: one key twice
        o = np.argsort(key, kind="stable")
        same = key[o][1:] == key[o][:-1]
        i1, i2 = o[:-1][same], o[1:][same]
        if len(i1) == 0:
            continue
        a, b = e[i1, 0], e[i1, 1]
        w = clip[:, 3]
        ok = (w[a] > 0) & (w[b] > 0)
        safe_w = np.where(w > 0, w, 1)
        win = np.c_[(clip[:, 0] / safe_w + 1) * 0.5 * W, (clip[:, 1] / safe_w + 1) * 0.5 * H]
        length = np.linalg.norm(win[a] - win[b], axis=1) * ok
        cand = np.nonzero(length > 2)[0]
        cand = cand[np.argsort(-length[cand])][:150]
        for k in cand:
            ta, tb = first + owner[i1[k]], first + owner[i2[k]]
            for f in (0.5, 0.35, 0.65, 0.2, 0.8):  # crops centred at points along the edge
                cx, cy = win[a[k]] + f * (win[b[k]] - win[a[k]])
                x0, y0 = int(round(cx - cw / 2)), int(round(cy - ch / 2))
                if x0 < 0 or y0 < 0 or x0 + cw > W or y0 + ch > H:
                    continue
                region = ids[y0:y0 + ch, x0:x0 + cw]
                fa, fb_ = (region == ta).mean(), (region == tb).mean()
                score = min(fa, fb_) * 2 + min(length[k] / math.hypot(cw, ch), 1.0) * 0.5
                if min(fa, fb_) > 0.15 and score > best_score:
                    best_score = score
                    best = dict(draw=di, tris=(owner[i1[k]], owner[i2[k]]), ids=(ta, tb), crop=(x0, y0),
                                edge=(a[k], b[k]))
    return best


def _fill_rule_zoom(ctx, choice, ids, image, zoom, cw, ch):
    """The picture of the shared edge ``choice``: a crop of ``image`` (the flat-colour frame,
    top-down), ``zoom`` times larger, with the pixel grid, the centres and the exact edges."""
    W, H = ctx.width, ctx.height
    if choice is None:
        img = np.zeros((H, W, 3), np.uint8)
        return stage_image("fill_rule_zoom", label(img, "no shared edge big enough on screen"),
                           text=NO_SHARED_EDGE)
    x0, y0 = choice["crop"]
    d = ctx.draws[choice["draw"]]
    pair = np.asarray(d.indices, np.int32).reshape(-1, 3)[list(choice["tris"])]
    corners = _snapped_corners(ctx, d, pair)
    a, b, both = _coverage_alone(ctx, d, pair)
    crop = image[H - y0 - ch:H - y0, x0:x0 + cw]
    cv = Canvas(cw * zoom, ch * zoom, image=np.repeat(np.repeat(crop, zoom, axis=0), zoom, axis=1))

    def to_px(p):  # window (x, y up) -> zoomed picture
        return ((p[0] - x0) * zoom, (y0 + ch - p[1]) * zoom)

    for i in range(1, cw):
        cv.line((i * zoom, 0), (i * zoom, ch * zoom), (0, 0, 0), width=0.5)
    for j in range(1, ch):
        cv.line((0, j * zoom), (cw * zoom, j * zoom), (0, 0, 0), width=0.5)
    for j in range(ch):
        for i in range(cw):
            px, py = x0 + i, y0 + j
            colour = (255, 255, 255) if ids[py, px] in choice["ids"] else (110, 110, 110)
            cv.dot(to_px((px + 0.5, py + 0.5)), max(1.0, zoom / 10), colour)
    for tri in corners:
        p = [to_px(corner) for corner in tri]
        cv.triangle(p, (0, 0, 0), width=2.5)
        cv.triangle(p, (255, 255, 255), width=1.0)
    cv.text((4, 4), f"{zoom}x: pixel grid, centres (dots), exact edges (white)", box=True)
    cv.text((4, ch * zoom - 4), f"drawn alone, A covers {a} and B {b} pixels: {both} by both",
            anchor="ld", box=True)
    img = cv.image()[:H, :W]  # cw * zoom >= W and ch * zoom >= H
    return stage_image("fill_rule_zoom", img, extra=dict(covered=(a, b), overlap=both, crop=(x0, y0, cw, ch),
                                                         zoom=zoom),
                       width=cw, height=ch, zoom=zoom, subpixel=SUBPIXEL, a=a, b=b, both=both)


def _snapped_corners(ctx, d, pair):
    """The triangles ``pair`` of draw ``d`` through the real setup stage: each one's corners
    in window pixels (y up), snapped to the subpixel grid; (kept, 3, 2)."""
    from softxenon.raster.setup import CULL_NONE, setup_triangles, triangle_buffers

    n = len(d.vertices)
    clip = np.zeros((n, 4))
    clip[:] = transform(ctx.projection @ ctx.view @ d.model, d.vertices[:, :3])
    out = triangle_buffers(n, 2)
    kept = setup_triangles(pair, 2, clip, ctx.width, ctx.height, CULL_NONE, out)
    win_xy, vid = out.win_xy, out.vid
    return win_xy[vid[:kept]] / SUBPIXEL


def _coverage_alone(ctx, d, pair):
    """Each of the two triangles ``pair`` drawn alone: the pixel centres A covers, B covers,
    and both cover."""
    from softxenon.raster.pipeline import Pipeline
    from softxenon.shaders.debug import DEBUG, FLAT, debug_uniforms

    alone = Pipeline(ctx.width, ctx.height)
    masks = []
    for tri in pair:
        alone.clear((0.0, 0.0, 0.0))
        verts = np.ascontiguousarray(d.vertices[tri])
        verts[:, 5:8] = 1.0
        alone.draw(DEBUG, verts, np.arange(3, dtype=np.uint32), debug_uniforms(ctx.uniforms(d), FLAT),
                   ctx.texture(d))
        masks.append(alone.framebuffer.color[..., 0] > 0.5)
    return int(masks[0].sum()), int(masks[1].sum()), int((masks[0] & masks[1]).sum())
