"""Reference implementation of Grasp Wrench Space (GWS) conventions for palpate.

A test reference for porting, not production code: numpy + scipy (Qhull) only.

Conventions covered (all share the contact model: a frictional point contact at
position p_i with unit normal n_i pointing INTO the object):

  friction pyramid   f_ik = s_i * (n_i + mu (cos t_k t1_i + sin t_k t2_i)),  t_k = 2 pi k / m
                     s_i = 1 (unit normal force) or the measured normal force of contact i;
                     optionally each edge is rescaled to unit length ("normalize_edges").
  wrench             w_ik = [f_ik ; (p_i - c) x f_ik / rho]
  L1 GWS             conv( union_ik w_ik )                                  (Ferrari-Canny, GraspIt "L1 Norm")
  Linf GWS           sum_i conv( {0} u {w_ik}_k )   (Minkowski sum)         (Ferrari-Canny, GraspIt "LInfinity Norm")
  volume             6-D Lebesgue volume of the GWS
  epsilon            min over unit u of h(u) = max_{w in GWS} u.w  when the origin is strictly
                     inside, else 0 (GraspIt reports -1)            eps_from="origin"
  epsilon (Simox)    min over facets f of (b_f - u_f . cbar), cbar = mean of the hull's
                     vertices, reported with or without force closure  eps_from="hull_centroid"

The tangent basis (t1, t2) is palpate's (src/metrics/gws/wrenches.rs): t1 = n x a / |n x a|
with a the coordinate axis least aligned with n (first on ties), t2 = n x t1.

Proposed option for palpate (the measurements are in book/src/grasp-metrics.md, "The paper's magnitudes"): `gws.convention = "simox"`, i.e. the
same L1 wrenches, with epsilon measured from the centroid of the hull's vertices
(eps_from="hull_centroid", Simox GraspStudio's minOffset/distNormCenter) instead of the
origin; volume and force closure unchanged. With mu = 1.4 this lands within 2x of the
paper's Table 4 volumes and epsilons (a calibration on palpate's grasps).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull, QhullError


# ---------------------------------------------------------------------------------------
# Wrenches
# ---------------------------------------------------------------------------------------

def tangent_basis(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """palpate's tangent basis of unit vector n (t1 x t2 = n)."""
    a = np.abs(n)
    if a[0] <= a[1] and a[0] <= a[2]:
        axis = np.array([1.0, 0.0, 0.0])
    elif a[1] <= a[2]:
        axis = np.array([0.0, 1.0, 0.0])
    else:
        axis = np.array([0.0, 0.0, 1.0])
    t1 = np.cross(n, axis)
    t1 /= np.linalg.norm(t1)
    t2 = np.cross(n, t1)
    return t1, t2


def contact_wrenches(
    positions,
    normals,
    center,
    mu: float = 0.5,
    edges: int = 8,
    torque_scale: float | None = None,
    forces=None,
    normalize_edges: bool = False,
    cone: str = "linear",
) -> tuple[list[np.ndarray], float]:
    """Per-contact primitive wrenches (a list of (edges, 6) arrays) and the rho used.

    torque_scale None: rho = the largest distance from `center` to a contact (1 if all
    contacts sit on the centre). `forces` (per-contact normal force magnitudes) scale each
    contact's pyramid; None = unit normal forces.
    """
    P = np.asarray(positions, float).reshape(-1, 3)
    N = np.asarray(normals, float).reshape(-1, 3)
    c = np.asarray(center, float)
    N = N / np.linalg.norm(N, axis=1, keepdims=True)
    R = P - c
    if torque_scale is None:
        largest = float(np.max(np.linalg.norm(R, axis=1))) if len(R) else 0.0
        rho = largest if largest > 0 else 1.0
    else:
        rho = float(torque_scale)
    theta = 2 * math.pi * np.arange(edges) / edges
    out = []
    for i, (r, n) in enumerate(zip(R, N)):
        t1, t2 = tangent_basis(n)
        if cone == "simox45":
            # Simox's ContactConeGenerator: rim points cos(a) (cos t, sin t, 1), a = atan(mu),
            # used as unit directions: a 45-degree cone whatever mu is.
            F = (n[None, :] + np.cos(theta)[:, None] * t1 + np.sin(theta)[:, None] * t2) / math.sqrt(2)
        elif cone == "linear":
            F = n[None, :] + mu * (np.cos(theta)[:, None] * t1 + np.sin(theta)[:, None] * t2)
        else:
            raise ValueError(cone)
        if normalize_edges:
            F /= np.linalg.norm(F, axis=1, keepdims=True)
        if forces is not None:
            F *= float(forces[i])
        T = np.cross(r[None, :], F) / rho
        out.append(np.hstack([F, T]))
    return out, rho


# ---------------------------------------------------------------------------------------
# Hull measures
# ---------------------------------------------------------------------------------------

def _rank(W: np.ndarray) -> int:
    if len(W) < 2:
        return 0
    X = W - W.mean(axis=0)
    s = np.linalg.svd(X, compute_uv=False)
    return int(np.sum(s > 1e-9 * max(1.0, s[0])))


