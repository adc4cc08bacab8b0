"""The bias extension's charts (matplotlib, rank 0): the curves against elongation and the
plan view of the deformed specimen with its zones."""
from __future__ import annotations

import numpy as np

from ... import post
from .measures import CORNER_RADIUS_M, kinematic_angle_deg, kinematic_limit


def plot_curves(rows, cfg, path, title=""):
    """Centre angle (with the kinematic curve), clamp force and max yarn strain vs elongation."""
    plt = post.plt()
    e = np.array([0.0] + [r["elongation"] for r in rows])
    th = np.array([90.0] + [r["centre_angle_deg"] for r in rows])
    fc = np.array([0.0] + [r["clamp_force_N"] for r in rows])
    ey = np.array([0.0] + [r["max_yarn_strain"] for r in rows])
    ei = np.array([0.0] + [r["max_yarn_strain_interior"] for r in rows])
    lim = kinematic_limit(cfg.length_m, cfg.width_m)
    ek = np.linspace(0.0, lim, 400)
    fig, axs = plt.subplots(1, 3, figsize=(13.5, 4.2))
    ax = axs[0]
    ax.plot(100 * ek, kinematic_angle_deg(ek, cfg.length_m, cfg.width_m), "k-",
            label="pin-jointed kinematics")
    ax.plot(100 * e, th, "o-", ms=3, label="FE centre yarn angle")
    if cfg.jamming:
        ax.axhline(cfg.jamming_angle_deg, color="r", ls="--", lw=1,
                   label=f"θ_j = {cfg.jamming_angle_deg:.1f}°")
    ax.set_ylabel("centre yarn angle [deg]")
    ax.set_ylim(0, 95)
    axs[1].plot(100 * e, fc, "o-", ms=3)
    axs[1].set_ylabel("clamp force [N]")
    if fc.max() > 50 * max(fc[e <= 0.12].max(initial=0.0), 1e-9):
        axs[1].set_yscale("symlog", linthresh=1.0)
    axs[2].plot(100 * e, 100 * ey, "o-", ms=3, label="max, all points")
    axs[2].plot(100 * e, 100 * ei, "s-", ms=3,
                label=f"max, > {1000 * CORNER_RADIUS_M:.0f} mm from the clamp corners")
    axs[2].set_ylabel("max yarn strain |ε_α|, |ε_γ| [%]")
    for a in axs:
        a.axvline(100 * lim, color="k", ls=":", lw=1, label="kinematic limit" if a is not
                  axs[1] else None)
        a.set_xlabel("elongation d/H [%]")
    axs[0].legend(fontsize=8)
    axs[2].legend(fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_force_displacement(curve, path, title="", measured=None, valid=None, length_m=None):
    """Clamp force [N] against clamp displacement [mm], with a measured curve (d [mm], F [N]) if
    given and where the run passes the kinematic limit / the yarn-strain bound (``valid``, from
    measures.validity, with the specimen ``length_m``)."""
    plt = post.plt()
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    ax.plot(curve["displacement_mm"], curve["force_N"], "o-", ms=3, label="FE")
    if measured is not None:
        ax.plot(measured[0], measured[1], "k.", ms=4, label="measured")
    if valid is not None and length_m is not None:
        for key, ls, lab in (("past_kinematic_limit_from_elongation", ":", "kinematic limit"),
                             ("yarn_strain_bound_passed_from_elongation", "--",
                              "yarn strain bound")):
            if valid.get(key) is not None:
                ax.axvline(1000 * valid[key] * length_m, color="r", ls=ls, lw=1, label=lab)
    ax.set_xlabel("clamp displacement [mm]")
    ax.set_ylabel("clamp force [N]")
    ax.legend(fontsize=8)
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_field(data, zones, stats, path, title=""):
    """Plan view of the deformed specimen: the yarn angle field, the zones by reference
    position (the pin-jointed net's) and the zones by angle; ``zones`` = (by position,
    by angle) per cell, 1/2/3 for I/II/III."""
    from matplotlib.collections import PolyCollection
    from matplotlib.patches import Patch
    plt = post.plt()
    _, _, ang, poly = data
    fig, axs = plt.subplots(1, 3, figsize=(14, 7.5))
    pc = PolyCollection(1000 * poly, array=ang, cmap="viridis", edgecolors="none")
    axs[0].add_collection(pc)
    fig.colorbar(pc, ax=axs[0], label="yarn angle [deg]", shrink=0.7)
    axs[0].set_title("yarn angle (cell averages)", fontsize=10)
    colours = np.array([[0.85, 0.85, 0.85], [0.35, 0.6, 0.9], [0.9, 0.45, 0.3]])
    for ax, z, key, name in ((axs[1], zones[0], "by_position", "by reference position"),
                             (axs[2], zones[1], "by_angle", "by yarn angle")):
        ax.add_collection(PolyCollection(1000 * poly, facecolors=colours[z - 1],
                                         edgecolors="none"))
        handles = []
        for k, zn in enumerate(("I", "II", "III")):
            st = stats[key][zn]
            text = (f"{zn}: {100 * st['area_fraction']:.0f} % of the area, mean "
                    f"{st['mean_angle_deg']:.1f}°" if st["mean_angle_deg"] is not None
                    else f"{zn}: empty")
            handles.append(Patch(color=colours[k], label=text))
        ax.legend(handles=handles, fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.07))
        ax.set_title(f"zones {name}: I grips, II, III centre", fontsize=10)
    for ax in axs:
        ax.set_aspect("equal")
        ax.autoscale_view()
        ax.set_xlabel("x [mm]")
        ax.set_ylabel("y [mm]")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
