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
            self.label_meshes = set(filter(None, str(props.get("label_meshes", "")).split(",")))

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
            """The sample's labels as AOVs: object index, triangle index, then one 0/1 per light."""
            if self.label_lights < 0:
                return []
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
            return [obj, prim] + [mi.Float(dr.select(seen.get(j, False), 1.0, 0.0))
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
                if self.label_lights >= 0:  # the labels' light index is read off the id light_<j>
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
            return ["obj", "prim"] + [f"sees_{j}" for j in range(self.label_lights)]

        def to_string(self):
            return f"ClassicIntegrator[Ia={self.Ia}, shadows={self.shadows}, depth_cue={self.depth_cue}]"

    return ClassicIntegrator
