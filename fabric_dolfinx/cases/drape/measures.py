"""What the drape measures: the equator point on the diagonal, apex, flange and dome minima, the
closed-form lift-off of a taut sheet and its straight bridge, and the sheet's gaps to the dome."""
from __future__ import annotations

import math

import numpy as np

from ... import fishnet


def drape_measures(ref, cur, ang, R, c):
    """Equator angle on the diagonal, apex angle, flange/dome minima from gathered cells.

    The diagonal: the cell edges whose reference vertices lie on x = y; the angle of an edge is
    the mean of its two mirror cells (acute angle), placed at the edge's current midpoint. The
    equator point on the diagonal is where the draped diagonal crosses the equator circle in plan
    view, i.e. reaches the distance R + c/2 (the mid-surface on the dome's equator) from the axis;
    the angle there is interpolated linearly between the two edges that bracket it. (A plan
    position, not an arc length along the sheet: waves of the sheet in the gap lengthen the arc
    but not the plan distance. The fishnet's equator point is the same point of its net.)"""
    tol = 1e-9
    on_diag = np.abs(ref[:, :, 0] - ref[:, :, 1]) < tol            # (nc, 3)
    edge_cells = np.where(on_diag.sum(axis=1) == 2)[0]
    keys = {}
    for k in edge_cells:                       # two vertices on the diagonal: one edge
        idx = np.where(on_diag[k])[0]
        r0 = ref[k, idx, 0]
        key = round(float(r0.min()), 9)
        lo, hi = idx[np.argmin(r0)], idx[np.argmax(r0)]
        keys.setdefault(key, []).append((k, cur[k, lo], cur[k, hi]))
    s_keys = sorted(keys)
    acute = np.minimum(ang, 180.0 - ang)
    mids_ang, seg = [], []
    for key in s_keys:
        entries = keys[key]
        mids_ang.append(np.mean([acute[k] for k, _, _ in entries]))
        seg.append((entries[0][1], entries[0][2]))
    seg = np.array(seg)                                               # (ne, 2, 3)
    lengths = np.linalg.norm(seg[:, 1] - seg[:, 0], axis=1)
    s_nodes = np.concatenate([[0.0], np.cumsum(lengths)])
    s_mid = 0.5 * (s_nodes[1:] + s_nodes[:-1])
    mid = seg.mean(axis=1)
    r_mid = np.hypot(mid[:, 0], mid[:, 1])
    polar = np.degrees(np.arctan2(r_mid, mid[:, 2]))
    mids_ang = np.array(mids_ang)
    r_eq = R + 0.5 * c
    eq = fishnet.at_first_crossing(r_mid, mids_ang, r_eq)
    centroid = cur.mean(axis=1)
    rc = np.hypot(centroid[:, 0], centroid[:, 1])
    at_apex = np.where(np.all(np.abs(ref[:, :, :2]).min(axis=1) < tol, axis=1)
                       & (np.linalg.norm(ref[:, :, :2], axis=2).min(axis=1) < tol))[0]
    flange = rc > R + c
    dome = rc < R
    return {"equator_diagonal_angle_deg": eq, "equator_plan_radius_m": r_eq,
            "apex_angle_deg": float(np.mean(acute[at_apex])),
            "min_angle_flange_deg": float(acute[flange].min()) if flange.any() else float("nan"),
            "min_angle_dome_deg": float(acute[dome].min()) if dome.any() else float("nan"),
            "diagonal": {"arc_m": s_mid, "plan_radius_m": r_mid, "polar_angle_deg": polar,
                         "angle_deg": mids_ang,
                         "gap_to_dome_m": np.linalg.norm(mid, axis=1) - (R + 0.5 * c)}}


def liftoff_polar_angle_deg(R, c, cavity_radius, flange_gap) -> float:
    """Polar angle [deg] where a taut sheet's mid-surface leaves the dome (closed form).

    The mid-surface lies at R + c/2 on the dome and passes the cavity's rim corner, the point
    P = (√(Rc² − g²), g) in a meridian plane, at c/2 (the sheet wraps under it). In tension the
    meridian between is the straight line tangent to the circle R + c/2 at polar angle θ_t and
    at c/2 from P on the dome's side: n(θ_t)·P = R + c, so θ_t = polar(P) − acos((R + c)/|P|).
    (The 2D meridian picture: a diagonal's meridian is not a geodesic of the bridge, but the
    bridge is a cone about the axis, so every meridian is a straight generator.)"""
    r_p = math.sqrt(cavity_radius ** 2 - flange_gap ** 2)
    P = math.hypot(r_p, flange_gap)
    return math.degrees(math.atan2(r_p, flange_gap) - math.acos((R + c) / P))


def bridge_gap_m(polar_deg, R, c, cavity_radius, flange_gap):
    """Gap [m] between the straight bridge of :func:`liftoff_polar_angle_deg` and the dome's
    mid-surface sphere R + c/2 at polar angle θ: (R + c/2)·(1/cos(θ − θ_t) − 1); 0 above θ_t."""
    th_t = liftoff_polar_angle_deg(R, c, cavity_radius, flange_gap)
    d = np.radians(np.maximum(np.asarray(polar_deg, dtype=float) - th_t, 0.0))
    return (R + 0.5 * c) * (1.0 / np.cos(d) - 1.0)


