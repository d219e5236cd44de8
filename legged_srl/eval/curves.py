"""Training curves from a run's tensorboard log, and the paper's "training steps"."""
import os

from ..rl.checkpoints import read_run_config

EPISODE_LENGTH = "Train/mean_episode_length"
MEAN_REWARD = "Train/mean_reward"
JUMPS = "/jump/per_episode"
CONVERGED_LENGTH = 950   # paper §4: converged = mean episode length consistently above 950 of 1000 ...
REWARD_WINDOW = 10       # ... and the reward stable: its mean over this many iterations ...
REWARD_STABLE_FRAC = 0.1  # ... within this share of the last such mean, from then on
MIN_JUMPS = 5            # the second criterion: the first iteration with this many jumps per episode


def read_run(dirs, tags=(EPISODE_LENGTH,), require=True, starts=None):
    """{tag: ([iteration], [value])} over run dirs continued one after another (--resume). With
    require, a dir without an episode-length log is an error; else it adds nothing (no episode ended).
    ``starts``, a list, gets each dir's first logged episode-length iteration (None: it has none):
    where each --resume sitting began."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    out = {tag: ([], []) for tag in tags}
    for d in dirs:
        if not os.path.isdir(d):
            raise ValueError(f"{d!r} is not a run directory")
        ea = EventAccumulator(d)
        ea.Reload()
        have = set(ea.Tags()["scalars"])
        if require and EPISODE_LENGTH not in have:
            raise ValueError(f"{d!r} has no tensorboard training log ({EPISODE_LENGTH})")
        if starts is not None:
            starts.append(ea.Scalars(EPISODE_LENGTH)[0].step if EPISODE_LENGTH in have else None)
        for tag in tags:
            if tag in have:
                last = out[tag][0][-1] if out[tag][0] else -1
                for e in ea.Scalars(tag):
                    if e.step > last:  # a resumed run repeats no iteration
                        out[tag][0].append(e.step)
                        out[tag][1].append(e.value)
    return out


def resume_chain(run_dir):
    """[first run, ..., run_dir]: the runs run_dir was resumed from (config.yaml's ``resumed_from``),
    oldest first, as far as they are beside it; so a run trained in several --resume sittings reads
    as one curve."""
    chain, seen = [run_dir], {os.path.realpath(run_dir)}
    while True:
        source = read_run_config(chain[0]).get("resumed_from")
        if not source:
            break
        # the checkpoint path may come from another machine: look for its run beside this one
        prev = os.path.join(os.path.dirname(chain[0]), os.path.basename(os.path.dirname(source)))
        if not os.path.isdir(prev) or os.path.realpath(prev) in seen:
            break
        seen.add(os.path.realpath(prev))
        chain.insert(0, prev)
    return chain


def converged_iteration(iterations, lengths, rewards, threshold=CONVERGED_LENGTH):
    """The paper's convergence: the first iteration from which, to the end of the log, the mean
    episode length stays above threshold and the reward is stable (its REWARD_WINDOW-iteration
    mean within REWARD_STABLE_FRAC of the last one's); None if it never does. ``rewards`` go with
    ``iterations``."""
    if not len(iterations):
        return None
    windows = [rewards[max(0, i - REWARD_WINDOW + 1):i + 1] for i in range(len(rewards))]
    smooth = [sum(w) / len(w) for w in windows]
    final = smooth[-1]
    first = None
    for it, v, r in zip(iterations, lengths, smooth):
        if v > threshold and abs(r - final) <= REWARD_STABLE_FRAC * abs(final):
            first = it if first is None else first
        else:
            first = None
    return first


def jumping_iteration(iterations, jumps, min_jumps=MIN_JUMPS):
    """The first iteration whose finished episodes made >= min_jumps jumps on average; None if none."""
    return next((it for it, j in zip(iterations, jumps) if j >= min_jumps), None)
