"""The shear scenes' charts (rank 0): Fig. 6, Figs. 9b/10b and Fig. 11 analogues, load vs angle."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ... import post
from .measures import trellis_load


def _outline(ax, L):
    ax.plot([0, L, L, 0, 0], [0, 0, L, L, 0], "k--", lw=1.0, label="undeformed")


def _mesh(ax, polys, **kw):
    from matplotlib.collections import PolyCollection
    ax.add_collection(PolyCollection(polys, **kw))


def _frame(ax, data, title):
    pts = np.concatenate([data["def"].reshape(-1, 2), data["ref"].reshape(-1, 2)])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = 0.05 * (hi - lo).max()
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title, fontsize=9)


def _title(run):
    s = run.steps[-1]
    lawtxt = run.cfg.law if run.cfg.law == "orthotropic" else f"non-orthogonal ({run.cfg.form})"
    return (f"{lawtxt}, {run.cfg.control} control\np = {s['load_N_per_m']:.4g} N/m, "
            f"Δ = {s['conjugate_displacement_m'] * 1e3:.4g} mm")


def _save(fig, out, name, files, suptitle=None):
    """The figure, with its title, as out/name; its name appended to ``files``."""
    if suptitle:
        fig.suptitle(suptitle, fontsize=10)
    post.save_figure(fig, Path(out) / name)
    files.append(name)


def plot_all(geometry, runs, out) -> list:
    """Fig. 6, Figs. 9b/10b and Fig. 11 analogues, and the load–angle curve (rank 0).

    geometry: the scene's ShearGeometry; runs: solved ShearRuns (their ``plot_data``); out: the
    folder. Returns the PNG file names."""
    plt = post.plt()
    data = [r.plot_data for r in runs if r.plot_data is not None]
    tag = geometry.name.replace("-", "_")
    files = []
    # Fig. 6: deformed shapes side by side on the undeformed outline
    fig, axs = plt.subplots(1, len(data), figsize=(4.6 * len(data), 4.4), squeeze=False)
    for ax, d, r in zip(axs[0], data, runs):
        _mesh(ax, d["def"], facecolors="#cfe3f5", edgecolors="#1f4e79", linewidths=0.6)
        _outline(ax, d["L"])
        _frame(ax, d, _title(r))
        ax.legend(loc="lower right", fontsize=7)
    _save(fig, out, f"{tag}_shapes.png", files,
          f"{geometry.name}: deformed shapes (Fig. 6 analogue)")
    # Figs. 9b/10b: deformed mesh with the two material directions as arrows
    fig, axs = plt.subplots(1, len(data), figsize=(4.6 * len(data), 4.6), squeeze=False)
    for ax, d, r in zip(axs[0], data, runs):
        _mesh(ax, d["def"], facecolors="none", edgecolors="0.6", linewidths=0.5)
        c = d["def"].mean(axis=1)
        h = d["L"] / r.cfg.n * 0.8
        names = ("warp", "weft") if d["law"] != "orthotropic" else ("axis 1", "axis 2")
        ax.quiver(c[:, 0], c[:, 1], d["dir1"][:, 0] * h, d["dir1"][:, 1] * h, color="tab:red",
                  angles="xy", scale_units="xy", scale=1, width=0.006, label=names[0])
        ax.quiver(c[:, 0], c[:, 1], d["dir2"][:, 0] * h, d["dir2"][:, 1] * h, color="tab:blue",
                  angles="xy", scale_units="xy", scale=1, width=0.006, label=names[1])
        _frame(ax, d, _title(r) + f"\nangle between directions {d['angle'].min():.1f}–"
                                  f"{d['angle'].max():.1f}°")
        ax.legend(loc="lower right", fontsize=7)
    _save(fig, out, f"{tag}_directions.png", files,
          f"{geometry.name}: material directions (Figs. 9b/10b analogue)")
    # Fig. 11: strains along both directions as colour maps
    from matplotlib.collections import PolyCollection
    fig, axs = plt.subplots(len(data), 2, figsize=(9.2, 4.2 * len(data)), squeeze=False)
    vmax = max(max(float(np.abs(d["strains"][:, :2]).max()) for d in data), 1e-12)
    for row, (d, r) in enumerate(zip(data, runs)):
        for col in range(2):
            ax = axs[row][col]
            vals = d["strains"][:, col]
            pc = PolyCollection(d["def"], array=vals, cmap="coolwarm", edgecolors="0.4",
                                linewidths=0.3)
            pc.set_clim(-vmax, vmax)                  # one scale for all panels
            ax.add_collection(pc)
            fig.colorbar(pc, ax=ax, shrink=0.8, label="strain [-]")
            nm = ("warp", "weft")[col] if d["law"] != "orthotropic" else f"line along axis {col + 1}"
            kind = "log yarn strain" if d["law"] != "orthotropic" else "log strain"
            _frame(ax, d, f"{r.label}: {kind}, {nm}\ncell values in "
                          f"[{vals.min():.3g}, {vals.max():.3g}]")
    _save(fig, out, f"{tag}_strains.png", files,
          f"{geometry.name}: strains along the yarns (Fig. 11 analogue; one colour scale)")
    # load vs centre yarn angle, FE and trellis closed form
    fig, ax = plt.subplots(figsize=(5.2, 3.8))
    th = np.linspace(min(r.theta_end for r in runs) - 2.0, 90.0, 200)
    fab = runs[0]._fab_ref
    ax.plot(th, trellis_load(fab, th, geometry.m, geometry.kappa), "k-", label="trellis closed form")
    for r in runs:
        if r.cfg.law != "non-orthogonal":
            continue
        ax.plot([s["centre_yarn_angle_deg"] for s in r.steps], [s["load_N_per_m"] for s in r.steps],
                "o", label=f"FE, {r.label}")
    ax.invert_xaxis()
    ax.set_xlabel("centre yarn angle [deg]")
    ax.set_ylabel("edge traction p [N/m]")
    ax.set_title(f"{geometry.name}: load vs yarn angle", fontsize=10)
    ax.legend(fontsize=8)
    _save(fig, out, f"{tag}_load_angle.png", files)
    return files
