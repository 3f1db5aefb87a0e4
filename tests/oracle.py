"""An independent, deliberately plain evaluator of single pixel centres.

It shares no code with phongref's renderer: the camera basis, the ray–shape
hits and Foley's equations are written out again here, one ray at a time, in
float64 Python arithmetic. Tests compare phongref's images against it at
chosen pixels.
"""

from __future__ import annotations

import math

import numpy as np

Vec = tuple[float, float, float]


def sub(a: Vec, b: Vec) -> Vec:
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def add(a: Vec, b: Vec) -> Vec:
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def mul(a: Vec, s: float) -> Vec:
    return (a[0] * s, a[1] * s, a[2] * s)


def vdot(a: Vec, b: Vec) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a: Vec, b: Vec) -> Vec:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def unit(a: Vec) -> Vec:
    return mul(a, 1.0 / math.sqrt(vdot(a, a)))


def pixel_ray(scene, i: float, j: float) -> tuple[Vec, Vec]:
    """Ray through film position (row i, column j) in pixel units (centre: +0.5).

    Built from a right-handed (u, v, w) basis with w pointing backwards, the
    textbook way, not from Mitsuba's look_at matrix.
    """
    cam, r = scene.camera, scene.render
    w = unit(sub(cam.origin, cam.target))
    u = unit(cross(cam.up, w))  # image right
    v = cross(w, u)  # image up
    half = math.tan(math.radians(cam.fov) / 2)
    x = (2 * j / r.width - 1) * half
    y = (1 - 2 * i / r.height) * half * r.height / r.width
    return tuple(map(float, cam.origin)), unit(add(add(mul(u, x), mul(v, y)), mul(w, -1.0)))


def _hit_sphere(o: Vec, d: Vec, obj) -> float | None:
    oc = sub(o, obj.center)
    b = vdot(oc, d)
    c = vdot(oc, oc) - obj.radius**2
    disc = b * b - c
    if disc < 0:
        return None
    for t in (-b - math.sqrt(disc), -b + math.sqrt(disc)):
        if t > 1e-9:
            return t
    return None


def _rect_frame(obj) -> tuple[Vec, Vec, Vec, Vec]:
    m = obj.to_world
    p0 = (m[0][3], m[1][3], m[2][3])
    ex = (m[0][0], m[1][0], m[2][0])
    ey = (m[0][1], m[1][1], m[2][1])
    return p0, ex, ey, unit(cross(ex, ey))


def _hit_rectangle(o: Vec, d: Vec, obj) -> float | None:
    p0, ex, ey, n = _rect_frame(obj)
    denom = vdot(d, n)
    if denom == 0:
        return None
    t = vdot(sub(p0, o), n) / denom
    if t <= 1e-9:
        return None
    q = sub(add(o, mul(d, t)), p0)
    # Solve q = a·ex + b·ey (2×2 normal equations).
    exx, eyy, exy = vdot(ex, ex), vdot(ey, ey), vdot(ex, ey)
    qx, qy = vdot(q, ex), vdot(q, ey)
    det = exx * eyy - exy * exy
    a = (qx * eyy - qy * exy) / det
    b = (qy * exx - qx * exy) / det
    return t if abs(a) <= 1 and abs(b) <= 1 else None


#: The last mesh hit of :func:`_hit_mesh` per object id: (triangle, b1, b2), for normal_at.
_MESH_HITS: dict[int, tuple[int, float, float]] = {}


def _hit_mesh(o: Vec, d: Vec, obj) -> float | None:
    """Nearest triangle hit, brute force over every triangle in float64 (Möller–Trumbore)."""
    v = obj.vertices.astype(np.float64)
    f = obj.faces
    p0, e1, e2 = v[f[:, 0]], v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]
    D, O = np.asarray(d, np.float64), np.asarray(o, np.float64)
    pv = np.cross(D, e2)
    det = np.einsum("ij,ij->i", e1, pv)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / det
        tv = O - p0
        b1 = np.einsum("ij,ij->i", tv, pv) * inv
        qv = np.cross(tv, e1)
        b2 = (qv @ D) * inv
        t = np.einsum("ij,ij->i", e2, qv) * inv
    ok = (det != 0) & (b1 >= 0) & (b2 >= 0) & (b1 + b2 <= 1) & (t > 1e-9)
    if not ok.any():
        return None
    k = int(np.flatnonzero(ok)[np.argmin(t[ok])])
    _MESH_HITS[id(obj)] = (k, float(b1[k]), float(b2[k]))
    return float(t[k])


def _hit(o: Vec, d: Vec, obj) -> float | None:
    if obj.type == "sphere":
        return _hit_sphere(o, d, obj)
    if obj.type == "mesh":
        return _hit_mesh(o, d, obj)
    return _hit_rectangle(o, d, obj)


