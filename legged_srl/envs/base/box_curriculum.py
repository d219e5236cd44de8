"""The box-jump scene's box, per world, and its curriculum (legged_gym's terrain curriculum).

With ``terrain.box_curriculum`` each world starts at level 0 (top flush with the floor) and moves one
level up after an episode that ends with every foot on the box, one down otherwise, over
``terrain.box_levels`` heights from 0 to ``terrain.box_height``; without it every world has the full
box. With ``terrain.start_push_stiffness`` the reference moves with the box: each level has its own
SLIP (``legged_srl.slip.box.reference_levels``), taken at the world's next reset.
"""
import torch

from ...slip.box import level_heights, reference_levels
from ...slip.terrain import ground_height


class BoxCurriculum:
    def __init__(self, terrain, model, sim, gen, control_dt):
        n, dev = sim.num_envs, sim.device
        self.terrain, self.sim, self.gen, self.n = terrain, sim, gen, n
        self.geom = model.geom("box").id
        self._xpos = torch.as_tensor(model.geom_pos[self.geom], dtype=torch.float32, device=dev)
        self._half = float(model.geom_size[self.geom, 2])
        self.levels = int(terrain.box_levels) if terrain.box_curriculum else 1
        self._heights = torch.as_tensor(level_heights(terrain, self.levels), dtype=torch.float32,
                                        device=dev)   # refuses fewer than one level
        self.level = torch.full((n,), 0 if terrain.box_curriculum else self.levels - 1, dtype=torch.long, device=dev)
        self.height = torch.zeros(n, device=dev)
        self._references = None
        if self.levels > 1 and terrain.start_push_stiffness is not None and hasattr(gen, "k_env"):
            self._references = tuple(torch.as_tensor(x, dtype=torch.float32, device=dev)
                                     for x in reference_levels(gen, terrain, self.levels, control_dt))
        self.set(torch.ones(n, dtype=torch.bool, device=dev))

    def ground_height(self, x):
        """Terrain height under world x ((N,) or (N, k)), each world on its own box."""
        return ground_height(x, self.terrain, self.height)

    def set(self, mask):
        """Put the masked worlds' box (and reference) at their level."""
        self.height = torch.where(mask, self._heights[self.level], self.height)
        pos = self._xpos.repeat(self.n, 1)
        pos[:, 2] = self.height - self._half
        self.sim.move_static_geom(self.geom, mask, pos)
        if self._references is None:
            return
        gen, (k_rows, leans, dists), lv = self.gen, self._references, self.level
        if gen.k_env is None:
            gen.k_env, gen.fixed_lean = k_rows[lv], leans[lv]
            d = dists[lv]
            gen.distance_range = (d, d)   # one tensor (lo = hi), updated in place below
        else:
            gen.k_env = torch.where(mask[:, None], k_rows[lv], gen.k_env)
            gen.fixed_lean = torch.where(mask, leans[lv], gen.fixed_lean)
            d = gen.distance_range[0]   # in place: a captured step keeps reading this memory
            d.copy_(torch.where(mask, dists[lv], d))

    def update(self, mask, time_out, ended_on_box):
        """The finishing worlds (mask) move one level up (every foot on the box at a time-out) or down."""
        if self.levels <= 1:
            return
        step = torch.where(time_out & ended_on_box, 1, -1)
        self.level = torch.where(mask, torch.clamp(self.level + step, 0, self.levels - 1), self.level)
        self.set(mask)

    def state(self):
        """What a checkpoint keeps (each world's level), so --resume continues the curriculum."""
        return {"box_level": self.level.cpu(), "box_levels": self.levels} if self.levels > 1 else {}

    def load_state(self, state):
        """Restore ``state`` (a checkpoint's). With another number of envs the saved levels are dealt
        out in turn; a state of another curriculum (or none) leaves the box as it is."""
        saved = (state or {}).get("box_level")
        if saved is None or self.levels <= 1 or state.get("box_levels") != self.levels:
            return
        saved = torch.as_tensor(saved, dtype=torch.long)
        idx = torch.arange(self.n) % len(saved)
        self.level = saved[idx].clamp(0, self.levels - 1).to(self.level.device)
        self.set(torch.ones(self.n, dtype=torch.bool, device=self.level.device))
