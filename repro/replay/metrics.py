"""Metrics of a simulated run against its plan.

Everything is computed from a :class:`repro.replay.rollout.Rollout` and its
:class:`repro.replay.plan.Plan` (the run's step k is compared with plan sample k + 1,
the state after k steps).  Per run (:func:`run_metrics`):

* tracking: joint error (RMS over time and joints, max) [rad]; base position error
  (RMS, max of the norm) [m]; base orientation error (max angle between the simulated
  and planned base rotations) [rad]; CoM drift (max and final norm of the CoM error)
  [m];
* torque saturation: time during which at least one drive was at its limit [s] and
  the joints that were;
* unplanned contacts: time during which the robot touched the world where the plan
  has no contact (a collision sphere, or a contact frame outside its planned phases,
  with a normal force >= ``FORCE_THRESHOLD``) [s], the largest such force [N] and the
  bodies;
* fall (from the rollout: root body more than ``fall_drop`` below its planned height
  or more than ``fall_tilt`` from its planned orientation).

Per planned contact (:func:`contact_metrics`), over its planned active steps:

* slip: path length of the sliding at its contact points (the integral of the
  largest tangential speed of the robot's material point at its loaded MuJoCo
  contacts; rolling and pivoting do not count) [m]; displacement: the largest
  in-plane distance of its points from their targets [m];
* friction use: the largest |F_t|/F_n of its loaded MuJoCo contacts after the first
  :data:`SETTLE` s of the run (the contacts load from zero penetration at t = 0) and
  the time it spent at the cone (ratio >= 0.98 μ_sim) [s];
* normal force: RMS and max difference of the simulated total normal force from the
  plan's closed-form one (Eq. 9) and from the exact-cone optimum (SOCP, where it was
  solved) [N]; time during which it carried less than ``FORCE_THRESHOLD`` (contact
  lost) [s].

Plan columns (:func:`plan_metrics`, from the same 1 kHz samples the verification
uses): friction violation max(‖F_t‖ − μF_n) [N], unilaterality violation max(−F_n)
[N] of the closed-form point forces, contact drift (max distance of an active point
from its target) [m] and the number of SOCP-infeasible samples.
"""

from __future__ import annotations

import numpy as np

from repro.replay.rollout import FORCE_THRESHOLD, Rollout, planned_base, rotation_angle

#: Settling time excluded from the friction-ratio maximum [s].
SETTLE = 0.02


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x)))) if x.size else float("nan")


def plan_metrics(plan) -> dict:
    """Between-sample quantities of the plan itself (module docstring)."""
    r = plan.robot
    mu = plan.mu
    fric, unil, drift = 0.0, 0.0, 0.0
    for i, (key, c) in enumerate(plan.contacts.items()):
        on = plan.active[:, i]
        if not on.any():
            continue
        F = plan.force_points[key][on]                      # (m, k, 3) world
        n = c.normal
        fn = F @ n
        ft = np.linalg.norm(F - fn[..., None] * n, axis=-1)
        fric = max(fric, float(np.max(ft - mu * fn)))
        unil = max(unil, float(np.max(-fn)))
        for k in np.flatnonzero(on)[:: max(1, int(round(0.01 / plan.dt)))]:
            pts = r.contact_points(plan.q[k], c.frame)
            drift = max(drift, float(np.max(np.linalg.norm(pts - c.targets, axis=1))))
    return {"plan_friction_violation_N": max(fric, 0.0),
            "plan_unilaterality_violation_N": max(unil, 0.0),
            "plan_drift_m": drift, "plan_socp_infeasible": int(plan.socp_infeasible)}


