"""Whitted ray tracing (1980) in the ``classic`` integrator, written with Mitsuba's own machinery.

``sample_whitted`` traces a wavefront: at each depth every live ray is
intersected with ``scene.ray_intersect``, shaded by the integrator's local
model (``classic_phong`` with every delta emitter and ``ray_test`` shadow
rays), its contribution added into its camera sample with
``dr.scatter_reduce``, and the hits that reflect or transmit spawn the next
depth's rays, kept with ``dr.compress`` (the unrolled recursion would cost
2^depth). Reflection and Snell's law are written out in drjit from the
equations (Whitted 1980, Hecht's Fresnel), about the shading normal turned
to face the ray; entering or leaving is decided by the geometric normal
``si.n``; new rays leave from ``si.p`` offset along ``±si.n`` as
``SurfaceInteraction3f.spawn_ray`` offsets them. The scalar variants run the
same steps one ray at a time from a stack.

Labels (``label_lights`` given): the camera ray's object and lights, and in
the ``prim`` column the ray-tree sum of :mod:`phongref.native.whitted`
(each node's hash of its place in the tree, object, triangle and lights seen,
summed mod 2²⁴), formed in drjit's ``UInt32``.
"""

from __future__ import annotations

import threading

__all__ = ["sample_whitted"]

_LABEL_MODULUS = 1 << 24
_RAY_EPSILON = 1500 * 2.0 ** -24  # Mitsuba's math::RayEpsilon<float>


def _node_hash(dr, mi, path, obj, prim, bits):
    """The native node_hash in drjit's UInt32 (wrapping) arithmetic.

    In scalar variants ``mi.UInt32`` is a Python int, which does not wrap:
    each product is masked to 32 bits there, or ``h >> 15`` would bring the
    high bits down into the label.
    """
    if not dr.is_jit_v(mi.Float):
        m = 0xFFFFFFFF
        h = (int(path) * 0x9E3779B1) & m
        h ^= ((int(obj) + 1) * 0x85EBCA77) & m
        h ^= ((int(prim) + 1) * 0xC2B2AE3D) & m
        h ^= (int(bits) * 0x27D4EB2F) & m
        h ^= h >> 15
        return h % _LABEL_MODULUS
    U = mi.UInt32
    h = U(path) * U(0x9E3779B1)
    h ^= U(mi.Int32(obj) + 1) * U(0x85EBCA77)
    h ^= U(mi.Int32(prim) + 1) * U(0xC2B2AE3D)
    h ^= U(bits) * U(0x27D4EB2F)
    h ^= h >> 15
    return h % U(_LABEL_MODULUS)


def _children(integrator, si, bsdf, d, valid, dr, mi):
    """Reflected and refracted directions and weights at each hit (weights 0 where there is no child)."""
    kr = integrator.attribute(bsdf, "kr", si, valid, 3)
    kt = integrator.attribute(bsdf, "kt", si, valid, 3)
    ior = integrator.attribute(bsdf, "ior", si, valid, 1)
    fresnel = integrator.attribute(bsdf, "fresnel", si, valid, 1) > 0.5
    n = si.sh_frame.n
    n = dr.select(dr.dot(n, -d) < 0, -n, n)  # the shading normal turned to face the ray
    entering = dr.dot(si.n, d) <= 0
    eta = dr.select(entering, dr.rcp(ior), ior)
    cos_i = -dr.dot(d, n)
    R = dr.normalize(d + 2.0 * cos_i * n)
    sin2_t = eta * eta * dr.maximum(0.0, 1.0 - cos_i * cos_i)
    tir = sin2_t > 1.0
    cos_t = dr.safe_sqrt(1.0 - sin2_t)
    T = dr.normalize(eta * d + (eta * cos_i - cos_t) * n)
    c = dr.clip(cos_i, 0.0, 1.0)
    rs = (eta * c - cos_t) / (eta * c + cos_t)
    rp = (c - eta * cos_t) / (c + eta * cos_t)
    F = dr.select(tir, 1.0, 0.5 * (rs * rs + rp * rp))
    wr = dr.select(fresnel, mi.Color3f(F), kr)
    wt = dr.select(fresnel, mi.Color3f(1.0 - F), kt)
    wr = dr.select(tir, wr + wt, wr)
    wt = dr.select(tir, mi.Color3f(0.0), wt)
    return R, dr.select(valid, wr, 0.0), T, dr.select(valid, wt, 0.0)


def _take(kind, x, keep, size, dr, mi):
    """The lanes ``keep`` of a 3-vector ``x`` (each component widened to ``size`` first)."""
    return kind(*(dr.gather(mi.Float, x[k] + dr.zeros(mi.Float, size), keep) for k in range(3)))