def _simplex_normal(V: np.ndarray) -> np.ndarray | None:
    """Unit normal of the hyperplane through the 6 rows of V (None if degenerate)."""
    D = V[1:] - V[0]
    _, s, vt = np.linalg.svd(D)
    if s[-1] < 1e-12 * max(1.0, s[0]):
        return None
    return vt[-1]


def hull_measures(W: np.ndarray, want_volume: bool = True, eps_from: str = "origin") -> dict:
    """Volume and epsilon of conv(W), W an (N, 6) array.

    epsilon = min over candidate facet normals u of the exact support h(u) = max_i u.w_i
    (candidates: Qhull's facet normals and the normal of each triangulated simplex through
    its own six vertices), so every candidate is an upper bound of the true distance and
    the minimum is exact up to rounding; 0 without force closure.
    """
    W = np.asarray(W, float)
    if _rank(W) < 6:
        return {"volume": 0.0, "epsilon": 0.0, "force_closure": False, "note": "rank < 6"}
    scale = float(np.max(np.abs(W)))
    try:
        hull = ConvexHull(W, qhull_options="Qt Qx")
    except QhullError:
        hull = ConvexHull(W, qhull_options="QJ")
    cand = [hull.equations[:, :6]]
    centre = W[hull.vertices].mean(axis=0)  # strictly inside the hull
    own = []
    for simplex in hull.simplices:
        u = _simplex_normal(W[simplex])
        if u is not None:
            own.append(u if np.dot(W[simplex[0]] - centre, u) >= 0 else -u)
    if own:
        cand.append(np.array(own))
    U = np.vstack(cand)
    U = U / np.linalg.norm(U, axis=1, keepdims=True)
    h = (W @ U.T).max(axis=0)  # support in each candidate direction
    eps = float(h.min())
    fc = eps > 1e-10 * scale
    if eps_from == "origin":
        reported = eps if fc else 0.0
    elif eps_from == "hull_centroid":
        # Simox / GraspStudio: distance from the mean of the hull's vertices to the
        # nearest facet plane, whether or not the origin is inside.
        reported = float((h - U @ centre).min())
    else:
        raise ValueError(eps_from)
    return {
        "volume": float(hull.volume) if want_volume else None,
        "epsilon": reported,
        "force_closure": bool(fc),
        "note": None,
    }


def l1_gws(per_contact: list[np.ndarray], want_volume: bool = True,
           eps_from: str = "origin") -> dict:
    """L1 GWS: hull of the union of all primitive wrenches."""
    if len(per_contact) < 2:
        return {"volume": 0.0, "epsilon": 0.0, "force_closure": False, "note": "< 2 contacts"}
    return hull_measures(np.vstack(per_contact), want_volume, eps_from)


def minkowski_vertices(per_contact: list[np.ndarray], include_origin: bool = True) -> np.ndarray:
    """Vertices of sum_i conv({0} u W_i) (or of sum_i conv(W_i)), pruned after each step."""
    acc = np.zeros((1, 6))
    for Wi in per_contact:
        pts = np.vstack([np.zeros((1, 6)), Wi]) if include_origin else Wi
        S = (acc[:, None, :] + pts[None, :, :]).reshape(-1, 6)
        S = np.unique(np.round(S, 12), axis=0)
        if len(S) > 7 and _rank(S) == 6:
            try:
                S = S[ConvexHull(S, qhull_options="Qx").vertices]
            except QhullError:
                S = S[ConvexHull(S, qhull_options="QJ").vertices]
        acc = S
    return acc


def linf_gws(per_contact: list[np.ndarray], want_volume: bool = True,
             include_origin: bool = True) -> dict:
    """L-infinity GWS: Minkowski sum of the contacts' wrench sets."""
    if len(per_contact) < 2:
        return {"volume": 0.0, "epsilon": 0.0, "force_closure": False, "note": "< 2 contacts"}
    return hull_measures(minkowski_vertices(per_contact, include_origin), want_volume)


# ---------------------------------------------------------------------------------------
# Conventions
# ---------------------------------------------------------------------------------------

@dataclass
class Convention:
    name: str
    norm: str = "L1"               # "L1" or "Linf"
    mu: float = 0.5
    edges: int = 8
    rho: str | float = "object"    # "object" (max COM-to-surface distance), "contacts"
                                   # (max COM-to-contact distance), "mean" (mean
                                   # COM-to-contact distance), "object*K", or a number (m)
    center: str = "com"            # "com" or "centroid" (mean of the contact positions)
    forces: str = "unit"           # "unit", "measured", "mean1" (measured / mean)
    normalize_edges: bool = False
    cone: str = "linear"           # "linear" (n + mu t) or "simox45"
    eps_from: str = "origin"       # "origin" (Ferrari-Canny) or "hull_centroid" (Simox)