def diagonal_node_gaps(ref, cur, R, c, cavity_radius, flange_gap):
    """The draped diagonal's nodes (reference x = y) up to the cavity's rim, sorted by polar
    angle: polar angle [deg], gap of the node to the dome's mid-surface sphere |x| − (R + c/2)
    [m], and the closed-form straight bridge's gap at the same polar angle [m]."""
    X = cur.reshape(-1, 3)[np.abs(ref.reshape(-1, 3)[:, 0] - ref.reshape(-1, 3)[:, 1]) < 1e-9]
    X = np.unique(np.round(X, 12), axis=0)
    r = np.hypot(X[:, 0], X[:, 1])
    X = X[r <= math.sqrt(cavity_radius ** 2 - flange_gap ** 2) + c]
    pol = np.degrees(np.arctan2(np.hypot(X[:, 0], X[:, 1]), X[:, 2]))
    o = np.argsort(pol)
    pol, X = pol[o], X[o]
    return {"polar_angle_deg": pol, "gap_to_dome_m": np.linalg.norm(X, axis=1) - (R + 0.5 * c),
            "bridge_gap_m": bridge_gap_m(pol, R, c, cavity_radius, flange_gap)}


#: polar-angle bands [deg] of :func:`dome_gaps`
GAP_BANDS_DEG = (0.0, 40.0, 60.0, 75.0, 85.0)


def dome_gaps(ref, cur, R, c, bands_deg=GAP_BANDS_DEG, lifted_m=0.5e-3):
    """How far the sheet stands off the dome: for the nodes above the dome (plan radius < R),
    the gap |x| − (R + c/2) [m] of each, summarised per polar-angle band [lo, hi) (the last band
    up to 90°): the largest gap and the fraction of the band's nodes lifted by more than
    ``lifted_m`` [m]. Wrinkles and bulges in the clearance between dome and cavity (2.42 mm for
    the paper's moulds) show here; the fishnet lies on the dome everywhere."""
    X = np.unique(np.round(cur.reshape(-1, 3), 12), axis=0)
    r = np.hypot(X[:, 0], X[:, 1])
    X, r = X[r < R], r[r < R]
    gap = np.linalg.norm(X, axis=1) - (R + 0.5 * c)
    pol = np.degrees(np.arctan2(r, X[:, 2]))
    edges = list(bands_deg) + [90.0 + 1e-9]
    out = {"band_lo_deg": [], "band_hi_deg": [], "max_gap_m": [], "lifted_fraction": [],
           "lifted_threshold_m": lifted_m}
    for lo, hi in zip(edges[:-1], edges[1:]):
        m = (pol >= lo) & (pol < hi)
        out["band_lo_deg"].append(lo)
        out["band_hi_deg"].append(min(hi, 90.0))
        out["max_gap_m"].append(float(gap[m].max()) if m.any() else float("nan"))
        out["lifted_fraction"].append(float(np.mean(gap[m] > lifted_m)) if m.any() else float("nan"))
    return out


# ------------------------------------------------------------------- well-posed measures
#: polar angles [deg] at which the diagonal's yarn angle is reported (by deformed polar angle)
POLAR_STATIONS_DEG = (45.0, 60.0, 70.0, 75.0, 80.0)
#: the finer stations, every 5° from 45° to 85° (the pressed variant is compared with the
#: fishnet at these; past the last point on the dome a value is NaN)
POLAR_BINS_DEG = tuple(float(a) for a in range(45, 90, 5))
#: a diagonal point lies on the dome when its gap to the dome's mid-surface is below this [m]
ON_DOME_TOL_M = 0.25e-3
#: the sheet has left the dome where its diagonal's gap passes this [m]
LIFTED_M = 0.5e-3


def at_polar_angles(polar_deg, angle_deg, stations=POLAR_STATIONS_DEG) -> list:
    """The yarn angle [deg] interpolated linearly at the polar angles ``stations`` along a
    diagonal given by deformed polar angle (increasing); NaN outside the points' range."""
    p, a = np.asarray(polar_deg, float), np.asarray(angle_deg, float)
    o = np.argsort(p)
    p, a = p[o], a[o]
    return [float(np.interp(s, p, a)) if p.size and p[0] <= s <= p[-1] else float("nan")
            for s in stations]


#: the dome-side equator value needs the diagonal on the dome up to at least this polar angle
EQUATOR_REACH_DEG = 80.0


