"""Throughput: physics steps/s (graph replay), env steps/s (full env step, random actions) and
end-to-end PPO env-steps/s (rsl_rl learn loop), per task and number of envs.

    python scripts/benchmark.py                                   # go2_jump and x02_jump, 1024/4096/8192 on a GPU
    python scripts/benchmark.py --task go2_jump --num_envs 64 --sim mujoco warp --device cpu
    python scripts/benchmark.py --json out.json --ppo_iterations 3
    python scripts/benchmark.py --task go2_jump --num_envs 4096 --breakdown   # + where a PPO iteration goes
    python scripts/benchmark.py --task go2_jump x02_jump --num_envs 4096 --ppo_update rsl_rl ours   # before / after
    python scripts/benchmark.py --task go2_jump --num_envs 64 --device cpu --feedforward   # + the SLIP FSM + IK alone

A "physics step" is one MuJoCo step of one world; an env step is one 100 Hz control step of one env
(``decimation`` physics steps). Timings exclude the first call (kernel compile / graph capture).
"""
import json
import os
import platform
import sys
import time

from legged_srl.cli import ArgumentParser, add_cfg_arg, apply_overrides, device_of, positive, writable_file
from legged_srl.envs import task_registry


def sync(device):
    import torch

    if str(device).startswith("cuda"):
        torch.cuda.synchronize()


def calls_per_s(fn, seconds, device):
    """Calls of fn per second over a window of ``seconds`` (after one untimed call: compile, capture)."""
    fn()
    sync(device)
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        for _ in range(10):
            fn()
        n += 10
    sync(device)
    return n / (time.perf_counter() - t0)


def physics_rate(env, seconds):
    return calls_per_s(env.sim.step, seconds, env.device) * env.sim.decimation * env.num_envs


def env_rate(env, seconds):
    """Env steps/s with random actions, under inference mode as in rsl_rl's rollout."""
    import torch

    with torch.inference_mode():
        a = torch.zeros(env.num_envs, env.num_actions, device=env.device)
        rate = calls_per_s(lambda: env.step(torch.rand_like(a) * 2 - 1), seconds, env.device)
    return rate * env.num_envs


def step_mode(env):
    """'graph' where the env step replays as one CUDA graph, else 'eager' (the CPU, or a failed capture:
    several times slower on a GPU)."""
    captured = getattr(env, "_captured", None)
    return "graph" if captured is not None and captured.graph is not None else "eager"


def make_runner(env, train_cfg, update="ours"):
    """update: "ours" (SrlPPO, no host read inside the update) or "rsl_rl" (its stock PPO, for comparison)."""
    from legged_srl.rl.runner import SrlRunner, rsl_rl_cfg

    cfg = rsl_rl_cfg(train_cfg)
    if update == "rsl_rl":
        cfg["algorithm"]["class_name"] = "PPO"
    runner = SrlRunner(env, cfg, log_dir=None, device=str(env.device))
    runner.learn(1)   # compile / capture outside the timing
    sync(env.device)
    return runner


def ppo_rate(runner, iterations):
    env = runner.env
    t0 = time.perf_counter()
    runner.learn(iterations)
    sync(env.device)
    return iterations * runner.cfg["num_steps_per_env"] * env.num_envs / (time.perf_counter() - t0)


BREAKDOWN = ("act", "env_step", "store", "returns", "update", "log")


