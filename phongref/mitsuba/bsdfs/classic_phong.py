"""The ``classic_phong`` BSDF: Foley's Phong (or Blinn) reflection, written in drjit.

The class is defined against the current variant's base classes, so
:func:`define` runs after a variant is set (:func:`phongref.mitsuba.plugins.register`).
"""

from __future__ import annotations

import weakref

from phongref.mitsuba.props import colour as _colour

__all__ = ["NAME", "define", "REGISTRY"]

NAME = "classic_phong"

#: Every classic_phong built with a ``phongref_token``, by token: the ``classic`` integrator finds the
#: BSDF nested in a ``bumpmap`` through it (``bumpmap`` does not forward ``eval_attribute``).
REGISTRY: weakref.WeakValueDictionary = weakref.WeakValueDictionary()


def define() -> type:
    """The BSDF class for the current variant."""
    import drjit as dr
    import mitsuba as mi

    def _param(props, name: str, default: float, colour: bool):
        """A constant (Color3f or Float) or, where the scene gave one, a texture."""
        value = props.get(name, None)
        if isinstance(value, mi.Texture):
            return value
        if colour:
            return _colour(props, name, default)
        return mi.Float(default if value is None else value)

    def _eval3(p, si, active):
        return p.eval(si, active) if isinstance(p, mi.Texture) else p

    def _eval1(p, si, active):
        return mi.luminance(p.eval(si, active)) if isinstance(p, mi.Texture) else p

    class ClassicPhongBSDF(mi.BSDF):
        """Foley's Phong (or Blinn) reflection, ``kd·Od·cos θ_o + ks·Os·(R·V)^n``.

        ``eval`` returns the value already multiplied by cos θ_o (N·L), as every
        Mitsuba BSDF does, and no 1/π: a ``point`` emitter of intensity Ip then
        gives ``Ip/d²·[kd·Od·(N·L) + ks·Os·(R·V)^n]``. The surface is two-sided:
        seen from behind, the frame is mirrored so N faces the viewer, like the
        native renderer. ``ki``, ``ka`` and ``Od`` are exposed as attributes for
        the ``classic`` integrator's emission and ambient terms.

        ``ki``, ``Od``, ``Os`` (colours) and ``ka``, ``kd``, ``ks`` (numbers) may be
        textures, evaluated at ``si.uv``; a number read from a texture is the
        luminance of its colour (``mi.luminance``).

        Two components, so that a ``BSDFContext`` can ask for one term alone
        (the classic integrator's per-term images): 0, the diffuse term
        (``DiffuseReflection``), and 1, the specular term (``GlossyReflection``).
        """

        def __init__(self, props: mi.Properties) -> None:
            mi.BSDF.__init__(self, props)
            self.ki = _param(props, "ki", 0.0, colour=True)
            self.ka = _param(props, "ka", 0.0, colour=False)
            self.kd = _param(props, "kd", 0.0, colour=False)
            self.ks = _param(props, "ks", 0.0, colour=False)
            self.n = mi.Float(props.get("n", 1.0))
            self.Od = _param(props, "Od", 1.0, colour=True)
            self.Os = _param(props, "Os", 1.0, colour=True)
            self.lobe = props.get("lobe", "phong")
            # Whitted's coefficients (read by the classic integrator in whitted mode).
            self.kr = _param(props, "kr", 0.0, colour=True)
            self.kt = _param(props, "kt", 0.0, colour=True)
            self.ior = mi.Float(props.get("ior", 1.0))
            self.fresnel = mi.Float(1.0 if props.get("fresnel", False) else 0.0)
            token = props.get("phongref_token", "")
            if token:
                REGISTRY[token] = self
            if self.lobe not in ("phong", "blinn"):
                raise ValueError(f"classic_phong: lobe must be 'phong' or 'blinn', got {self.lobe!r}")
            sides = mi.BSDFFlags.FrontSide | mi.BSDFFlags.BackSide
            diffuse, glossy = mi.BSDFFlags.DiffuseReflection | sides, mi.BSDFFlags.GlossyReflection | sides
            self.m_flags = diffuse | glossy
            self.m_components = [diffuse, glossy]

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
            diffuse = _eval1(self.kd, si, active) * _eval3(self.Od, si, active) * N_dot_L
            specular = _eval1(self.ks, si, active) * _eval3(self.Os, si, active) * lobe
            if ctx.component == 0:  # one component asked for alone (component -1, the default: all)
                value = diffuse
            elif ctx.component == 1:
                value = specular
            else:
                value = diffuse + specular
            return dr.select(active & (N_dot_L > 0), value, 0.0)

        def sample(self, ctx, si, sample1, sample2, active=True):
            # Never used by the classic integrator; a cosine-weighted sample keeps
            # the BSDF valid for Mitsuba's own integrators.
            bs = mi.BSDFSample3f()
            wo = mi.warp.square_to_cosine_hemisphere(sample2)
            bs.wo = wo
            bs.pdf = mi.warp.square_to_cosine_hemisphere_pdf(wo)
            bs.eta = 1.0
            bs.sampled_type = mi.UInt32(+mi.BSDFFlags.DiffuseReflection)
            bs.sampled_component = mi.UInt32(0)
            value = self.eval(ctx, si, wo, active)
            return bs, dr.select(bs.pdf > 0, value / bs.pdf, 0.0)

        def pdf(self, ctx, si, wo, active=True):
            return mi.warp.square_to_cosine_hemisphere_pdf(wo)

        def eval_attribute_1(self, name, si, active=True):
            if name == "ka":
                return mi.Float(_eval1(self.ka, si, active))
            if name == "ior":
                return mi.Float(self.ior)
            if name == "fresnel":
                return mi.Float(self.fresnel)
            return mi.Float(0.0)

        def eval_attribute_3(self, name, si, active=True):
            if name == "ki":
                return mi.Color3f(_eval3(self.ki, si, active))
            if name == "Od":
                return mi.Color3f(_eval3(self.Od, si, active))
            if name == "kr":
                return mi.Color3f(_eval3(self.kr, si, active))
            if name == "kt":
                return mi.Color3f(_eval3(self.kt, si, active))
            return mi.Color3f(0.0)

        def to_string(self):
            return (f"ClassicPhongBSDF[lobe={self.lobe}, ka={self.ka}, kd={self.kd}, ks={self.ks}, "
                    f"n={self.n}, Od={self.Od}, Os={self.Os}, ki={self.ki}]")

    return ClassicPhongBSDF
