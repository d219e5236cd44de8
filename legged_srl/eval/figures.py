"""The paper's time-series figures from EpisodeRecorder traces (evaluate.py, play.py --video)."""
import os


def trace_plots(out, traces, task):
    """One PNG per figure (velocity vs target, body-position error, foot error, body height), one
    panel per trace; returns the paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    os.makedirs(out, exist_ok=True)
    files = []
    for name, keys, ylabel in [("velocity", [("vx", "vx_target"), ("vz", "vz_target")], "CoM velocity (m/s)"),
                               ("body_position_error", [("pos_err", None)], "body position error (m)"),
                               ("foot_error", [("foot_err", None)], "foot error, base frame (m)"),
                               ("body_height", [("com_z", "com_z_target")], "CoM height (m)")]:
        fig, axes = plt.subplots(1, len(traces), figsize=(6 * len(traces), 3.2), squeeze=False)
        for ax, (label, tr) in zip(axes[0], traces.items()):
            for k, ref in keys:
                ax.plot(tr["t"], tr[k], label=k)
                if ref:
                    ax.plot(tr["t"], tr[ref], "--", label=ref)
            ax.set_title(f"{task}: {label}")
            ax.set_xlabel("time (s)")
            ax.set_ylabel(ylabel)
            ax.legend(fontsize=7)
        fig.tight_layout()
        path = os.path.join(out, f"{name}.png")
        fig.savefig(path, dpi=90)
        plt.close(fig)
        files.append(path)
    return files
