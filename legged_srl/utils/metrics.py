"""Jump metrics measured on the robot (not the reference): take-offs, landings, apex, distance.

A flight is a stretch of at least ``min_flight_s`` with no foot in contact. Per environment it
counts jumps and sums apex height (CoM above its height at take-off), flight time, and distance
(CoM x from one landing to the next; the first jump from the episode start). Written with the
functions numpy and torch share, so training, evaluation and sim2sim measure alike.
"""
from .xp import Arrays


class JumpTracker:
    def __init__(self, num_envs, arr: Arrays, min_flight_s=0.05):
        self.n, self.arr, self.min_flight = num_envs, arr, float(min_flight_s)
        a = arr
        self.air_time = a.zeros(num_envs)
        self.takeoff_z = a.zeros(num_envs)
        self.max_z = a.zeros(num_envs)
        self.last_land_x = a.zeros(num_envs)
        self.peak_vel = a.zeros(num_envs)
        self.jumps = a.zeros(num_envs)
        self.sum_apex = a.zeros(num_envs)
        self.sum_flight = a.zeros(num_envs)
        self.sum_dist = a.zeros(num_envs)
        self.was_air = a.bool(num_envs)

    def reset(self, env_ids, com_x):
        xp = self.arr.xp
        m = self.arr.mask(self.n, env_ids)
        for name in ("air_time", "takeoff_z", "max_z", "jumps", "sum_apex", "sum_flight", "sum_dist", "peak_vel"):
            setattr(self, name, xp.where(m, 0 * getattr(self, name), getattr(self, name)))
        self.last_land_x = xp.where(m, com_x + 0 * self.last_land_x, self.last_land_x)
        self.was_air = xp.where(m, self.was_air & False, self.was_air)

    def update(self, airborne, com_pos, com_vel, dt):
        """airborne: (N,) no foot in contact; com_pos, com_vel: (N, 3) world frame."""
        xp = self.arr.xp
        takeoff = airborne & ~self.was_air
        land = ~airborne & self.was_air
        self.takeoff_z = xp.where(takeoff, com_pos[:, 2], self.takeoff_z)
        self.max_z = xp.where(takeoff, com_pos[:, 2], xp.maximum(self.max_z, com_pos[:, 2]))
        self.air_time = xp.where(airborne, self.air_time + dt, self.air_time)
        speed = xp.sqrt((com_vel * com_vel).sum(-1))
        self.peak_vel = xp.maximum(self.peak_vel, speed)
        counted = land & (self.air_time >= self.min_flight)
        self.jumps = self.jumps + counted
        self.sum_apex = self.sum_apex + xp.where(counted, self.max_z - self.takeoff_z, 0 * self.max_z)
        self.sum_flight = self.sum_flight + xp.where(counted, self.air_time, 0 * self.air_time)
        self.sum_dist = self.sum_dist + xp.where(counted, com_pos[:, 0] - self.last_land_x, 0 * self.max_z)
        self.last_land_x = xp.where(counted, com_pos[:, 0], self.last_land_x)
        self.air_time = xp.where(land, 0 * self.air_time, self.air_time)
        self.was_air = airborne

    def summary(self, idx):
        """Per-episode means over environments idx: jumps, apex (m), flight time (s), distance (m), peak speed."""
        j = self.jumps[idx]
        denom = j.clip(1, None) if self.arr.xp.__name__ == "numpy" else j.clamp_min(1)
        return {"jumps": j, "apex": self.sum_apex[idx] / denom, "flight_time": self.sum_flight[idx] / denom,
                "distance": self.sum_dist[idx] / denom, "peak_vel": self.peak_vel[idx]}
