"""Episode statistics summed on the device as episodes end, read once per PPO iteration.

Per finished episode: each reward term's mean per step, the jumps, the fall rate; per jump: apex,
flight time, distance; on the box: the box height it ran on and whether it ended on the box.
"""
import torch


class EpisodeLog:
    def __init__(self, reward_names, box, device):
        self.box = box
        keys = [f"/reward/{k}" for k in reward_names] + \
            ["/jump/per_episode", "/jump/apex", "/jump/flight_time", "/jump/distance", "/episode/fall_rate",
             "episodes", "jumped"] + (["/terrain/box_height", "/terrain/on_box"] if box is not None else [])
        self.acc = {k: torch.zeros((), device=device) for k in keys}

    def add(self, mask, episode_sums, episode_steps, jumps, time_out, ended_on_box=None):
        """Add the episodes that end now (mask); jumps: ``JumpTracker.summary()``."""
        acc, m = self.acc, mask.float()
        length = episode_steps.clamp_min(1)
        for name, v in episode_sums.items():
            acc[f"/reward/{name}"] += (v / length * m).sum()
        jumped = m * (jumps["jumps"] > 0)
        acc["/jump/per_episode"] += (jumps["jumps"] * m).sum()
        for key in ("apex", "flight_time", "distance"):
            acc[f"/jump/{key}"] += (jumps[key] * jumped).sum()
        acc["/episode/fall_rate"] += ((~time_out).float() * m).sum()
        if self.box is not None:
            acc["/terrain/box_height"] += (self.box.height * m).sum()
            acc["/terrain/on_box"] += (ended_on_box.float() * m).sum()
        acc["episodes"] += m.sum()
        acc["jumped"] += jumped.sum()

    def flush(self):
        """The means since the last call (one host read); per-jump keys over the episodes that jumped."""
        keys = list(self.acc)
        values = dict(zip(keys, torch.stack([self.acc[k] for k in keys]).tolist()))
        for v in self.acc.values():
            v.zero_()
        episodes, jumped = values.pop("episodes"), values.pop("jumped")
        out = {}
        for key, v in values.items():
            per_jump = key.startswith("/jump/") and key != "/jump/per_episode"
            if (jumped if per_jump else episodes) > 0:
                out[key] = v / (jumped if per_jump else episodes)
        return out
