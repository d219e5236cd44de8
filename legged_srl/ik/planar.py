"""Two-link sagittal-plane leg: the common core of the biped and quadruped IK (paper eqs. 2-4).

Angles follow the MuJoCo models: a pitch joint rotates about +y, so a link of length l at
absolute pitch phi points along (-l sin phi, -l cos phi) in the (x, z) plane (phi = 0: straight
down, phi > 0: foot backward).

Paper -> ours. With d the hip-foot distance:
  alpha = arccos((L1^2 + d^2 - L2^2) / (2 L1 d))    the arccos term of dc1 (thigh vs. hip-foot line)
  gamma = arccos((L1^2 + L2^2 - d^2) / (2 L1 L2))   the arccos term of dc2 (interior knee angle)
  phi   = atan2(-x, -z)                              the arcsin term of dc1, measured from vertical
  hip  = phi - s * alpha,  knee = s * (pi - gamma)   (s = +1: knee forward, biped; s = -1: quadruped)
"""
import math

from ..math import namespace


def check_reachable(d, l1, l2, name, clamp):
    """Clamp ``d`` into the reachable annulus, or raise naming the first unreachable target."""
    xp = namespace(d)
    lo, hi = abs(l1 - l2) + 1e-6, (l1 + l2) * (1.0 - 1e-6)
    if clamp:
        return xp.clip(d, lo, hi)
    bad = (d < lo) | (d > hi) | (d != d)
    if bool(bad.any()):
        idx = tuple(int(i) for i in (xp.argwhere(bad)[0]))
        raise ValueError(
            f"{name}: IK target at index {idx} is {float(d[idx]):.4f} m from the hip, outside the "
            f"reachable range [{lo:.4f}, {hi:.4f}] m (thigh {l1} m + shank {l2} m); pass clamp=True to saturate")
    return d


def planar_ik(x, z, l1, l2, knee_sign, name="ik", clamp=False):
    """Hip and knee pitch that put the leg end at (x, z) relative to the hip axis."""
    xp = namespace(x)
    d = check_reachable(xp.sqrt(x * x + z * z), l1, l2, name, clamp)
    alpha = xp.arccos(xp.clip((l1 * l1 + d * d - l2 * l2) / (2 * l1 * d), -1.0, 1.0))
    gamma = xp.arccos(xp.clip((l1 * l1 + l2 * l2 - d * d) / (2 * l1 * l2), -1.0, 1.0))
    phi = xp.arctan2(-x, -z)
    hip = phi - knee_sign * alpha
    knee = knee_sign * (math.pi - gamma)
    return hip, knee


def planar_fk(hip, knee, l1, l2):
    """(x, z) of the leg end relative to the hip axis."""
    xp = namespace(hip)
    x = -l1 * xp.sin(hip) - l2 * xp.sin(hip + knee)
    z = -l1 * xp.cos(hip) - l2 * xp.cos(hip + knee)
    return x, z
