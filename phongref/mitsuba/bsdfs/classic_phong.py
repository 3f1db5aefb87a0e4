"""The ``classic_phong`` BSDF: Foley's Phong (or Blinn) reflection, written in drjit.

The class is defined against the current variant's base classes, so
:func:`define` runs after a variant is set (:func:`phongref.mitsuba.plugins.register`).
"""

from __future__ import annotations

from phongref.mitsuba.props import colour as _colour

__all__ = ["NAME", "define"]

NAME = "classic_phong"


def define() -> type:
    """The BSDF class for the current variant."""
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

    return ClassicPhongBSDF