def nearest(scene, o: Vec, d: Vec) -> tuple[float, int] | None:
    """Nearest (t, object index) along a ray, or None."""
    best = None
    hits = {}
    for k, obj in enumerate(scene.objects):
        t = _hit(o, d, obj)
        if obj.type == "mesh" and t is not None:
            hits[id(obj)] = _MESH_HITS[id(obj)]
        if t is not None and (best is None or t < best[0]):
            best = (t, k)
    _MESH_HITS.update(hits)  # the camera ray's hits, not a later shadow ray's
    return best


def normal_at(obj, p: Vec) -> Vec:
    """The shading normal: a mesh's interpolated vertex normal at its last hit."""
    if obj.type == "sphere":
        return unit(sub(p, obj.center))
    if obj.type == "mesh":
        k, b1, b2 = _MESH_HITS[id(obj)]
        n = obj.normals[obj.faces[k]].astype(np.float64)
        return unit(tuple((1 - b1 - b2) * n[0] + b1 * n[1] + b2 * n[2]))
    return _rect_frame(obj)[3]


def geometric_normal(obj, p: Vec) -> Vec:
    """The surface's own normal (a mesh triangle's winding normal), for offsetting shadow rays."""
    if obj.type == "mesh":
        k = _MESH_HITS[id(obj)][0]
        v = obj.vertices[obj.faces[k]].astype(np.float64)
        return unit(tuple(np.cross(v[1] - v[0], v[2] - v[0])))
    return normal_at(obj, p)


def shade_ray(scene, o: Vec, d: Vec) -> tuple[float, float, float]:
    """Foley eq. 16.15 plus emission and depth cueing, written out for one ray.

    On a flat mesh the model is evaluated at the hit triangle's centroid with
    its face normal; on a Gouraud mesh at its three vertices with their
    vertex normals, blended by the hit's barycentrics; elsewhere at the hit.
    """
    hit = nearest(scene, o, d)
    if hit is None:
        return tuple(scene.render.background)
    t, k = hit
    obj = scene.objects[k]
    eye = tuple(map(float, scene.camera.origin))
    if obj.type == "mesh" and obj.shading in ("flat", "gouraud"):
        tri, b1, b2 = _MESH_HITS[id(obj)]
        f = obj.faces[tri]
        v = obj.vertices[f].astype(np.float64)
        if obj.shading == "flat":
            c = tuple((v[0] + v[1] + v[2]) / 3)
            n = unit(tuple(np.cross(v[1] - v[0], v[2] - v[0])))
            return point_radiance(scene, obj, c, n, n, unit(sub(eye, c)))
        corners = []
        for i in range(3):
            p = tuple(v[i])
            n = unit(tuple(obj.normals[f[i]].astype(np.float64)))
            corners.append(point_radiance(scene, obj, p, n, n, unit(sub(eye, p))))
        return tuple((1 - b1 - b2) * corners[0][c] + b1 * corners[1][c] + b2 * corners[2][c] for c in range(3))
    p = add(o, mul(d, t))
    return point_radiance(scene, obj, p, normal_at(obj, p), geometric_normal(obj, p), mul(d, -1.0))


def point_radiance(scene, obj, p: Vec, N: Vec, Ng: Vec, V: Vec) -> tuple[float, float, float]:
    """The local model at point p of obj, shading normal N, geometric normal Ng, towards the viewer V."""
    mat = scene.materials[obj.material]
    if vdot(N, V) < 0:
        N = mul(N, -1.0)  # two-sided surfaces
    to_eye = sub(p, tuple(map(float, scene.camera.origin)))
    eye_dist = math.sqrt(vdot(to_eye, to_eye))
    out = []
    for c in range(3):
        I = mat.ki[c] + scene.ambient[c] * mat.ka * mat.Od[c]
        for light in scene.lights:
            if light.type == "point":
                to_l = sub(light.position, p)
                dist = math.sqrt(vdot(to_l, to_l))
                L = mul(to_l, 1 / dist)
                att = light.attenuation
                if att.kind == "none":
                    fatt = 1.0
                elif att.kind == "inverse_square":
                    fatt = 1 / dist**2
                else:
                    c1, c2, c3 = att.c
                    fatt = min(1 / (c1 + c2 * dist + c3 * dist**2), 1.0)
            else:
                L = unit(mul(light.direction, -1.0))
                dist, fatt = math.inf, 1.0
            NL = vdot(N, L)
            if NL <= 0:
                continue
            if scene.render.shadows:  # leave along the geometric normal, to the light's side
                side = 1e-7 if vdot(Ng, L) >= 0 else -1e-7
                blocker = nearest(scene, add(p, mul(Ng, side)), L)
                if blocker is not None and blocker[0] < dist:
                    continue
            if mat.lobe == "phong":
                R = sub(mul(N, 2 * NL), L)
                cos_lobe = vdot(R, V)
            else:
                cos_lobe = vdot(N, unit(add(L, V)))
            spec = mat.ks * mat.Os[c] * max(cos_lobe, 0.0) ** mat.n
            I += fatt * light.intensity[c] * (mat.kd * mat.Od[c] * NL + spec)
        cue = scene.depth_cue
        if cue is not None:
            if eye_dist <= cue.near:
                so = cue.s_near
            elif eye_dist >= cue.far:
                so = cue.s_far
            else:
                so = cue.s_far + (eye_dist - cue.far) * (cue.s_near - cue.s_far) / (cue.near - cue.far)
            I = so * I + (1 - so) * cue.colour[c]
        out.append(I)
    return (out[0], out[1], out[2])


