"""phongref's Mitsuba plugins: the ``classic_phong`` BSDF and ``classic`` integrator.

Everything here is computed by Mitsuba and drjit from Mitsuba's own
intersections and emitter queries; nothing calls the native renderer. The
models are written out again, in drjit, from the same equations (Foley et al.
§16.1–16.2), so a slip in either implementation shows as a difference.

Mitsuba is imported only when :func:`register` is called, after a variant
is set (see :func:`phongref.mitsuba.render.set_variant`).
"""

from __future__ import annotations

__all__ = ["register", "BSDF_NAME", "INTEGRATOR_NAME"]

BSDF_NAME = "classic_phong"
INTEGRATOR_NAME = "classic"


def _colour(props, name: str, default: float):
    import mitsuba as mi

    return mi.Color3f(props.get(name, mi.ScalarColor3f(default)))


def _define() -> tuple[type, type]:
    """Define the plugin classes against the current variant's base classes."""
    import drjit as dr
    import mitsuba as mi

    class ClassicPhongBSDF(mi.BSDF):
        """Foley's Phong (or Blinn) reflection, ``kd·Od·cos θ_o + ks·Os·(R·V)^n``.

        ``eval`` returns the value already multiplied by cos θ_o (N·L), as every
        Mitsuba BSDF does, and no 1/π: a ``point`` emitter of intensity Ip then
        gives ``Ip/d²·[kd·Od·(N·L) + ks·Os·(R·V)^n]``. The surface is two-sided:
        seen from behind, the frame is mirrored so N faces the viewer, like the
        native renderer. ``ki``, ``ka`` and ``Od`` are exposed as attributes for
        the ``classic`` integrator's emission and ambient terms.
        """

        def __init__(self, props: mi.Properties) -> None:
            mi.BSDF.__init__(self, props)
            self.ki = _colour(props, "ki", 0.0)
            self.ka = mi.Float(props.get("ka", 0.0))
            self.kd = mi.Float(props.get("kd", 0.0))
            self.ks = mi.Float(props.get("ks", 0.0))
            self.n = mi.Float(props.get("n", 1.0))
            self.Od = _colour(props, "Od", 1.0)
            self.Os = _colour(props, "Os", 1.0)
            self.lobe = props.get("lobe", "phong")
            if self.lobe not in ("phong", "blinn"):
                raise ValueError(f"classic_phong: lobe must be 'phong' or 'blinn', got {self.lobe!r}")
            flags = (mi.BSDFFlags.GlossyReflection | mi.BSDFFlags.FrontSide
                     | mi.BSDFFlags.BackSide)
            self.m_flags = flags
            self.m_components = [flags]

        def eval(self, ctx, si, wo, active=True):
            # Two-sided: mirror both directions when the viewer is below the surface.
            sign = dr.select(mi.Frame3f.cos_theta(si.wi) < 0, -1.0, 1.0)
            wi = mi.Vector3f(si.wi.x, si.wi.y, si.wi.z * sign)
            wo = mi.Vector3f(wo.x, wo.y, wo.z * sign)
            N_dot_L = mi.Frame3f.cos_theta(wo)
            if self.lobe == "phong":
                # R = 2N(N·L) − L in the local frame, where N = +z.
                R = mi.Vector3f(-wo.x, -wo.y, wo.z)
                cos_lobe = dr.dot(R, wi)
            else:
                cos_lobe = mi.Frame3f.cos_theta(dr.normalize(wi + wo))
            lobe = dr.power(dr.maximum(cos_lobe, 0.0), self.n)
            value = self.kd * self.Od * N_dot_L + self.ks * self.Os * lobe
            return dr.select(active & (N_dot_L > 0), value, 0.0)

        def sample(self, ctx, si, sample1, sample2, active=True):
            # Never used by the classic integrator; a cosine-weighted sample keeps
            # the BSDF valid for Mitsuba's own integrators.
            bs = mi.BSDFSample3f()
            wo = mi.warp.square_to_cosine_hemisphere(sample2)
            bs.wo = wo
            bs.pdf = mi.warp.square_to_cosine_hemisphere_pdf(wo)
            bs.eta = 1.0
            bs.sampled_type = mi.UInt32(+mi.BSDFFlags.GlossyReflection)
            bs.sampled_component = mi.UInt32(0)
            value = self.eval(ctx, si, wo, active)
            return bs, dr.select(bs.pdf > 0, value / bs.pdf, 0.0)

        def pdf(self, ctx, si, wo, active=True):
            return mi.warp.square_to_cosine_hemisphere_pdf(wo)

        def eval_attribute_1(self, name, si, active=True):
            if name == "ka":
                return mi.Float(self.ka)
            return mi.Float(0.0)

        def eval_attribute_3(self, name, si, active=True):
            if name == "ki":
                return mi.Color3f(self.ki)
            if name == "Od":
                return mi.Color3f(self.Od)
            return mi.Color3f(0.0)

        def to_string(self):
            return (f"ClassicPhongBSDF[lobe={self.lobe}, ka={self.ka}, kd={self.kd}, ks={self.ks}, "
                    f"n={self.n}, Od={self.Od}, Os={self.Os}, ki={self.ki}]")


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
          sample also returns its labels as AOVs (see ``phongref.film``):
          ``obj``, the index of the object hit (-1 for none, read off the
          shape's id ``object_<i>``), and ``sees_<j>`` for each light, 1 where
          light ``light_<j>`` reaches the sample (N·L > 0 and, with shadows,
          the shadow ray is not blocked), else 0.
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
            self.label_lights = int(props.get("label_lights", -1))

        def _light(self, scene, emitter, si, bsdf, ctx, active):
            ds, spec = emitter.sample_direction(si, mi.Point2f(0.5), active)
            active = active & (ds.pdf != 0)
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
            # N·L as the two-sided BSDF sees it (N turned towards the viewer).
            sees = active & (mi.Frame3f.cos_theta(wo)
                             * dr.select(mi.Frame3f.cos_theta(si.wi) < 0, -1.0, 1.0) > 0)
            if self.shadows:
                occluded = scene.ray_test(si.spawn_ray_to(ds.p), active)
                contrib = dr.select(occluded, 0.0, contrib)
                sees = dr.select(occluded, False, sees)  # never ~mask: scalar masks are bools
            return dr.select(active, contrib, 0.0), sees

        def _labels(self, scene, si, valid, seen):
            """The sample's labels as AOVs: object index, then one 0/1 per light."""
            if self.label_lights < 0:
                return []
            obj = mi.Float(-1.0)
            for shape in scene.shapes():
                index = float(shape.id().rsplit("_", 1)[1])
                if dr.is_jit_v(mi.Float):
                    hit = valid & (si.shape == mi.ShapePtr(shape))
                else:  # scalar: the shape itself (None on a miss)
                    hit = bool(valid) and si.shape is not None and si.shape.id() == shape.id()
                obj = dr.select(hit, index, obj)
            return [obj] + [mi.Float(dr.select(seen.get(j, False), 1.0, 0.0))
                            for j in range(self.label_lights)]

        def sample(self, scene, sampler, ray, medium=None, active=True):
            si = scene.ray_intersect(ray, active)
            valid = si.is_valid()
            if not dr.is_jit_v(mi.Float) and not valid:
                # scalar variants: si.bsdf() on a miss would crash.
                return mi.Spectrum(self.background), True, self._labels(scene, si, False, {})
            bsdf = si.bsdf(ray)
            ctx = mi.BSDFContext()
            L = bsdf.eval_attribute_3("ki", si, valid)
            L += self.Ia * bsdf.eval_attribute_1("ka", si, valid) * bsdf.eval_attribute_3("Od", si, valid)
            seen = {}
            for emitter in scene.emitters():
                contrib, sees = self._light(scene, emitter, si, bsdf, ctx, valid)
                L += contrib
                seen[int(emitter.id().rsplit("_", 1)[1])] = dr.select(valid, sees, False)
            if self.depth_cue:
                dist = dr.norm(si.p - self.eye)
                w = dr.clip((dist - self.dc_near) / (self.dc_far - self.dc_near), 0.0, 1.0)
                so = self.dc_s_near + w * (self.dc_s_far - self.dc_s_near)
                L = so * L + (1.0 - so) * self.dc_colour
            L = dr.select(valid, L, self.background)
            return mi.Spectrum(L), True, self._labels(scene, si, valid, seen)

        def aov_names(self):
            if self.label_lights < 0:
                return []
            return ["obj"] + [f"sees_{j}" for j in range(self.label_lights)]

        def to_string(self):
            return f"ClassicIntegrator[Ia={self.Ia}, shadows={self.shadows}, depth_cue={self.depth_cue}]"

    return ClassicPhongBSDF, ClassicIntegrator


_registered: set[str] = set()


def register() -> None:
    """Register the plugins for the current variant (idempotent)."""
    import mitsuba as mi

    variant = mi.variant()
    if variant in _registered:
        return
    bsdf_cls, integrator_cls = _define()
    mi.register_bsdf(BSDF_NAME, lambda props: bsdf_cls(props))
    mi.register_integrator(INTEGRATOR_NAME, lambda props: integrator_cls(props))
    _registered.add(variant)
