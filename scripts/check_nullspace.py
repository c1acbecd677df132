"""Checks Eqs. 8 and 9 of the paper on every frame of a `palpate run --log-dynamics` log,
independently of palpate (numpy, and the official MCAP reader with its protobuf decoder:
`mcap`, `mcap-protobuf-support`, pinned in scripts/requirements-test.txt).

For each control step the dynamics channel holds M, the contact rows J_{C∩D} and J_{C\\D},
the torque the contact level projects (`tau0` = τ_d + τ_r + τ_e + τ_limits) and its
projection (`n_tau0` = N_τ0 τ_0); the step channel holds the applied torque τ, its parts
and the blocking links. J_τ0 = the rows of C∩D and the blocking rows of C\\D. Per frame,
for x = n_tau0 (the logged projection) and x = τ − (b + g) − τ_c (what the motors get
besides the contact force task; τ the controller's, before the safety guard; of the last
n joints when the controller has only those, as Exp 2's hand):

- eq8:  max over C∩D of |J M⁻¹ x|
- eq9:  max over the blocking rows and the other rows of C\\D of max(J M⁻¹ x, 0)

divided by the unprojected acceleration, the largest |J M⁻¹ τ_0| over all rows of C.
palpate's pseudo-inverse of A = J_τ0 M⁻¹ J_τ0ᵀ drops the task directions with an
eigenvalue ≤ pinv_tolerance × λ_max when A is ill conditioned (book, "The null space of the
contact tasks"); along those, (I − A A⁺) J_τ0 M⁻¹ τ_0 passes (`dropped_part`). The
`_kept_` figures are eq8 and eq9 with that part subtracted: what must be zero to round-off.
Every figure is the maximum over the frames, split into frames with a held joint (`limit`,
non-zero `tau_limits`) and without (`free`).

Usage: check_nullspace.py LOG [--tolerance 1e-12] [--json OUT]
Exit status 1 when a `_kept_` figure exceeds the tolerance.
"""
import argparse
import json
import sys
import tomllib

import numpy as np
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory


def read(log):
    """The run header, the dynamics frames and the steps of a log, by step index."""
    header, dynamics, steps = {}, {}, {}
    protobuf = DecoderFactory()
    with open(log, "rb") as f:
        reader = make_reader(f, decoder_factories=[protobuf])
        topics = ["/palpate/header", "/palpate/dynamics", "/palpate/step"]
        for schema, channel, message in reader.iter_messages(topics=topics):
            if channel.topic == "/palpate/header":
                header = json.loads(message.data)
                continue
            decode = protobuf.decoder_for(channel.message_encoding, schema)
            record = decode(message.data)
            target = dynamics if channel.topic == "/palpate/dynamics" else steps
            target[record.step] = record
    return header, dynamics, steps


def pinv_tolerance(header):
    """`control.pinv_tolerance` of the run (its options are in the header)."""
    options = tomllib.loads(header.get("options_toml", "")) if header else {}
    return float(options.get("control", {}).get("pinv_tolerance", 1e-9))


def rows(msgs, n):
    return np.array([list(r.values) for r in msgs], dtype=float).reshape(-1, n)


def kept_directions(a, tolerance):
    """The projector onto the task directions palpate's pseudo-inverse of A = J M⁻¹ Jᵀ keeps
    (book, "Robust pseudo-inverse"): all of them when A's Cholesky factor has every squared
    pivot above √tolerance × max diag(A); else the eigenvectors of the symmetrised A with
    eigenvalues above tolerance × λ_max (none when A is zero)."""
    m = a.shape[0]
    diag_max = np.diag(a).max() if m else 0.0
    if not (diag_max > 0.0 and np.isfinite(diag_max)):
        return np.zeros((m, m))
    try:
        factor = np.linalg.cholesky(np.tril(a) + np.tril(a, -1).T)
        if (np.diag(factor) ** 2).min() > np.sqrt(tolerance) * diag_max:
            return np.eye(m)
    except np.linalg.LinAlgError:
        pass
    w, v = np.linalg.eigh(0.5 * (a + a.T))
    lmax = w.max()
    if not (lmax > 0.0 and np.isfinite(lmax)):
        return np.zeros((m, m))
    keep = v[:, w > tolerance * lmax]
    if keep.shape[1] == m:
        return np.eye(m)
    return keep @ keep.T