def ppo_breakdown(runner, iterations):
    """ms per PPO iteration in each part of rsl_rl's learn loop, the same calls in the same order:
    policy act, env step, storing the transition (+ episode bookkeeping), returns, update, the log
    (the env's episode statistics: the iteration's one host read). A device
    sync closes each part, so on a GPU the parts add up to a little more than an iteration of
    learn() (which overlaps them)."""
    import torch

    env, alg, dev = runner.env, runner.alg, runner.env.device
    ms = dict.fromkeys(BREAKDOWN, 0.0)

    def part(name, fn, *a):
        t0 = time.perf_counter()
        out = fn(*a)
        sync(dev)
        ms[name] += (time.perf_counter() - t0) * 1e3
        return out

    obs = env.get_observations().to(dev)
    for _ in range(iterations):
        with torch.inference_mode():
            for _ in range(runner.cfg["num_steps_per_env"]):
                actions = part("act", alg.act, obs)
                obs, rewards, dones, extras = part("env_step", env.step, actions.to(env.device))
                part("store", lambda: (alg.process_env_step(obs, rewards, dones, extras),
                                       runner.logger.process_env_step(rewards, dones, extras)))
            part("returns", alg.compute_returns, obs)
        part("update", alg.update)
        part("log", lambda: runner.logger.log(it=0, start_it=0, total_it=1, collect_time=0.0, learn_time=0.0, loss_dict={},
                                              learning_rate=alg.learning_rate, action_std=alg.get_policy().output_std,
                                              rnd_weight=None))
    return {k: v / iterations for k, v in ms.items()}


def feedforward_ms(env_cfg, num_envs, device, seconds):
    """ms per control step of the SLIP FSM + IK alone (``Feedforward.step``), on torch (the env's
    device) and on numpy (the deploy runtime's backend): the same code on either array library."""
    import torch

    from legged_srl.sim import load_model
    from legged_srl.sim.model import model_feedforward

    model = load_model(env_cfg)
    out = {}
    for backend in ("torch", "numpy"):
        ff = model_feedforward(env_cfg, model, num_envs, backend=backend, device=device if backend == "torch" else None)
        with torch.inference_mode():
            out[backend] = 1e3 / calls_per_s(lambda: ff.step(env_cfg.control.control_dt), seconds, device)
    return out


def backend_ratios(rows):
    """MujocoSim's rate over WarpSim's for each (task, envs) measured on both: the simulator step
    (``sim.step()``: decimation physics steps with the PD, state read back) and the full env step."""
    by = {(r["task"], r["num_envs"], r["sim"]): r for r in rows}
    return [{"task": t, "num_envs": n,
             "physics": r["physics_steps_per_s"] / by[t, n, "warp"]["physics_steps_per_s"],
             "env_step": r["env_steps_per_s"] / by[t, n, "warp"]["env_steps_per_s"]}
            for (t, n, sim), r in by.items() if sim == "mujoco" and (t, n, "warp") in by]