def _spawn(si_p, si_n, direction, mi, dr):
    """``spawn_ray``'s origin: ``p`` off the surface along ±n by ``(1 + max|p|)·RayEpsilon``."""
    mag = (1.0 + dr.max(dr.abs(si_p))) * _RAY_EPSILON
    mag = dr.select(dr.dot(si_n, direction) < 0, -mag, mag)
    return mi.Ray3f(si_p + si_n * mag, direction)


def _check_ray_tree(integrator, samples, depth, rays, live, previous):
    """The native renderer's :func:`~phongref.native.whitted.check_ray_tree`, with Mitsuba's bytes per ray."""
    from phongref.memory import MITSUBA_BYTES_PER_WHITTED_RAY
    from phongref.native.whitted import check_ray_tree

    check_ray_tree(getattr(integrator, "source", ""), integrator.max_depth, integrator.min_weight, samples,
                   depth, rays, live, previous, MITSUBA_BYTES_PER_WHITTED_RAY, max_live=None)


def sample_whitted(integrator, scene, ray, active):
    """``(L, valid, aovs)`` of the camera rays ``ray`` by Whitted ray tracing (module doc)."""
    import drjit as dr
    import mitsuba as mi

    if not dr.is_jit_v(mi.Float):
        return _sample_scalar(integrator, scene, ray, active, dr, mi)
    labels = integrator.label_lights >= 0
    width = dr.width(ray.o)
    background = integrator.background
    L = dr.zeros(mi.Color3f, width)
    tree = dr.zeros(mi.UInt32, width)
    first_obj = mi.Float(-1.0)
    first_seen = {}
    sample = dr.arange(mi.UInt32, width)
    w = dr.full(mi.Color3f, 1.0, width)
    path = dr.full(mi.UInt32, 1, width)
    rays = mi.Ray3f(ray)
    terms = {} if integrator.term_names else None  # the camera hit's local terms (depth 0)
    subtrees = [dr.zeros(mi.Color3f, width), dr.zeros(mi.Color3f, width)]  # reflected, transmitted
    first_valid = mi.Bool(False)
    rays_made = width  # the trees' rays so far, for _check_ray_tree

    def add_to_subtree(value, branch):
        # Each ray's gain to its camera sample's reflected (branch 0) or transmitted subtree.
        for b in (0, 1):
            dr.scatter_reduce(dr.ReduceOp.Add, subtrees[b], value, sample, active=(branch == b))

    for depth in range(integrator.max_depth + 1):
        si = scene.ray_intersect(rays, True)
        valid = si.is_valid()
        bsdf = si.bsdf(rays)
        local, seen = integrator._radiance(scene, si, bsdf, valid, terms if depth == 0 else None)
        gained = dr.select(valid, local, background) * w
        dr.scatter_reduce(dr.ReduceOp.Add, L, gained, sample)
        if terms is not None:
            if depth == 0:
                first_valid = valid
            else:
                add_to_subtree(gained, (path >> (depth - 1)) & 1)
        if labels:
            obj, prim = integrator.object_labels(scene, si, valid)
            bits = mi.UInt32(0)
            for j, s in seen.items():
                bits |= dr.select(s, mi.UInt32(1 << j), mi.UInt32(0))
            dr.scatter_reduce(dr.ReduceOp.Add, tree, _node_hash(dr, mi, path, obj, prim, bits), sample)
            if depth == 0:
                first_obj, first_seen = obj, seen
        R, wr, T, wt = _children(integrator, si, bsdf, rays.d, valid, dr, mi)
        kept = []
        for direction, weight, branch in ((R, wr, 0), (T, wt, 1)):
            carried = dr.max(weight * w)
            keep = dr.compress((carried > 0) & (carried >= integrator.min_weight))
            kept.append((direction, weight, branch, keep))
        # Refused before the next depth is gathered if the tree outgrows its budget or the memory.
        made = sum(dr.width(keep) for *_, keep in kept)
        _check_ray_tree(integrator, width, depth + 1, rays_made, made, dr.width(sample))
        rays_made += made
        parts = []
        for direction, weight, branch, keep in kept:
            if dr.width(keep) == 0:
                continue
            size = dr.width(rays.o)
            p = _take(mi.Point3f, si.p, keep, size, dr, mi)
            n = _take(mi.Normal3f, si.n, keep, size, dr, mi)
            dd = _take(mi.Vector3f, direction, keep, size, dr, mi)
            parts.append((_spawn(p, n, dd, mi, dr), _take(mi.Color3f, w * weight, keep, size, dr, mi),
                          dr.gather(mi.UInt32, sample, keep),
                          dr.gather(mi.UInt32, path, keep) * 2 + branch))
        if not parts:
            break
        if len(parts) == 1:
            rays, w, sample, path = parts[0]
        else:
            (ra, wa, sa, pa), (rb, wb, sb, pb) = parts
            rays = mi.Ray3f(mi.Point3f(*(dr.concat([ra.o[k], rb.o[k]]) for k in range(3))),
                            mi.Vector3f(*(dr.concat([ra.d[k], rb.d[k]]) for k in range(3))))
            w = mi.Color3f(*(dr.concat([wa[k], wb[k]]) for k in range(3)))
            sample, path = dr.concat([sa, sb]), dr.concat([pa, pb])
        if depth + 1 > integrator.max_depth:  # too deep: the background, weighted
            dr.scatter_reduce(dr.ReduceOp.Add, L, background * w, sample)
            if terms is not None:
                add_to_subtree(background * w, (path >> depth) & 1)
            break
        dr.eval(L, tree, rays, w, sample, path, subtrees)
    dr.eval(L, tree, subtrees)  # scattered into: evaluate before anything reads them
    aovs = []
    if labels:
        aovs = [first_obj, mi.Float(tree % _LABEL_MODULUS)] + [
            mi.Float(dr.select(first_seen.get(j, False), 1.0, 0.0)) for j in range(integrator.label_lights)]
    if terms is not None:
        terms["reflected"], terms["transmitted"] = subtrees
        aovs += integrator.term_aovs(terms, first_valid)
    return mi.Spectrum(L), True, aovs


