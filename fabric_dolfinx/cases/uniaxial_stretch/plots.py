"""The uniaxial stretch's chart: edge force against stretch, FE and closed form (rank 0)."""
from __future__ import annotations

import numpy as np

from ... import post
from .measures import closed_form_force


def plot_force(steps, fab, cfg, path):
    plt = post.plt()
    fig, ax = plt.subplots(figsize=(5, 3.5))
    lam = np.linspace(1.0, cfg.stretch, 50)
    ax.plot(lam, [closed_form_force(fab, x, cfg.side_m) for x in lam], "k-", label="closed form")
    ax.plot([s["stretch"] for s in steps], [s["edge_force_N"] for s in steps], "o", label="FE")
    ax.set_xlabel("stretch ratio λ [-]")
    ax.set_ylabel("edge force [N]")
    ax.legend()
    ax.set_title("uniaxial stretch along the warp")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
