"""What the robot's feet do, measured on the robot (not the reference): contact, touch-down, jumps.

One implementation for the env (its training log and the SLIP's touch-down re-sync), evaluation and
sim2sim, written with the functions numpy and torch share.
"""
from .math import Arrays

CONTACT_HEIGHT_M = 0.02  # a foot within this of the ground (above its resting height) is down
MIN_FLIGHT_S = 0.05      # a jump is a flight at least this long with no foot down


def feet_down(feet_z, rest_height, ground=0.0):
    """(..., L) bool: each foot within CONTACT_HEIGHT_M of the ground."""
    return feet_z - rest_height - ground < CONTACT_HEIGHT_M


def touched_down(down):
    """(...,) the robot has landed: both feet of a biped, or at least a pair of a quadruped's."""
    return down.all(-1) if down.shape[-1] == 2 else down.sum(-1) >= 2


class JumpTracker:
    """Per world: jumps (flights of >= ``min_flight_s``, counted at the landing), and their summed
    apex (CoM over its height at take-off), flight time and distance (CoM x from one landing to the
    next; the first jump from the episode start), and the peak CoM speed."""

    def __init__(self, num_envs, arr: Arrays, min_flight_s=MIN_FLIGHT_S):
        self.n, self.arr, self.min_flight = num_envs, arr, float(min_flight_s)
        for name in ("air_time", "takeoff_z", "max_z", "last_land_x", "peak_vel", "jumps", "sum_apex",
                     "sum_flight", "sum_dist"):
            setattr(self, name, arr.zeros(num_envs))
        self.was_air = arr.bool(num_envs)

    def reset(self, mask, com_x):
        """Start the masked worlds' episodes with the CoM at com_x."""
        xp = self.arr.xp
        for name in ("air_time", "takeoff_z", "max_z", "jumps", "sum_apex", "sum_flight", "sum_dist", "peak_vel"):
            setattr(self, name, xp.where(mask, 0 * getattr(self, name), getattr(self, name)))
        self.last_land_x = xp.where(mask, com_x + 0 * self.last_land_x, self.last_land_x)
        self.was_air = xp.where(mask, self.was_air & False, self.was_air)

    def update(self, airborne, com_pos, com_vel, dt, alive=None):
        """airborne: (N,) no foot down; com_pos, com_vel: (N, 3) world frame; alive: (N,) worlds whose
        landing counts (None: all). Returns (landed (N,): a jump ended now, its distance (N,))."""
        xp = self.arr.xp
        takeoff = airborne & ~self.was_air
        land = ~airborne & self.was_air
        self.takeoff_z = xp.where(takeoff, com_pos[:, 2], self.takeoff_z)
        self.max_z = xp.where(takeoff, com_pos[:, 2], xp.maximum(self.max_z, com_pos[:, 2]))
        self.air_time = xp.where(airborne, self.air_time + dt, self.air_time)
        self.peak_vel = xp.maximum(self.peak_vel, xp.sqrt((com_vel * com_vel).sum(-1)))
        landed = land & (self.air_time >= self.min_flight)
        if alive is not None:
            landed = landed & alive
        distance = com_pos[:, 0] - self.last_land_x
        zero = 0 * self.max_z
        self.jumps = self.jumps + landed
        self.sum_apex = self.sum_apex + xp.where(landed, self.max_z - self.takeoff_z, zero)
        self.sum_flight = self.sum_flight + xp.where(landed, self.air_time, zero)
        self.sum_dist = self.sum_dist + xp.where(landed, distance, zero)
        self.last_land_x = xp.where(landed, com_pos[:, 0], self.last_land_x)
        self.air_time = xp.where(land, zero, self.air_time)
        self.was_air = airborne
        return landed, distance

    def summary(self, idx=slice(None)):
        """Per-episode means over worlds idx: jumps, apex (m), flight time (s), distance (m) per jump, peak speed."""
        j = self.jumps[idx]
        denom = j.clip(1, None) if self.arr.xp.__name__ == "numpy" else j.clamp_min(1)
        return {"jumps": j, "apex": self.sum_apex[idx] / denom, "flight_time": self.sum_flight[idx] / denom,
                "distance": self.sum_dist[idx] / denom, "peak_vel": self.peak_vel[idx]}