def dome_side_equator_deg(polar_deg, angle_deg, on_dome, reach_deg=EQUATOR_REACH_DEG) -> float:
    """The equator value taken as the fishnet's is (fishnet.FishnetDrape.equator_diagonal_angle_deg):
    the limit from the dome, a quadratic in polar angle through the last three diagonal points
    that lie on the dome, evaluated at 90° (the arc πR/2 from the apex). NaN with fewer than
    three such points, or when the last lies below ``reach_deg`` (a sheet that leaves the dome
    earlier has no dome-side value at the equator: an extrapolation over more than 10° would be
    a guess)."""
    p, a, on = (np.asarray(x) for x in (polar_deg, angle_deg, on_dome))
    sel = np.flatnonzero(on & np.isfinite(a) & (p < 90.0))
    if sel.size < 3 or p[sel].max() < reach_deg:
        return float("nan")
    sel = sel[np.argsort(p[sel])][-3:]
    coef = np.polyfit(p[sel] - 90.0, a[sel], 2)
    return float(coef[-1])


def liftoff_polar_deg(polar_deg, gap_m, lifted_m=LIFTED_M) -> float:
    """The polar angle [deg] where the diagonal leaves the dome: past it the gap to the dome's
    mid-surface stays above ``lifted_m`` (linear between the last point below and the first
    above); NaN when it never rises above, or is above from the apex."""
    p, g = np.asarray(polar_deg, float), np.asarray(gap_m, float)
    o = np.argsort(p)
    p, g = p[o], g[o]
    below = np.flatnonzero(g <= lifted_m)
    if below.size == 0 or below[-1] == p.size - 1:
        return float("nan")
    k = below[-1]
    w = (lifted_m - g[k]) / (g[k + 1] - g[k])
    return float(p[k] + w * (p[k + 1] - p[k]))


def corner_draw_in_m(ref, cur) -> float:
    """How far the blank's corner (the reference point farthest from the axis) has moved towards
    the axis in plan view [m]: its initial plan radius minus its current one."""
    R0 = np.hypot(ref[..., 0], ref[..., 1]).reshape(-1)
    k = int(np.argmax(R0))
    c = cur.reshape(-1, cur.shape[-1])[k]
    return float(R0[k] - math.hypot(c[0], c[1]))


def well_posed(ref, cur, diag, nodes, R, c) -> dict:
    """The measures of the drape that converge with the mesh (unlike the plan-radius equator
    point): the diagonal's yarn angle at POLAR_STATIONS_DEG (and every 5°, POLAR_BINS_DEG) by
    deformed polar angle, the
    dome-side equator value (as the fishnet's), the diagonal's lift-off polar angle, and the
    corner's draw-in. ``diag`` from :func:`drape_measures`, ``nodes`` from
    :func:`diagonal_node_gaps`."""
    mid_gap = np.asarray(diag["gap_to_dome_m"])
    above = np.asarray(diag["plan_radius_m"]) < R            # over the dome in plan view
    on = (mid_gap < ON_DOME_TOL_M) & above
    pol_above, ang_above = (np.asarray(diag[k])[above] for k in ("polar_angle_deg", "angle_deg"))
    return {"polar_stations_deg": list(POLAR_STATIONS_DEG),
            "diagonal_angle_at_stations_deg": at_polar_angles(pol_above, ang_above),
            "polar_bins_deg": list(POLAR_BINS_DEG),
            "diagonal_angle_at_bins_deg": at_polar_angles(pol_above, ang_above, POLAR_BINS_DEG),
            "dome_side_equator_deg": dome_side_equator_deg(diag["polar_angle_deg"],
                                                           diag["angle_deg"], on),
            "liftoff_polar_angle_deg": liftoff_polar_deg(nodes["polar_angle_deg"],
                                                         nodes["gap_to_dome_m"]),
            "corner_draw_in_m": corner_draw_in_m(ref, cur),
            "definitions": {"on_dome_tol_m": ON_DOME_TOL_M, "lifted_m": LIFTED_M,
                            "plan_radius_equator": "equator_diagonal_angle_deg: information only "
                                                   "(it samples the bridge or the dome/base corner)"}}


def fishnet_well_posed(net) -> dict:
    """The same measures of a fishnet drape (it lies on the mould: no lift-off; its nodes'
    central-difference angles along the diagonal)."""
    n = net.n
    idx = np.arange(n, 2 * n + 1)
    pts = net.nodes[idx, idx]
    r = np.hypot(pts[:, 0], pts[:, 1])
    pol = np.degrees(np.arctan2(r, np.maximum(pts[:, 2], 0.0)))
    ang = net.node_angle_deg[idx, idx]
    ang = np.minimum(ang, 180.0 - ang)
    dome = (r < net.dome_radius_m * (1 - 1e-9)) & (pts[:, 2] > 0)
    return {"polar_stations_deg": list(POLAR_STATIONS_DEG),
            "diagonal_angle_at_stations_deg": at_polar_angles(pol[dome], ang[dome]),
            "polar_bins_deg": list(POLAR_BINS_DEG),
            "diagonal_angle_at_bins_deg": at_polar_angles(pol[dome], ang[dome], POLAR_BINS_DEG),
            "dome_side_equator_deg": net.equator_diagonal_angle_deg(),
            "corner_draw_in_m": corner_draw_in_m(net.reference, net.nodes)}
