"""The picture frame's chart: frame force against shear angle, FE and closed form (rank 0)."""
from __future__ import annotations

from ... import post


def plot_force(steps, closed, path, title=""):
    plt = post.plt()
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(10, 3.8))
    g = [s["shear_angle_deg"] for s in steps]
    ax.plot(g, [s["frame_force_N"] for s in steps], "o", label="FE")
    ax2.plot(g, [s["shear_force_N_per_m"] for s in steps], "o", label="FE")
    if closed is not None:
        ax.plot(closed["shear_angle_deg"], closed["frame_force_N"], "k-", label="closed form")
        ax2.plot(closed["shear_angle_deg"], closed["shear_force_N_per_m"], "k-", label="closed form")
    ax.set_ylabel("frame force F [N]")
    ax2.set_ylabel("normalised shear force F_sh [N/m]")
    for a in (ax, ax2):
        a.set_xlabel("shear angle γ [deg]")
        a.legend(fontsize=8)
    fig.suptitle(title, fontsize=10)
    post.save_figure(fig, path)