_COUNTS_LOCK = threading.Lock()


def _sample_scalar(integrator, scene, ray, active, dr, mi):
    """The same, one ray at a time (scalar variants): a stack of (ray, weight, path, depth)."""
    from phongref.native.whitted import ray_budget

    labels = integrator.label_lights >= 0
    background = integrator.background
    L = mi.Color3f(0.0)
    tree = 0
    first_obj, first_seen = -1.0, {}
    terms = {} if integrator.term_names else None
    subtrees = [mi.Color3f(0.0), mi.Color3f(0.0)]  # reflected, transmitted
    first_valid = False
    stack = [(mi.Ray3f(ray), mi.Color3f(1.0), 1, 0)]
    # The ray budget of the native renderer, over the samples this integrator has traced so far.
    seen_samples, seen_rays = getattr(integrator, "_tree_counts", (0, 0))
    made, budget = 1, ray_budget(seen_samples + 1) - seen_rays
    while stack:
        rays, w, path, depth = stack.pop()
        if depth > integrator.max_depth:
            L += background * w
            subtrees[(path >> (depth - 1)) & 1] += background * w
            continue
        si = scene.ray_intersect(rays)
        valid = bool(si.is_valid())
        if not valid:
            gained = background * w
            seen = {}
        else:
            bsdf = si.bsdf(rays)
            local, seen = integrator._radiance(scene, si, bsdf, valid, terms if depth == 0 else None)
            gained = local * w
        L += gained
        if depth == 0:
            first_valid = valid
        else:
            subtrees[(path >> (depth - 1)) & 1] += gained
        if labels:
            obj, prim = integrator.object_labels(scene, si, valid) if valid else (-1.0, -1.0)
            bits = sum(1 << j for j, s in seen.items() if bool(s))
            tree += int(_node_hash(dr, mi, path, obj, prim, bits))
            if depth == 0:
                first_obj, first_seen = obj, seen
        if not valid:
            continue
        R, wr, T, wt = _children(integrator, si, bsdf, rays.d, valid, dr, mi)
        pushed = len(stack)
        for direction, weight, branch in ((T, wt, 1), (R, wr, 0)):
            child = w * weight
            if dr.max(child) > 0 and dr.max(child) >= integrator.min_weight:
                stack.append((_spawn(si.p, si.n, direction, mi, dr), child, path * 2 + branch, depth + 1))
        new = len(stack) - pushed
        if made + new > budget:  # the render's trees outgrow their budget (the stack bounds the memory)
            _check_ray_tree(integrator, seen_samples + 1, depth + 1, seen_rays + made, new, new)
        made += new
    with _COUNTS_LOCK:  # Mitsuba's scalar render calls sample() from several threads
        seen_samples, seen_rays = getattr(integrator, "_tree_counts", (0, 0))
        integrator._tree_counts = (seen_samples + 1, seen_rays + made)
    aovs = []
    if labels:
        aovs = [mi.Float(first_obj), mi.Float(tree % _LABEL_MODULUS)] + [
            mi.Float(1.0 if bool(first_seen.get(j, False)) else 0.0) for j in range(integrator.label_lights)]
    if terms is not None:
        terms["reflected"], terms["transmitted"] = subtrees
        aovs += integrator.term_aovs(terms, first_valid)
    return mi.Spectrum(L), True, aovs