def evaluate(grasp: dict, conv: Convention, want_volume: bool = True) -> dict:
    """grasp: {"positions": (n,3), "normals": (n,3), "forces": (n,), "com": (3,),
    "object_radius": float}. Returns {"volume", "epsilon", "force_closure", "rho"}."""
    P = np.asarray(grasp["positions"], float).reshape(-1, 3)
    N = np.asarray(grasp["normals"], float).reshape(-1, 3)
    if conv.center == "com":
        c = np.asarray(grasp["com"], float)
    elif conv.center == "centroid":
        c = P.mean(axis=0)
    else:
        raise ValueError(conv.center)
    if conv.rho == "object":
        rho = float(grasp["object_radius"])
    elif conv.rho == "contacts":
        rho = None
    elif conv.rho == "mean":
        rho = float(np.mean(np.linalg.norm(P - c, axis=1))) if len(P) else 1.0
    elif isinstance(conv.rho, str) and conv.rho.startswith("object*"):
        rho = float(grasp["object_radius"]) * float(conv.rho[len("object*"):])
    else:
        rho = float(conv.rho)
    forces = None
    if conv.forces == "measured":
        forces = np.asarray(grasp["forces"], float)
    elif conv.forces == "mean1":
        f = np.asarray(grasp["forces"], float)
        forces = f / f.mean()
    per, rho_used = contact_wrenches(P, N, c, conv.mu, conv.edges, rho, forces,
                                     conv.normalize_edges, conv.cone)
    if conv.norm == "L1":
        r = l1_gws(per, want_volume, conv.eps_from)
    elif conv.norm == "Linf":
        r = linf_gws(per, want_volume)
    else:
        raise ValueError(conv.norm)
    r["rho"] = rho_used
    return r


# ---------------------------------------------------------------------------------------
# Self-checks (python3 reference.py)
# ---------------------------------------------------------------------------------------

def _cube_grasp():
    pos = [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]]
    nrm = [[-1, 0, 0], [1, 0, 0], [0, -1, 0], [0, 1, 0], [0, 0, -1], [0, 0, 1]]
    return np.array(pos, float) * 0.05, np.array(nrm, float)


def evaluate_contacts_file(obj: dict, mu: float = 0.5, edges: int = 8,
                           torque_scale: float | None = None,
                           eps_from: str = "origin") -> dict:
    """One grasp in palpate's contacts-file form ({"center", "torque_scale"?, "contacts":
    [{"position", "normal"}]}); `torque_scale` argument wins over the file's, as in
    `palpate metrics gws --contacts`."""
    P = [c["position"] for c in obj["contacts"]]
    N = [c["normal"] for c in obj["contacts"]]
    rho = torque_scale if torque_scale is not None else obj.get("torque_scale")
    per, rho_used = contact_wrenches(P, N, obj["center"], mu, edges, rho)
    r = l1_gws(per, True, eps_from)
    r["torque_scale"] = rho_used
    return r


# A small asymmetric grasp for unit tests: four contacts on a 3 cm-radius cylinder, the
# thumb opposite three fingertips (not in force closure at mu 0.5: eps from the origin is
# 0, eps from the hull centroid is positive).
TEST_GRASP = {
    "center": [0.0, 0.0, 0.0],
    "torque_scale": 0.1044,
    "contacts": [
        {"position": [0.03 * math.cos(a), 0.03 * math.sin(a), z],
         "normal": [-math.cos(a), -math.sin(a), 0.0]}
        for a, z in [(math.radians(60), -0.03), (math.radians(90), 0.0),
                     (math.radians(120), 0.03), (math.radians(-90), 0.0)]
    ],
}


if __name__ == "__main__":
    import json
    import sys

    if len(sys.argv) > 1:
        # reference.py GRASP.json [--mu M] [--edges K] [--torque-scale R]
        args = sys.argv[2:]
        kw = {}
        for flag, key, typ in (("--mu", "mu", float), ("--edges", "edges", int),
                               ("--torque-scale", "torque_scale", float)):
            if flag in args:
                kw[key] = typ(args[args.index(flag) + 1])
        obj = json.load(open(sys.argv[1]))
        for eps_from in ("origin", "hull_centroid"):
            print(eps_from, json.dumps(evaluate_contacts_file(obj, eps_from=eps_from, **kw)))
        sys.exit(0)

    P, N = _cube_grasp()
    per, rho = contact_wrenches(P, N, [0, 0, 0])
    for eps_from in ("origin", "hull_centroid"):
        r = l1_gws(per, eps_from=eps_from)
        print("cube, eps from", eps_from, r)
        # palpate book: cube face centres, mu 0.5, 8 edges: eps = 1/sqrt(6) (both, by symmetry)
        assert abs(r["epsilon"] - 1 / math.sqrt(6)) < 1e-9
    for mu in (0.5, 1.4):
        for eps_from in ("origin", "hull_centroid"):
            r = evaluate_contacts_file(TEST_GRASP, mu=mu, eps_from=eps_from)
            print(f"TEST_GRASP mu={mu} eps from {eps_from}:", r)