def robust_pixel(scene, i: int, j: int, eps: float = 0.05) -> bool:
    """Whether rays around the pixel centre all hit the same object with the
    same set of lit/shadowed lights (so float32 vs float64 cannot disagree)."""

    def signature(di: float, dj: float):
        o, d = pixel_ray(scene, i + 0.5 + di, j + 0.5 + dj)
        hit = nearest(scene, o, d)
        if hit is None:
            return None
        t, k = hit
        p = add(o, mul(d, t))
        lit = []
        N0 = normal_at(scene.objects[k], p)
        Ng = geometric_normal(scene.objects[k], p)
        prim = _MESH_HITS.get(id(scene.objects[k]), (None,))[0] if scene.objects[k].type == "mesh" else None
        for light in scene.lights:
            L = (unit(sub(light.position, p)) if light.type == "point"
                 else unit(mul(light.direction, -1.0)))
            N = N0
            if vdot(N, mul(d, -1.0)) < 0:
                N = mul(N, -1.0)
            blocked = False
            if scene.render.shadows:
                b = nearest(scene, add(p, mul(Ng, 1e-7 if vdot(Ng, L) >= 0 else -1e-7)), L)
                far = (math.dist(light.position, p) if light.type == "point" else math.inf)
                blocked = b is not None and b[0] < far
            lit.append((vdot(N, L) > 0, blocked))
        return k, prim, tuple(lit)

    ref = signature(0, 0)
    return all(signature(di, dj) == ref for di in (-eps, eps) for dj in (-eps, eps))


# --- a scene whose centre pixel has a closed form ----------------------------

#: Material of :func:`tilted_light_scene`: ka = 0, so only the light counts.
TILTED_MATERIAL = {"kd": 0.3, "ks": 0.6, "n": 10.0, "Od": [1.0, 0.5, 0.25], "Os": [1.0, 1.0, 1.0]}


def tilted_light_scene(lobe: str, theta_deg: float) -> dict:
    """A square facing the eye, lit by a directional light θ off its normal.

    The centre pixel of the 9×9 image (1 spp) looks straight down the axis at
    the origin of the square, so there N = V = +z and L = (sin θ, 0, cos θ):
    N·L = R·V = cos θ while N·H = cos(θ/2). Returns the scene mapping.
    """
    th = math.radians(theta_deg)
    return {
        "render": {"width": 9, "height": 9, "spp": 1},
        "camera": {"origin": [0.0, 0.0, 3.0], "target": [0.0, 0.0, 0.0], "up": [0.0, 1.0, 0.0], "fov": 40.0},
        "lights": [{"type": "directional", "direction": [-math.sin(th), 0.0, -math.cos(th)],
                    "intensity": [1.0, 1.0, 1.0]}],
        "materials": {"m": {**TILTED_MATERIAL, "lobe": lobe}},
        "objects": [{"type": "rectangle", "material": "m", "transform": [{"scale": 2.0}]}],
    }


def tilted_light_centre(lobe: str, theta_deg: float) -> tuple[float, float, float]:
    """The closed form at that centre pixel: ``kd·Od·cos θ + ks·Os·c^n``,
    ``c = cos θ`` (Phong's R·V) or ``cos(θ/2)`` (Blinn's N·H)."""
    th = math.radians(theta_deg)
    m = TILTED_MATERIAL
    lobe_cos = math.cos(th) if lobe == "phong" else math.cos(th / 2)
    return tuple(m["kd"] * od * math.cos(th) + m["ks"] * os_ * lobe_cos ** m["n"]
                 for od, os_ in zip(m["Od"], m["Os"], strict=True))