def contact_metrics(plan, ro: Rollout, mu_sim: float) -> list[dict]:
    """One dict per planned contact (module docstring)."""
    out = []
    n = ro.steps
    dt = plan.dt
    act = plan.active[1:n + 1]
    fn_cf = plan.normal_cf()[1:n + 1]
    fn_socp = plan.fn_socp[1:n + 1]
    settle = ro.t > SETTLE
    for i, (key, c) in enumerate(plan.contacts.items()):
        on = act[:, i]
        row = {"contact": key, "frame": c.frame, "planned_time_s": float(on.sum() * dt)}
        F = ro.force[c.frame]
        fn = F @ c.normal
        sp = ro.slide_speed[c.frame]
        ratio = ro.ratio[c.frame]
        if on.any():
            P = ro.points[c.frame][on]                      # (m, k, 3)
            d = P - c.targets
            d_t = d - (d @ c.normal)[..., None] * c.normal
            row["slip_m"] = float(np.sum(sp[on]) * dt)
            row["displacement_m"] = float(np.max(np.linalg.norm(d_t, axis=-1)))
            sel = on & settle & np.isfinite(ratio)
            row["ratio_max"] = float(np.max(ratio[sel])) if sel.any() else float("nan")
            row["cone_time_s"] = float(np.sum(ratio[sel] >= 0.98 * mu_sim) * dt)
            e = fn[on] - fn_cf[on, i]
            row["fn_err_cf_rms_N"], row["fn_err_cf_max_N"] = _rms(e), float(np.max(np.abs(e)))
            ok = on & np.isfinite(fn_socp[:, i])
            es = fn[ok] - fn_socp[ok, i]
            row["fn_err_socp_rms_N"] = _rms(es)
            row["fn_err_socp_max_N"] = float(np.max(np.abs(es))) if es.size else float("nan")
            row["lost_time_s"] = float(np.sum(fn[on] < FORCE_THRESHOLD) * dt)
            row["fn_mean_N"], row["fn_plan_mean_N"] = float(fn[on].mean()), float(
                fn_cf[on, i].mean())
        out.append(row)
    return out


def run_metrics(plan, ro: Rollout) -> dict:
    """Tracking, saturation, unplanned contacts and fall of one run (module docstring)."""
    n = ro.steps
    r = plan.robot
    nb = r.n_base
    dt = plan.dt
    ref = plan.q[1:n + 1]
    ej = ro.q[:, nb:] - ref[:, nb:]
    pos_err, rot_err = np.empty(n), np.empty(n)
    for k in range(n):
        p, R = planned_base(plan, k + 1)
        pos_err[k] = np.linalg.norm(ro.base_pos[k] - p)
        rot_err[k] = rotation_angle(R, ro.base_rot[k])
    com_err = np.linalg.norm(ro.com - plan.com[1:n + 1], axis=1)
    sat_any = ro.saturated.any(axis=1)
    sat_joints = [r.joint_names[j] for j in np.flatnonzero(ro.saturated.any(axis=0))]
    # unplanned contacts: body spheres, or contact frames outside their planned phase
    act = plan.active[1:n + 1]
    unplanned = ro.other >= FORCE_THRESHOLD
    fmax = float(ro.other.max()) if n else 0.0
    bodies = {k for k, v in ro.other_labels.items() if v >= FORCE_THRESHOLD}
    frame_col = {c.frame: i for i, c in enumerate(plan.contacts.values())}
    for frame, F in ro.force.items():
        planned = act[:, frame_col[frame]] if frame in frame_col else np.zeros(n, bool)
        touch = np.linalg.norm(F, axis=1) >= FORCE_THRESHOLD
        bad = touch & ~planned
        if bad.any():
            unplanned |= bad
            fmax = max(fmax, float(np.linalg.norm(F[bad], axis=1).max()))
            bodies.add(frame)
    return {
        "steps": int(n), "completed": bool(n == plan.n - 1 and not ro.fell),
        "fell": bool(ro.fell), "fall_time_s": float(ro.fall_time),
        "joint_rms_rad": _rms(ej), "joint_max_rad": float(np.abs(ej).max()),
        "base_pos_rms_m": _rms(pos_err), "base_pos_max_m": float(pos_err.max()),
        "base_rot_max_rad": float(rot_err.max()),
        "com_drift_max_m": float(com_err.max()), "com_drift_final_m": float(com_err[-1]),
        "saturation_time_s": float(sat_any.sum() * dt),
        "saturated_joints": " ".join(sat_joints),
        "unplanned_contact_time_s": float(unplanned.sum() * dt),
        "unplanned_max_force_N": fmax, "unplanned_bodies": " ".join(sorted(bodies)),
        "qp_failures": int(ro.qp_failures), "wall_time_s": float(ro.wall_time),
    }


__all__ = ["SETTLE", "contact_metrics", "plan_metrics", "run_metrics"]