def main(argv=None):
    p = ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--task", nargs="+", default=["go2_jump", "x02_jump"])
    p.add_argument("--num_envs", nargs="+", type=positive(int), default=None)
    p.add_argument("--sim", nargs="+", default=None, choices=("warp", "mujoco"))
    p.add_argument("--device", default=None)
    p.add_argument("--seconds", type=positive(float), default=3.0, help="timing window per measurement")
    p.add_argument("--ppo_iterations", type=positive(int, zero=True), default=5, help="0 skips the PPO measurement")
    p.add_argument("--ppo_update", nargs="+", default=["ours"], choices=("ours", "rsl_rl"),
                   help="the PPO update(s) to time: ours, and rsl_rl's stock PPO.update for comparison")
    p.add_argument("--breakdown", action="store_true",
                   help="also time each part of a PPO iteration (act, env step, store, returns, update, log)")
    p.add_argument("--feedforward", action="store_true",
                   help="also time the SLIP FSM + IK alone per control step, on torch and on numpy")
    p.add_argument("--json", help="write the results to this file")
    add_cfg_arg(p, help="override a task or PPO config value, as in train.py (e.g. sim.njmax=48)")
    args = p.parse_args(argv)
    if args.json:
        writable_file(args.json, p, "--json")
    import torch

    try:
        device_of(args.device)
    except ValueError as e:
        p.error(str(e))
    cuda = torch.cuda.is_available() and (args.device or "cuda").startswith("cuda")
    device = args.device or ("cuda:0" if cuda else "cpu")
    sims = args.sim or (["warp"] if cuda else ["mujoco", "warp"])
    sizes = args.num_envs or ([1024, 4096, 8192] if cuda else [64])
    if cuda and "mujoco" in sims:
        p.error("--sim mujoco runs on the CPU only; add --device cpu, or drop mujoco from --sim")
    for t in args.task:
        task_registry.get_cfgs(t, p)
    import mujoco
    import mujoco_warp
    import warp

    info = {"device": torch.cuda.get_device_name(0) if cuda else f"CPU ({platform.processor() or platform.machine()}, "
            f"{os.cpu_count()} cores)", "torch": torch.__version__, "mujoco": mujoco.__version__,
            "mujoco_warp": mujoco_warp.__version__, "warp": warp.__version__}
    print(" ".join(f"{k}={v}" for k, v in info.items()))
    rows = []
    print(f"{'task':<16}{'sim':<8}{'envs':>6}{'physics steps/s':>18}{'env steps/s':>14}{'step':>7}{'update':>8}"
          f"{'PPO':>7}{'PPO steps/s':>14}")
    for task in args.task:
        for sim in sims:
            for n in sizes:
                env_cfg, train_cfg = task_registry.get_cfgs(task)
                env_cfg.env.num_envs = n
                apply_overrides(env_cfg, train_cfg, args.cfg, p)
                env = task_registry.make_env(task, env_cfg, p, sim_backend=sim, sim_device=device)
                base = {"task": task, "sim": sim, "num_envs": n,
                        "physics_steps_per_s": physics_rate(env, args.seconds),
                        "env_steps_per_s": env_rate(env, args.seconds),
                        "step_mode": step_mode(env)}   # after env_rate's steps, which capture the graph
                for update in args.ppo_update:
                    row = {**base, "ppo_update": update}
                    try:   # a PPO value rsl_rl refuses (--cfg)
                        runner = make_runner(env, train_cfg, update) if args.ppo_iterations else None
                    except ValueError as e:
                        p.error(str(e))
                    row["ppo_env_steps_per_s"] = ppo_rate(runner, args.ppo_iterations) if runner else None
                    # our PPO's policy and mini-batch steps as CUDA graphs, or not (rsl_rl's; the CPU; a failed capture)
                    row["ppo_mode"] = ("graph" if getattr(runner.alg, "graphs_captured", False) else "eager") if runner else "-"
                    if runner and args.breakdown:
                        row["ppo_iteration_ms"] = ppo_breakdown(runner, args.ppo_iterations)
                    if args.feedforward and sim == sims[0] and update == args.ppo_update[0]:   # the same on either simulator
                        row["feedforward_ms"] = feedforward_ms(env_cfg, n, device, args.seconds)
                    rows.append(row)
                    ppo = f"{row['ppo_env_steps_per_s']:>14,.0f}" if row["ppo_env_steps_per_s"] else f"{'-':>14}"
                    print(f"{task:<16}{sim:<8}{n:>6}{row['physics_steps_per_s']:>18,.0f}{row['env_steps_per_s']:>14,.0f}"
                          f"{row['step_mode']:>7}{update:>8}{row['ppo_mode']:>7}{ppo}", flush=True)
                    del runner
                del env
    if any("ppo_iteration_ms" in r for r in rows):
        print(f"\nms per PPO iteration ({', '.join(BREAKDOWN)}; a device sync after each part)")
        print(f"{'task':<16}{'sim':<8}{'envs':>6}{'update':>8}" + "".join(f"{k:>10}" for k in BREAKDOWN) + f"{'sum':>10}")
        for r in rows:
            b = r.get("ppo_iteration_ms")
            if b:
                print(f"{r['task']:<16}{r['sim']:<8}{r['num_envs']:>6}{r['ppo_update']:>8}" + "".join(f"{b[k]:>10.1f}" for k in BREAKDOWN)
                      + f"{sum(b.values()):>10.1f}")
    for r in rows:
        if "feedforward_ms" in r:
            f = r["feedforward_ms"]
            print(f"{r['task']} at {r['num_envs']} envs, SLIP FSM + IK alone per control step: "
                  f"torch ({device}) {f['torch']:.3f} ms, numpy {f['numpy']:.3f} ms")
    ratios = backend_ratios(rows)
    for r in ratios:
        print(f"{r['task']} at {r['num_envs']} envs, MujocoSim / WarpSim: simulator step "
              f"{r['physics']:.1f}x, full env step {r['env_step']:.1f}x")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"info": info, "results": rows, "mujoco_over_warp": ratios}, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
