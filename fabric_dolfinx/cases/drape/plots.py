"""The drape's charts (rank 0): yarn-angle plan views (FE and fishnet), the edge profile, the
diagonal's angle and its gap to the dome, energies and tool forces."""
from __future__ import annotations

import math

import numpy as np

from ... import post
from .measures import bridge_gap_m


def _mirror(P):
    """The four symmetric copies of plan points (..., 2)."""
    out = []
    for sx in (1, -1):
        for sy in (1, -1):
            out.append(P * np.array([sx, sy]))
    return out


def plots(out, res, net, history, cfg, thickness_m):
    """Write the four PNGs into ``out`` from the gathered results ``res``, the fishnet ``net``,
    the energy ``history`` and the config (the moulds' sizes)."""
    plt = post.plt()
    from matplotlib.collections import PolyCollection
    R_mm = 1e3 * cfg.dome_radius_m
    cur = res["cells"]["current"]
    # acute angle between the yarns: the mirrored quadrants shear the other way (θ ↔ 180° − θ)
    ang = np.minimum(res["cells"]["angle_deg"], 180.0 - res["cells"]["angle_deg"])
    vmin, vmax = 30.0, 90.0
    fig, axs = plt.subplots(1, 2, figsize=(12, 5.6))
    ax = axs[0]
    for Pm in _mirror(cur[:, :, :2] * 1e3):
        pc = PolyCollection(Pm, array=ang, cmap="viridis", edgecolors="none")
        pc.set_clim(vmin, vmax)
        ax.add_collection(pc)
    ax.set_title(f"FE drape (explicit), n = {cfg.n}: acute yarn angle [deg]", fontsize=10)
    ax2 = axs[1]
    X, Y = net.nodes[..., 0] * 1e3, net.nodes[..., 1] * 1e3
    acute = np.minimum(net.cell_angle_deg, 180.0 - net.cell_angle_deg)
    m = ax2.pcolormesh(X, Y, acute, cmap="viridis", vmin=vmin, vmax=vmax, shading="flat")
    ax2.set_title(f"fishnet drape, spacing {net.spacing_m * 1e3:g} mm: acute yarn angle [deg]", fontsize=10)
    for a_ in axs:
        t = np.linspace(0, 2 * np.pi, 200)
        a_.plot(R_mm * np.cos(t), R_mm * np.sin(t), "w--", lw=0.8)
        a_.set_aspect("equal")
        a_.set_xlim(-230, 230)
        a_.set_ylim(-230, 230)
        a_.set_xlabel("x [mm]")
        a_.set_ylabel("y [mm]")
    fig.colorbar(m, ax=axs, shrink=0.8)
    fig.savefig(out / "yarn_angle_plan.png", dpi=110)
    plt.close(fig)

    # edge profile (Fig. 16): free edges of the blank in plan view
    ref = res["cells"]["reference"]
    Lq = ref[:, :, 0].max()
    fig, ax = plt.subplots(figsize=(6, 6))
    edge = (np.abs(ref[:, :, 0] - Lq) < 1e-9) | (np.abs(ref[:, :, 1] - Lq) < 1e-9)
    pts = cur[edge][:, :2] * 1e3
    for k, Pm in enumerate(_mirror(pts)):
        ax.plot(Pm[:, 0], Pm[:, 1], "b.", ms=3, label="FE edge" if k == 0 else None)
    B = np.concatenate([net.nodes[0, :], net.nodes[-1, :], net.nodes[:, 0], net.nodes[:, -1]])
    ax.plot(B[:, 0] * 1e3, B[:, 1] * 1e3, "r.", ms=2, label="fishnet edge")
    sq = 500 * cfg.blank_side_m * np.array([[-1, -1], [1, -1], [1, 1], [-1, 1], [-1, -1]])
    ax.plot(sq[:, 0], sq[:, 1], "k-", lw=1, label="initial blank")
    t = np.linspace(0, 2 * np.pi, 200)
    ax.plot(R_mm * np.cos(t), R_mm * np.sin(t), "k--", lw=0.8, label="dome equator")
    ax.set_aspect("equal")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_title("edge profile of the draped blank (plan view)")
    fig.savefig(out / "edge_profile.png", dpi=110)
    plt.close(fig)

    # yarn angle along the diagonal; the sheet's gap to the dome near its foot
    fig, (ax, axp, axg) = plt.subplots(1, 3, figsize=(16, 4), gridspec_kw={"width_ratios": [3, 2, 2]})
    d = res["diagonal"]
    R = cfg.dome_radius_m
    r = np.asarray(d["plan_radius_m"])             # the fishnet's meridian arc: on the dome
    arc = np.where(r < R, np.radians(d["polar_angle_deg"]) * R, 0.5 * math.pi * R + (r - R))
    ax.plot(arc * 1e3, d["angle_deg"], "o-", ms=3, label="FE")
    s, a = net.diagonal()
    ax.plot(s * 1e3, np.minimum(a, 180.0 - a), "-", label="fishnet")
    ax.axvline(0.5 * math.pi * R * 1e3, color="k", ls="--", lw=0.8, label="equator")
    ax.set_xlabel("meridian arc from the apex on the diagonal (on the base: πR/2 + r − R) [mm]")
    ax.set_ylabel("yarn angle [deg]")
    ax.legend()
    # by deformed polar angle: the measure that converges with the mesh
    over = np.asarray(d["plan_radius_m"]) < R                  # over the dome in plan view
    axp.plot(np.asarray(d["polar_angle_deg"])[over], np.asarray(d["angle_deg"])[over], "o-", ms=3,
             label="FE")
    n = net.n
    idx = np.arange(n, 2 * n + 1)
    pts = net.nodes[idx, idx]
    on = np.hypot(pts[:, 0], pts[:, 1]) < R
    pol = np.degrees(np.arctan2(np.hypot(pts[:, 0], pts[:, 1]), np.maximum(pts[:, 2], 0.0)))
    fa = np.minimum(net.node_angle_deg[idx, idx], 180.0 - net.node_angle_deg[idx, idx])
    axp.plot(pol[on], fa[on], "-", label="fishnet")
    wp = res["well_posed"]
    axp.plot(wp["polar_stations_deg"], wp["diagonal_angle_at_stations_deg"], "ks", ms=4,
             label="FE at the stations")
    axp.set_xlabel("deformed polar angle on the diagonal [deg]")
    axp.set_ylabel("yarn angle [deg]")
    axp.set_xlim(0.0, 90.0)
    axp.legend(fontsize=8)
    g = res["diagonal_nodes"]
    pol = np.asarray(g["polar_angle_deg"])
    axg.plot(pol, np.asarray(g["gap_to_dome_m"]) * 1e3, "o", ms=3, label="FE diagonal nodes")
    th = np.linspace(60.0, math.degrees(math.atan2(cfg.cavity_radius, cfg.gap)), 200)  # to the rim
    axg.plot(th, bridge_gap_m(th, R, thickness_m, cfg.cavity_radius, cfg.gap) * 1e3, "-",
             label=f"straight bridge from θ_t = {res['liftoff_polar_angle_deg']:.1f}°")
    axg.axhline(0.0, color="k", lw=0.6)
    axg.set_xlim(60.0, 91.0)
    axg.set_xlabel("polar angle [deg]")
    axg.set_ylabel("gap of the mid-surface to the dome [mm]")
    axg.set_title("the sheet leaves the dome (fishnet: 0)", fontsize=10)
    axg.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "diagonal_angle.png", dpi=110)
    plt.close(fig)

    # energies and tool force
    h = [r.as_dict() for r in history]
    t = np.array([r["t"] for r in h]) * 1e3
    fig, axs = plt.subplots(1, 2, figsize=(11, 4))
    for key in ("internal", "kinetic", "penalty", "friction", "damping", "gravity_work", "tool_work"):
        axs[0].plot(t, [r[key] for r in h], label=key)
    axs[0].plot(t, [r["balance"] for r in h], "k--", label="balance")
    axs[0].set_xlabel("t [ms]")
    axs[0].set_ylabel("energy [J]")
    axs[0].legend(fontsize=7)
    axs[1].plot(t, [r["tool_force_N"]["upper"][2] for r in h], label="upper mould, F_z (up)")
    axs[1].plot(t, [-r["tool_force_N"]["lower"][2] for r in h], label="lower mould, −F_z (down)")
    axs[1].set_xlabel("t [ms]")
    axs[1].set_ylabel("force on the quarter model [N]")
    axs[1].legend()
    fig.tight_layout()
    fig.savefig(out / "energy_force.png", dpi=110)
    plt.close(fig)