def check(log):
    header, dynamics, steps = read(log)
    tolerance = pinv_tolerance(header)
    result = {"log": log, "pinv_tolerance": tolerance, "frames": 0, "frames_with_contacts": 0,
              "frames_with_limits": 0, "frames_with_dropped_directions": 0}
    worst = {}

    def note(key, value, step):
        if key not in worst or value > worst[key][0]:
            worst[key] = (value, step)

    for step_index in sorted(dynamics):
        d = dynamics[step_index]
        s = steps.get(step_index)
        n = d.n
        mass = np.array(d.mass, dtype=float).reshape(n, n)
        desired = rows(d.j_c_and_d, n)
        undesired = rows(d.j_c_minus_d, n)
        tau0 = np.array(d.tau0, dtype=float)
        n_tau0 = np.array(d.n_tau0, dtype=float)
        result["frames"] += 1
        limited = s is not None and any(x != 0.0 for x in s.tau_limits)
        result["frames_with_limits"] += int(limited)
        all_rows = np.vstack([desired, undesired])
        if all_rows.shape[0] == 0:
            continue
        result["frames_with_contacts"] += 1
        unprojected = np.linalg.solve(mass, tau0)
        scale = np.abs(all_rows @ unprojected).max()
        if not scale > 0.0:
            continue
        group = "limit" if limited else "free"
        # J_τ0: the rows of C∩D, then the blocking rows of C\D (the step's `blocking`).
        blocking = set(s.blocking) if s is not None else set()
        picked = [i for i, link in enumerate(s.c_minus_d) if link in blocking] if s else []
        free_rows = [i for i in range(undesired.shape[0]) if i not in picked]
        jac = np.vstack([desired, undesired[picked]])
        nd = desired.shape[0]
        # What the pseudo-inverse lets through: (I − P) J_τ0 M⁻¹ τ_0, P onto the kept task
        # directions (zero when A is inverted).
        if jac.shape[0]:
            a = jac @ np.linalg.solve(mass, jac.T)
            kept = kept_directions(a, tolerance)
            passed = (np.eye(jac.shape[0]) - kept) @ (jac @ unprojected)
        else:
            passed = np.zeros(0)
        dropped = bool(np.abs(passed).max(initial=0.0) > 0.0)
        result["frames_with_dropped_directions"] += int(dropped)
        candidates = {"logged": n_tau0}
        # The controller's torque: the guard's `tau_controller` when it changed it.
        tau = s.tau if s is not None else []
        if s is not None and s.HasField("guard") and len(s.guard.tau_controller):
            tau = s.guard.tau_controller
        # A controller of the last n joints only (Exp 2's hand, under a position-controlled
        # arm): its part of the step's vectors, when the step's tau_null ends with n_tau0.
        if s is not None and len(tau) > n and list(s.tau_null[len(tau) - n:]) == list(n_tau0):
            first = len(tau) - n
        else:
            first = 0
        if s is not None and len(tau) - first == n and len(s.tau_c) - first == n:
            candidates["applied"] = (np.array(tau[first:], dtype=float)
                                     - np.array(s.tau_bias[first:], dtype=float)
                                     - np.array(s.tau_c[first:], dtype=float))
        for name, x in candidates.items():
            task = jac @ np.linalg.solve(mass, x)
            others = undesired[free_rows] @ np.linalg.solve(mass, x)
            # Eq. 8 on C∩D; Eq. 9 on the blocking rows (held at zero like C∩D) and on the
            # other rows of C\D (not pushed).
            eq8 = np.abs(task[:nd]).max(initial=0.0) / scale
            eq9 = max(task[nd:].max(initial=0.0), others.max(initial=0.0), 0.0) / scale
            # The same after removing what passes along the dropped directions.
            left = task - passed
            eq8_kept = np.abs(left[:nd]).max(initial=0.0) / scale
            eq9_kept = max(left[nd:].max(initial=0.0), others.max(initial=0.0), 0.0) / scale
            note(f"eq8_{name}_{group}", eq8, step_index)
            note(f"eq9_{name}_{group}", eq9, step_index)
            note(f"eq8_kept_{name}_{group}", eq8_kept, step_index)
            note(f"eq9_kept_{name}_{group}", eq9_kept, step_index)
        note(f"dropped_part_{group}", np.abs(passed).max(initial=0.0) / scale, step_index)
    result["max"] = {k: {"value": v[0], "step": v[1]} for k, v in sorted(worst.items())}
    return result


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("log")
    parser.add_argument("--tolerance", type=float, default=1e-12,
                        help="largest relative residual of Eqs. 8 and 9 accepted (default 1e-12)")
    parser.add_argument("--json", help="also write the result as JSON to this file")
    args = parser.parse_args()
    result = check(args.log)
    print(f"{args.log}: {result['frames']} frames, {result['frames_with_contacts']} with "
          f"contacts, {result['frames_with_limits']} with a held joint, "
          f"{result['frames_with_dropped_directions']} with a dropped task direction "
          f"(pinv_tolerance {result['pinv_tolerance']:g})")
    for key, v in result["max"].items():
        print(f"  {key:28s} {v['value']:.3e}  (step {v['step']})")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=1)
    failed = [k for k, v in result["max"].items()
              if k.startswith("eq") and "_kept_" in k and v["value"] > args.tolerance]
    if failed:
        print(f"above {args.tolerance:g}: {', '.join(failed)}")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
