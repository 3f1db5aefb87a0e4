"""The ``classic`` integrator: Foley's local model summed over every emitter, with labels.

Defined against the current variant's base classes, so :func:`define` runs
after a variant is set (:func:`phongref.mitsuba.plugins.register`).
"""

from __future__ import annotations

from phongref.mitsuba.props import colour as _colour

__all__ = ["NAME", "define"]

NAME = "classic"


def define() -> type:
    """The integrator class for the current variant."""
    import drjit as dr
    import mitsuba as mi
    import numpy as np

    class ClassicIntegrator(mi.SamplingIntegrator):
        """Foley's local model summed exactly over every emitter (eq. 16.15 plus emission).

        ``L = ki + Ia·ka·Od + Σ_e fatt·Ip·f(wi, wo)``, then depth cueing. Mitsuba's
        built-in integrators sample one emitter at random; this one loops over all
        of them. Properties:

        - ``Ia`` (rgb): ambient intensity; ``background`` (rgb): missed rays.
        - ``shadows`` (bool): cast a shadow ray per light with ``scene.ray_test``.
        - ``fatt_<emitter id>`` (vector c1, c2, c3) and ``fatt_clamp_<emitter id>``
          (bool): ``fatt = [min](1/(c1 + c2·d + c3·d²), 1)`` for a point emitter,
          applied in place of Mitsuba's own 1/d². Emitters without it keep what
          Mitsuba returns (a directional light's irradiance, fatt = 1).
        - ``eye`` (point): the camera position, for depth-cue distances;
          ``depth_cue`` (bool) with ``dc_colour`` (rgb), ``dc_near``, ``dc_far``,
          ``dc_s_near``, ``dc_s_far`` (float).
        - ``label_lights`` (int): when given, the number of lights L, and each
          sample also returns its labels as AOVs (see ``phongref.native.film``):
          ``obj``, the index of the object hit (-1 for none, read off the
          shape's id ``object_<i>``), ``prim``, the triangle hit on one of the
          meshes listed in ``label_meshes`` (comma-separated shape ids; -1
          elsewhere), and ``sees_<j>`` for each light, 1 where
          light ``light_<j>`` reaches the sample (N·L > 0 and, with shadows,
          the shadow ray is not blocked), else 0.
        - ``flat_meshes``, ``gouraud_meshes`` (comma-separated shape ids): meshes
          shaded flat or Gouraud. Before each render the integrator evaluates
          the model above (with Mitsuba's BSDF, emitters and shadow rays) at
          each triangle's centroid with its face normal (flat) or each vertex
          with its vertex normal (Gouraud), V towards ``eye``, and stores the
          radiance in the mesh attribute ``face_color`` / ``vertex_color``. The
          mesh's ``area`` emitter reads it with ``mesh_attribute``; a camera
          ray that hits such a mesh returns that radiance (constant per
          triangle, or interpolated by Mitsuba's barycentrics) and nothing
          else. These emitters are never sampled as lights: only delta
          emitters (point, directional) are.
        - ``terms`` (comma-separated names, see ``phongref.native.terms``):
          each sample also returns each term of the model as three AOVs
          (``<name>.R/G/B``, after the labels): ``emission``, ``ambient``,
          ``diffuse_<j>`` and ``specular_<j>`` per light (the BSDF's
          components 0 and 1 alone, with the light's fatt and shadow ray),
          ``depth_cue`` (the fog's share; the others dimmed by so),
          ``reflected`` and ``transmitted`` (Whitted: the camera hit's
          reflected and refracted subtrees) and ``background``. Flat and
          Gouraud meshes store each term at their evaluation points too
          (mesh attributes ``face_t<k>`` / ``vertex_t<k>``).
        """

        def __init__(self, props: mi.Properties) -> None:
            mi.SamplingIntegrator.__init__(self, props)
            self.Ia = _colour(props, "Ia", 0.0)
            self.background = _colour(props, "background", 0.0)
            self.shadows = bool(props.get("shadows", False))
            self.eye = mi.Point3f(props.get("eye", mi.ScalarPoint3f(0.0)))
            self.depth_cue = bool(props.get("depth_cue", False))
            self.dc_colour = _colour(props, "dc_colour", 0.0)
            self.dc_near = float(props.get("dc_near", 0.0))
            self.dc_far = float(props.get("dc_far", 1.0))
            self.dc_s_near = float(props.get("dc_s_near", 1.0))
            self.dc_s_far = float(props.get("dc_s_far", 0.0))
            self.fatt: dict[str, tuple[float, float, float, bool]] = {}
            for key in props.keys():
                if key.startswith("fatt_") and not key.startswith("fatt_clamp_"):
                    emitter = key[len("fatt_"):]
                    c1, c2, c3 = (float(x) for x in props[key])
                    self.fatt[emitter] = (c1, c2, c3, bool(props.get(f"fatt_clamp_{emitter}", False)))
            self.whitted = bool(props.get("whitted", False))
            self.max_depth = int(props.get("max_depth", 5))
            self.min_weight = float(props.get("min_weight", 0.0))
            self.label_lights = int(props.get("label_lights", -1))
            self.term_names = list(filter(None, str(props.get("terms", "")).split(",")))
            self.label_meshes = set(filter(None, str(props.get("label_meshes", "")).split(",")))
            self.baked = {mode: set(filter(None, str(props.get(f"{mode}_meshes", "")).split(",")))
                          for mode in ("flat", "gouraud")}
            # Bump-mapped materials: bumpmap BSDF id → the token of the classic_phong nested in it.
            self.bump_tokens = dict(item.split("=", 1) for item in
                                    filter(None, str(props.get("bump_bsdfs", "")).split(",")))
            self._bumps = []  # (bumpmap BSDF, its classic_phong), found when a render starts
            # Bump-mapped shapes: shape id → (W, H, su, sv) of the height map, for the cell label.
            self.bump_cells = {}
            for item in filter(None, str(props.get("bump_cells", "")).split(",")):
                key, dims = item.split("=", 1)
                w, h, su, sv, nearest, mesh = dims.split(":")
                self.bump_cells[key] = (int(w), int(h), float(su), float(sv), nearest == "1", mesh == "1")

        def _lights(self, scene):
            # Only delta emitters are lights: the area emitters of flat and Gouraud meshes only
            # show their stored radiance to camera rays (sampling them segfaults in scalar).
            return [e for e in scene.emitters()
                    if not mi.has_flag(e.flags(), mi.EmitterFlags.Surface)]

        def _light(self, scene, emitter, si, bsdf, ctx, active, parts=False):
            ds, spec = emitter.sample_direction(si, mi.Point2f(0.5), active)
            # A point light exactly at the point has no direction (0/0): it adds nothing, as natively.
            active = active & (ds.pdf != 0) & (ds.dist > 0)
            poly = self.fatt.get(emitter.id())
            if poly is not None:
                c1, c2, c3, clamp = poly
                d = ds.dist
                fatt = dr.rcp(c1 + c2 * d + c3 * d * d)
                if clamp:
                    fatt = dr.minimum(fatt, 1.0)
                # Mitsuba's point emitter already divided by d²: undo it, use fatt.
                spec = spec * (d * d) * fatt
            wo = si.to_local(ds.d)
            f = bsdf.eval(ctx, si, wo, active)
            contrib = f * spec
            split = []
            if parts:  # the diffuse and the specular component alone
                for component in (0, 1):
                    one = mi.BSDFContext()
                    one.component = component
                    split.append(bsdf.eval(one, si, wo, active) * spec)
            # N·L as the two-sided BSDF sees it (N turned towards the viewer).
            sees = active & (mi.Frame3f.cos_theta(wo)
                             * dr.select(mi.Frame3f.cos_theta(si.wi) < 0, -1.0, 1.0) > 0)
            if self.shadows:
                occluded = scene.ray_test(si.spawn_ray_to(ds.p), active)
                contrib = dr.select(occluded, 0.0, contrib)
                split = [dr.select(occluded, 0.0, c) for c in split]
                sees = dr.select(occluded, False, sees)  # never ~mask: scalar masks are bools
            if parts:
                return dr.select(active, contrib, 0.0), sees, [dr.select(active, c, 0.0) for c in split]
            return dr.select(active, contrib, 0.0), sees

        def _labels(self, scene, si, valid, seen):
            """The sample's labels as AOVs: object index, triangle index, then one 0/1 per light."""
            if self.label_lights < 0:
                return []
            obj, prim = self.object_labels(scene, si, valid)
            return [obj, prim] + [mi.Float(dr.select(seen.get(j, False), 1.0, 0.0))
                                  for j in range(self.label_lights)]

        def object_labels(self, scene, si, valid):
            """Each hit's object index (-1: none) and prim label (a mesh's triangle, a map's cell)."""
            obj = mi.Float(-1.0)
            prim = mi.Float(-1.0)
            for shape in scene.shapes():
                index = float(shape.id().rsplit("_", 1)[1])
                if dr.is_jit_v(mi.Float):
                    hit = valid & (si.shape == mi.ShapePtr(shape))
                else:  # scalar: the shape itself (None on a miss)
                    hit = bool(valid) and si.shape is not None and si.shape.id() == shape.id()
                obj = dr.select(hit, index, obj)
                if shape.id() in self.label_meshes:  # Mitsuba's rectangle is a mesh too: not these
                    prim = dr.select(hit, mi.Float(si.prim_index), prim)
                if shape.id() in self.bump_cells:  # the map's texel cell (see native labels)
                    w, h, su, sv, nearest, mesh = self.bump_cells[shape.id()]
                    half = 0.0 if nearest else 0.5  # a nearest map's texels, a bilinear one's cells
                    x = dr.floor(si.uv.x * su * w - half)
                    y = dr.floor(si.uv.y * sv * h - half)
                    if mesh:  # the triangle joins in: its tangents jump at its edges
                        tri = mi.Float(si.prim_index % 16)
                        cell = (x - 1024 * dr.floor(x / 1024)) + 1024 * (y - 1024 * dr.floor(y / 1024)) \
                            + 1048576 * tri
                    else:
                        cell = (x - 4096 * dr.floor(x / 4096)) + 4096 * (y - 4096 * dr.floor(y / 4096))
                    prim = dr.select(hit, cell, prim)
            return obj, prim

        def attribute(self, bsdf, name, si, valid, size):
            """A classic_phong attribute at ``si`` (``size`` 1 or 3), through bump and normal maps.

            bumpmap and normalmap do not answer attributes (0 in llvm, an error
            in scalar): the classic BSDF nested in them does.
            """
            method = "eval_attribute_3" if size == 3 else "eval_attribute_1"
            if not dr.is_jit_v(mi.Float):
                if bsdf is None:
                    return mi.Color3f(0.0) if size == 3 else mi.Float(0.0)
                source = next((c for b, c in self._bumps if bsdf.id() == b.id()), bsdf)
                return getattr(source, method)(name, si, valid)
            value = getattr(bsdf, method)(name, si, valid)
            for bump, classic in self._bumps:
                own = valid & (bsdf == mi.BSDFPtr(bump))
                value = dr.select(own, getattr(classic, method)(name, si, own), value)
            return value

        def _radiance(self, scene, si, bsdf, valid, terms=None):
            """The local model at ``si`` (emission, ambient, lights, depth cueing) and the light labels.

            ``terms``, a dict, receives the local terms by name (see ``terms`` above).
            """
            ctx = mi.BSDFContext()
            ki = self.attribute(bsdf, "ki", si, valid, 3)
            ka = self.attribute(bsdf, "ka", si, valid, 1)
            Od = self.attribute(bsdf, "Od", si, valid, 3)
            ambient = self.Ia * ka * Od
            L = ki + ambient
            if terms is not None:
                terms["emission"], terms["ambient"] = ki, ambient
            seen = {}
            for emitter in self._lights(scene):
                j = int(emitter.id().rsplit("_", 1)[1])  # the light's index, read off the id light_<j>
                if terms is not None:
                    contrib, sees, (terms[f"diffuse_{j}"], terms[f"specular_{j}"]) = self._light(
                        scene, emitter, si, bsdf, ctx, valid, parts=True)
                else:
                    contrib, sees = self._light(scene, emitter, si, bsdf, ctx, valid)
                L += contrib
                if self.label_lights >= 0:
                    seen[j] = dr.select(valid, sees, False)
            if self.depth_cue:
                dist = dr.norm(si.p - self.eye)
                w = dr.clip((dist - self.dc_near) / (self.dc_far - self.dc_near), 0.0, 1.0)
                so = self.dc_s_near + w * (self.dc_s_far - self.dc_s_near)
                L = so * L + (1.0 - so) * self.dc_colour
                if terms is not None:
                    for name in list(terms):
                        terms[name] = so * terms[name]
                    terms["depth_cue"] = (1.0 - so) * self.dc_colour
            return L, seen

        def _stored(self, scene, si, valid):
            """Where a camera ray hits a flat or Gouraud mesh: the radiance its area emitter reads."""
            if dr.is_jit_v(mi.Float):
                own = valid & si.shape.is_emitter()
            else:
                own = bool(valid) and si.shape.is_emitter()
                if not own:
                    return False, mi.Color3f(0.0)
            # The area emitter is one-sided (zero where cos θ_i ≤ 0); phongref's surfaces are
            # two-sided and the stored radiance holds for either side: evaluate it as seen from the front.
            front = mi.SurfaceInteraction3f(si)
            front.wi = mi.Vector3f(si.wi.x, si.wi.y, dr.abs(si.wi.z))
            return own, si.emitter(scene).eval(front, own)

        def sample(self, scene, sampler, ray, medium=None, active=True):
            if self.whitted:
                from phongref.mitsuba.integrators.whitted import sample_whitted

                return sample_whitted(self, scene, ray, active)
            si = scene.ray_intersect(ray, active)
            valid = si.is_valid()
            if not dr.is_jit_v(mi.Float) and not valid:
                # scalar variants: si.bsdf() on a miss would crash.
                return (mi.Spectrum(self.background), True,
                        self._labels(scene, si, False, {}) + self.term_aovs({}, False))
            terms = {} if self.term_names else None
            L, seen = self._radiance(scene, si, si.bsdf(ray), valid, terms)
            if self.baked["flat"] or self.baked["gouraud"]:
                own, stored = self._stored(scene, si, valid)
                L = dr.select(own, stored, L)
                # Their lights' visibility was decided at the evaluation points, not here.
                seen = {j: dr.select(own, False, s) for j, s in seen.items()}
                if terms is not None:
                    self._stored_terms(scene, si, valid, terms)
            L = dr.select(valid, L, self.background)
            return mi.Spectrum(L), True, self._labels(scene, si, valid, seen) + self.term_aovs(terms, valid)

        def term_aovs(self, terms, valid):
            """The terms as AOVs, three per name of ``term_names`` (0 where a term is missing)."""
            if not self.term_names:
                return []
            out = []
            for name in self.term_names:
                if name == "background":
                    value = dr.select(valid, mi.Color3f(0.0), self.background)
                else:
                    value = dr.select(valid, mi.Color3f(terms.get(name, 0.0)), mi.Color3f(0.0))
                out += [mi.Float(value[k]) for k in range(3)]
            return out

        def _stored_terms(self, scene, si, valid, terms):
            """Where a camera ray hits a flat or Gouraud mesh: each term as stored at its evaluation
            points."""
            for shape in scene.shapes():
                mode = "flat" if shape.id() in self.baked["flat"] else (
                    "gouraud" if shape.id() in self.baked["gouraud"] else None)
                if mode is None:
                    continue
                if dr.is_jit_v(mi.Float):
                    own = valid & (si.shape == mi.ShapePtr(shape))
                else:
                    own = bool(valid) and si.shape is not None and si.shape.id() == shape.id()
                    if not own:
                        continue
                prefix = "face" if mode == "flat" else "vertex"
                for k, name in enumerate(self.term_names):
                    if name in ("background", "reflected", "transmitted"):
                        continue
                    stored = shape.eval_attribute_3(f"{prefix}_t{k}", si, own)
                    terms[name] = dr.select(own, stored, mi.Color3f(terms.get(name, 0.0)))

        def render(self, scene, sensor=0, seed=0, spp=0, develop=True, evaluate=True):
            # The base class's render re-enters this override once (the binding dispatches
            # virtually): bake on the outer call only.
            outer = not getattr(self, "_rendering", False)
            if outer:
                self.bake(scene)
            self._rendering = True
            try:
                return mi.SamplingIntegrator.render(self, scene, sensor, seed, spp, develop, evaluate)
            finally:
                self._rendering = not outer

        def bake(self, scene) -> None:
            """Store the model's radiance at the evaluation points of every flat and Gouraud mesh.

            Also finds the classic BSDF nested in each bump-mapped material.
            """
            from phongref.mitsuba.bsdfs.classic_phong import REGISTRY

            self._bumps = []
            for shape in scene.shapes():
                bsdf = shape.bsdf()
                # Each instance (a mesh built from arrays holds its own copy of its material's BSDF).
                if (bsdf is not None and bsdf.id() in self.bump_tokens
                        and not any(b is bsdf for b, _ in self._bumps)):
                    self._bumps.append((bsdf, REGISTRY[self.bump_tokens[bsdf.id()]]))
            for shape in scene.shapes():
                for mode, attribute in (("flat", "face_color"), ("gouraud", "vertex_color")):
                    if shape.id() in self.baked[mode]:
                        values, terms = self._evaluate_points(scene, shape, mode)
                        self._store(shape, attribute, values)
                        prefix = attribute.split("_")[0]
                        for k, name in enumerate(self.term_names):
                            self._store(shape, f"{prefix}_t{k}", terms.get(name, np.zeros_like(values)))

        @staticmethod
        def _store(shape, attribute, values):
            """Set (or add) the mesh attribute ``attribute`` to interleaved RGB ``values``."""
            if shape.has_attribute(attribute):
                params = mi.traverse(shape)
                params[attribute] = type(params[attribute])(values)
                params.update()
            else:  # a mesh loaded from a PLY file without it, or a term's
                shape.add_attribute(attribute, 3, mi.Float(values) if dr.is_jit_v(mi.Float)
                                    else values.tolist())

        def _evaluate_points(self, scene, mesh, mode):
            """The model at a mesh's centroids (flat) or vertices (Gouraud): interleaved RGB, float32,
            and with ``term_names`` each local term the same way (a dict by name)."""
            count = mesh.face_count() if mode == "flat" else mesh.vertex_count()
            if dr.is_jit_v(mi.Float):
                terms = {} if self.term_names else None
                L = self._radiance_at(scene, mesh, mode, dr.arange(mi.UInt32, count), terms)
                flat = {name: np.array(dr.ravel(mi.Color3f(v) + dr.zeros(mi.Color3f, count)),
                                       dtype=np.float32) for name, v in (terms or {}).items()}
                return np.array(dr.ravel(L), dtype=np.float32), flat
            # scalar variants: one point at a time
            rows, per_term = [], {}
            for index in range(count):
                terms = {} if self.term_names else None
                rows.append(list(self._radiance_at(scene, mesh, mode, index, terms)))
                for name, v in (terms or {}).items():
                    per_term.setdefault(name, []).append(list(mi.Color3f(v)))
            return (np.array(rows, dtype=np.float32).ravel(),
                    {name: np.array(v, dtype=np.float32).ravel() for name, v in per_term.items()})

        def _radiance_at(self, scene, mesh, mode, index, terms=None):
            if dr.is_jit_v(mi.Float):
                si = dr.zeros(mi.SurfaceInteraction3f, dr.width(index))
            else:
                si = dr.zeros(mi.SurfaceInteraction3f)
            textured = mesh.has_vertex_texcoords()
            if mode == "flat":
                face = mesh.face_indices(index)
                # Times 1/3 (not / 3): the same in every variant, and as the native renderer forms it.
                third = 1.0 / 3.0
                p = (mesh.vertex_position(face[0]) + mesh.vertex_position(face[1])
                     + mesh.vertex_position(face[2])) * third
                n = mesh.face_normal(index)
                si.prim_index = index
                if textured:  # the centroid's uv, for textures
                    si.uv = (mesh.vertex_texcoord(face[0]) + mesh.vertex_texcoord(face[1])
                             + mesh.vertex_texcoord(face[2])) * third
            else:
                p = mesh.vertex_position(index)
                n = dr.normalize(mesh.vertex_normal(index))
                if textured:
                    si.uv = mesh.vertex_texcoord(index)
            si.p, si.n, si.t = p, n, 0.0
            si.sh_frame = mi.Frame3f(n)
            si.wi = si.to_local(dr.normalize(self.eye - p))
            L, _ = self._radiance(scene, si, mesh.bsdf(), True, terms)
            return L

        def aov_names(self):
            names = []
            if self.label_lights >= 0:
                names = ["obj", "prim"] + [f"sees_{j}" for j in range(self.label_lights)]
            return names + [f"{name}.{c}" for name in self.term_names for c in "RGB"]

        def to_string(self):
            return f"ClassicIntegrator[Ia={self.Ia}, shadows={self.shadows}, depth_cue={self.depth_cue}]"

    return ClassicIntegrator
