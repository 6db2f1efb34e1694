r"""Where the case III lift-off comes from: the recorded coupled run replayed on the structure alone.

    python benchmarks/diagnose_liftoff.py CHECKPOINT_DIR [--no-full] [--reuse-full SERIES.npz]
                                          [--out benchmarks/results]

CHECKPOINT_DIR is a checkpoint of `hddshock run` (state.pkl with the recorder, fmus/structure.fmu
holding the reduced model that ran). The structure is linear,

    M x'' + C x' + K x = sum_j b_j u_j(t),

so its response is the sum of the responses to each input channel j taken alone: the base
acceleration a_base(t) (the shock), the bearing force deviation F(t) - F0 (F0 = 24.5 mN, so after
lift-off, F = 0, this channel is the released preload -F0), the bearing pitch and roll moment
deviations, and the two disk-ramp contact forces. Each channel is recorded by the coupled run
(converged end-of-step values), and is fed back here as a prescribed load:

1. the REDUCED model of the FMU (the same .npz, the same generalized-alpha step with rho_inf = 0.8,
   the same 1 us step) -> checks that the replay reproduces the recorded flying height, pitch,
   roll and slider displacement;
2. the FULL FE model (fmus.structure.fe.build_drive, sparse) with the same loads -> the vertical
   displacement of the base at the pivot, the arm tip (baseplate), the hinge end (load beam root),
   the dimple (load beam tip), the slider's reference point and the disk under it, so the gap
   z_ref - z_disk splits into

       base at pivot + actuator (pivot bearings, arm bending) + suspension (hinge, load beam)
       + gimbal (dimple spring, slider tilt about the dimple) - disk,

   each split again by channel (cause);
3. counterfactuals on the same reduced structure with an idealised bearing (a rigid point contact
   at the slider centre that holds up to a given suction, then lets go): validated against the
   run, then one change at a time (suction, preload, shock level, no ramp), and the bearing force
   the structure would need never to separate, split into slider-side, disk-side and ramp parts;
4. static and modal checks: the suspension's vertical stiffness and its effective mass at the
   slider, the force per g the bearing must supply to hold the gap (quasi-static), the largest
   acceleration the preload can give the slider, the lowest modes and their gap participation.

Writes OUT/diagnose_liftoff.json and OUT/diagnose_liftoff.png (the decomposition).
"""
from __future__ import annotations

import argparse
import json
import pickle
import sys
import time
import zipfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import scipy.linalg as sla  # noqa: E402
import scipy.sparse as sp  # noqa: E402
import scipy.sparse.linalg as spla  # noqa: E402

from fmus.structure.newmark import NewmarkIntegrator, NewmarkState  # noqa: E402
from fmus.structure.reduced_model import INPUTS, OUTPUTS, ReducedModel  # noqa: E402

G0 = 9.80665
RHO_INF = 0.8  # the Structure FMU's default integrator.rho_infinity (run.json sets no structure parameter)
#: load channels: (name, input column, recorded signal, static value subtracted)
CHANNELS = (
    ("shock", "base.acceleration", "base.total_acceleration", False),
    ("bearing force - F0", "slider.force", "bearing.force", True),
    ("bearing pitch moment", "slider.pitch_moment", "bearing.pitch_moment", True),
    ("bearing roll moment", "slider.roll_moment", "bearing.roll_moment", True),
    ("ramp top force", "ramp.top_force", "ramp.top_force", False),
    ("ramp bottom force", "ramp.bottom_force", "ramp.bottom_force", False),
)
#: vertical positions along the load path, from the base to the slider
POINTS = ("base at pivot", "arm tip", "load beam root", "dimple", "slider ref", "disk under slider")
PARTS = ("base at pivot", "actuator (pivot + arm)", "suspension (hinge + load beam)", "gimbal (dimple + tilt)",
         "minus disk")


class CheckpointError(ValueError):
    """A checkpoint directory without the files this diagnosis needs."""


# ----------------------------------------------------------------------------- data
def load_checkpoint(path: Path):
    state = path / "state.pkl"
    fmu = path / "fmus" / "structure.fmu"
    if not state.is_file() or not fmu.is_file():
        raise CheckpointError(f"{path}: needs state.pkl and fmus/structure.fmu (a `hddshock run` checkpoint)")
    with open(state, "rb") as fh:
        st = pickle.load(fh)
    rec = st["recorder"]
    data = np.asarray(rec["data"], float)
    series = {name: data[:, i] for i, name in enumerate(rec["names"])}
    run = json.loads((path / "run.json").read_text()) if (path / "run.json").is_file() else {}
    model_name = run.get("case", {}).get("structure_model", "fe-aluminum")
    with zipfile.ZipFile(fmu) as z:
        raw = z.read(f"resources/models/{model_name}.npz")
    tmp = Path("/tmp") / f"diagnose_liftoff_{model_name}.npz"
    tmp.write_bytes(raw)
    return series, ReducedModel.load(tmp), run


def load_matrix(series, model_inputs) -> tuple[np.ndarray, np.ndarray]:
    """Times (nt,) and prescribed load deviations U (nt, n_channels) in CHANNELS order."""
    t = series["time"]
    U = np.zeros((len(t), len(CHANNELS)))
    for j, (_, _, sig, dev) in enumerate(CHANNELS):
        U[:, j] = series[sig] - (series[sig][0] if dev else 0.0)
    return t, U


def replay(M, C, K, Bcols, U, t, observe, label):
    """Generalized-alpha response to each channel alone: observe(x) -> (k,) ; returns (nt, k, n_channels)."""
    integ = NewmarkIntegrator(M, C, K, rho_inf=RHO_INF)
    n, nc = Bcols.shape
    s = NewmarkState(np.zeros((n, nc)), np.zeros((n, nc)), np.zeros((n, nc)), np.zeros((n, nc)))
    out = [observe(s.x)]
    t0 = time.perf_counter()
    try:
        from tqdm import tqdm
        steps = tqdm(range(1, len(t)), desc=label, unit="step", mininterval=5)
    except ImportError:
        steps = range(1, len(t))
    for k in steps:
        f1 = Bcols * U[k][None, :]  # column j: load of channel j alone
        s = integ.step(s, f1, float(np.round(t[k] - t[k - 1], 12)))  # the master's h, without round-off
        out.append(observe(s.x))
    return np.array(out), time.perf_counter() - t0


# ----------------------------------------------------------------------------- full FE model
def full_model_points(model):
    """Rows (sparse, 6 x n_indep) giving the z of the POINTS (disk from the port row) + node ids."""
    info = model.info
    X, tags, comps = info["nodes"], info["node_component"], info["components"]
    lay = info["layout"]
    p = info["params"]
    ports = info["ports"]
    T = info["expand"].tocsr()
    Lc = lay.actuator_length
    s_hinge = Lc - p["loadbeam_length"] - p["hinge_length"]
    s_lb = s_hinge + p["hinge_length"]

    def nearest(component, xy, z=None):
        ids = np.flatnonzero(np.asarray(tags) == comps.index(component))
        d = np.linalg.norm(X[ids, :2] - xy, axis=1)
        if z is not None:
            d = d + np.abs(X[ids, 2] - z)
        return int(ids[np.argmin(d)])

    nodes = {
        "base at pivot": int(ports["pivot_node"]),
        "arm tip": nearest("arm_top", lay.P + s_hinge * lay.ex, lay.z_arm[0]),
        "load beam root": nearest("suspension_top", lay.P + s_lb * lay.ex, lay.z_loadbeam[0]),
        "dimple": nearest("suspension_top", lay.C, lay.z_loadbeam[0]),
        "slider ref": int(ports["slider_ref_node"]),
    }
    rows = [T[6 * nodes[name] + 2] for name in POINTS[:-1]]
    disk = sp.csr_matrix(model.Cq[OUTPUTS.index("disk.displacement")][None, :])
    R = sp.vstack(rows + [disk]).tocsr()
    coords = {k: X[v].tolist() for k, v in nodes.items()}
    return R, nodes, coords


def parts_of(z):
    """(..., 6 points) -> (..., 5 parts) whose sum is the gap z_ref - z_disk."""
    base, arm, root, dimple, ref, disk = (z[..., i] for i in range(6))
    return np.stack([base, arm - base, dimple - arm, ref - dimple, -disk], axis=-1)


def static_checks(model, R, F0):
    """Static compliances and inertial loads at the slider from one factorization of K."""
    lu = spla.splu(sp.csc_matrix(model.K))
    B = model.B
    gap_row = model.Cq[OUTPUTS.index("slider.gap")]
    xF = lu.solve(B[:, INPUTS.index("slider.force")])
    xa = lu.solve(B[:, INPUTS.index("base.acceleration")] * G0)  # 1 g toward +z  (a_base = +g)
    zF, za = R @ xF, R @ xa
    cF, cg = float(gap_row @ xF), float(gap_row @ xa)
    # holding force per g: the bearing force change that keeps the gap at its static value under 1 g
    hold_per_g = -cg / cF
    m_eff_qs = abs(hold_per_g) / G0
    return dict(
        gap_compliance_m_per_N=cF,
        gap_stiffness_N_per_m=1.0 / cF,
        suspension_stiffness_dimple_minus_armtip_N_per_m=float(1.0 / (zF[3] - zF[1])),
        points_per_N_m=dict(zip(POINTS, zF.tolist())),
        points_per_g_m=dict(zip(POINTS, za.tolist())),
        gap_change_per_g_toward_cover_m=-cg,
        bearing_holding_force_per_g_N=abs(hold_per_g),
        quasi_static_inertial_mass_at_slider_kg=m_eff_qs,
        preload_offset_m=F0 * cF,
        preload_acceleration_limit_g=F0 / m_eff_qs / G0,
    )


def modal_checks(red: ReducedModel, n_show=12):
    """Lowest modes of the reduced model, their gap participation and effective mass/stiffness at the gap."""
    w2, Phi = sla.eigh(red.K, red.M, subset_by_index=[0, n_show - 1])
    gap = red.Cq[OUTPUTS.index("slider.gap")]
    ref = red.Cq[OUTPUTS.index("slider.displacement")]
    disk = red.Cq[OUTPUTS.index("disk.displacement")]
    pivot = red.Cq[OUTPUTS.index("base.displacement_pivot")]
    ba = red.B[:, INPUTS.index("base.acceleration")]
    bF = red.B[:, INPUTS.index("slider.force")]
    out = []
    for i in range(n_show):
        ph = Phi[:, i]  # mass-normalised
        g = float(gap @ ph)
        f = float(np.sqrt(max(w2[i], 0)) / (2 * np.pi))
        # static gap response to a unit slider force carried by this mode: g^2 / w^2 ; effective mass 1/g^2
        out.append(dict(f_hz=f, gap_per_modal=g, slider_per_modal=float(ref @ ph), disk_per_modal=float(disk @ ph),
                        pivot_per_modal=float(pivot @ ph),
                        gap_compliance_share_m_per_N=g * float(bF @ ph) / w2[i],
                        gap_per_g_m=-float(gap @ ph) * float(ba @ ph) * G0 / w2[i],
                        m_eff_at_gap_kg=1.0 / g**2 if abs(g) > 0 else None))
    return out


# ----------------------------------------------------------------------------- counterfactuals
def unit_responses(red: ReducedModel, t, a_base, half_length):
    """Responses of the reduced model (same integrator) needed by point_contact_liftoff.

    Columns: the recorded shock a_base(t); a unit impulse (load 1 at step 1 only) of a force at the
    slider centre (F at the reference point plus its moment F L/2 about it); a unit impulse of the
    top ramp force. Rows: the gap at the slider centre (gap + pitch L/2) and ramp.top_gap.
    Returns (shock (nt, 2), H_bearing (nt, 2), H_ramp (nt, 2)), H[m] = response m steps after the load.
    """
    bF, bM = red.B[:, red.input_index("slider.force")], red.B[:, red.input_index("slider.pitch_moment")]
    cols = np.stack([red.B[:, red.input_index("base.acceleration")], bF + half_length * bM,
                     red.B[:, red.input_index("ramp.top_force")]], axis=1)
    rows = np.stack([red.Cq[red.output_index("slider.gap")] + half_length * red.Cq[red.output_index("slider.pitch")],
                     red.Cq[red.output_index("ramp.top_gap")]])
    U = np.zeros((len(t), 3))
    U[:, 0] = a_base
    U[1, 1] = U[1, 2] = 1.0
    y, _ = replay(red.M, red.C, red.K, cols, U, t, lambda x: rows @ x, "unit responses")
    return y[:, :, 0], y[1:, :, 1], y[1:, :, 2]


def point_contact_liftoff(shock, Hb, Hr, scale=1.0, preload=24.5e-3, suction=10e-3, ramp=True,
                          ramp_clearance=180e-6, ramp_stiffness=1e5):
    r"""Gap history of the same linear structure with an idealised bearing: a rigid point contact.

    The bearing is replaced by a unilateral constraint at the slider centre: while attached the gap
    there stays at its static value with whatever force that takes, down to a tension of `suction`
    (N; the ABS's sub-ambient holding capacity); below that the slider separates and the bearing
    force is zero (the load deviation is -preload: the released gram load). It re-attaches when the
    gap closes. The ramp is the disk-ramp penalty contact of the study (top ramp only; stiffness N/m,
    clearance m). `scale` multiplies the shock. Superposition on the discrete impulse responses of
    the integrator (exact for this linear, time-invariant step):

        y_k = scale s_k + sum_{j<=k} Hb_{k-j} u_j + sum_{j<=k} Hr_{k-j} r_j .
    """
    nt = shock.shape[0]
    ub, ur = np.zeros(nt), np.zeros(nt)
    gap = np.zeros(nt)
    attached = True
    t_sep = None
    for k in range(1, nt):
        past = slice(1, k)
        rev = slice(k - 1, 0, -1)  # Hb[k-j] for j = 1 .. k-1
        known = scale * shock[k] + Hb[rev].T @ ub[past] + Hr[rev].T @ ur[past]
        r = ur[k - 1]
        for _ in range(4):  # contact state of the step, decided with the converged ramp force
            for _ in range(60):
                u = -(known[0] + Hr[0, 0] * r) / Hb[0, 0] if attached else -preload
                top = ramp_clearance + known[1] + Hb[0, 1] * u + Hr[0, 1] * r
                r_new = ramp_stiffness * max(0.0, -top) if ramp else 0.0
                if abs(r_new - r) <= 1e-12 + 1e-9 * abs(r):
                    r = r_new
                    break
                r = 0.5 * (r + r_new)
            u = -(known[0] + Hr[0, 0] * r) / Hb[0, 0] if attached else -preload
            if attached and u < -(preload + suction):
                attached = False
                t_sep = k if t_sep is None else t_sep
            elif not attached and known[0] + Hb[0, 0] * u + Hr[0, 0] * r < 0:
                attached = True
            else:
                break
        ub[k], ur[k] = u, r
        gap[k] = known[0] + Hb[0, 0] * u + Hr[0, 0] * r
    return gap, ub, ur, t_sep


def required_force(Hb, gap_free):
    """Bearing force deviations u_k that keep the centre gap at zero against a free gap history.

    Deconvolution of y_k = g_k + sum_{j<=k} Hb_{k-j} u_j = 0 (linear in g, so the parts of a split
    free gap give the parts of the demand).
    """
    nt = len(gap_free)
    u = np.zeros(nt)
    for k in range(1, nt):
        u[k] = -(gap_free[k] + Hb[k - 1:0:-1, 0] @ u[1:k]) / Hb[0, 0]
    return u


def demand_split(t, yr, Hb, half, F0):
    """Split the never-separating bearing force into what the slider side and the disk side ask for.

    yr (nt, rows, channels) is the reduced replay (rows gap, pitch, roll, slider.displacement,
    disk.displacement, pivot; channels of CHANNELS). Free centre gap of the shock = slider side
    (gap + pitch L/2 + disk) minus the disk under the slider; the recorded ramp force adds its own
    free gap (it pushes the disk back toward the base).
    """
    gc = yr[:, 0, :] + half * yr[:, 1, :]
    disk = yr[:, 4, :]
    parts = {"slider side (suspension, arm, base at pivot)": gc[:, 0] + disk[:, 0],
             "disk under slider (shock)": -disk[:, 0],
             "ramp contact force": gc[:, 4]}
    dem = {k: required_force(Hb, v) for k, v in parts.items()}
    total = sum(dem.values())
    k = int(np.argmin(total))
    return dict(time_of_min_s=float(t[k]), min_required_force_N=float(F0 + total[k]),
                parts_at_min_N={n: float(d[k]) for n, d in dem.items()},
                min_of_each_part_N={n: float(d.min()) for n, d in dem.items()},
                series_N={n: d[::10].tolist() for n, d in dem.items()})


def modal_unit_responses(full, t, a_base, half, n_modes=60):
    """unit_responses of a FULL model by modal superposition plus the static correction of the rest.

    Lowest n_modes of K phi = w^2 M phi (shift-invert Lanczos), damping Phi^T C Phi (kept full, so
    the bearings' non-proportional dampers couple the modes), the same generalized-alpha step; the
    truncated modes respond quasi-statically: y += Cq (K^-1 b - Phi W^-2 Phi^T b) u. Used for
    what-if variants of the drive without a model order reduction.
    """
    K, M = full.K.tocsc(), full.M.tocsc()
    lu = spla.splu(K)
    w2, Phi = spla.eigsh(K, k=n_modes, M=M, sigma=0, which="LM", OPinv=spla.LinearOperator(K.shape, lu.solve))
    order = np.argsort(w2)
    w2, Phi = w2[order], Phi[:, order]
    bF, bM = full.B[:, INPUTS.index("slider.force")], full.B[:, INPUTS.index("slider.pitch_moment")]
    cols = np.stack([full.B[:, INPUTS.index("base.acceleration")], bF + half * bM,
                     full.B[:, INPUTS.index("ramp.top_force")]], axis=1)
    rows = np.stack([full.Cq[OUTPUTS.index("slider.gap")] + half * full.Cq[OUTPUTS.index("slider.pitch")],
                     full.Cq[OUTPUTS.index("ramp.top_gap")]])
    P = Phi.T @ cols
    O = rows @ Phi
    residual = rows @ lu.solve(cols) - O @ (P / w2[:, None])
    Cm = Phi.T @ (full.C @ Phi)
    U = np.zeros((len(t), 3))
    U[:, 0] = a_base
    U[1, 1] = U[1, 2] = 1.0
    q, _ = replay(np.eye(n_modes), Cm, np.diag(w2), P, U, t, lambda x: x.copy(), "modal")
    y = np.einsum("rm,tmc->trc", O, q) + residual[None, :, :] * U[:, None, :]
    freqs = np.sqrt(w2) / (2 * np.pi)
    return y[:, :, 0], y[1:, :, 1], y[1:, :, 2], freqs


#: drive variants for the what-if study (DriveParameters overrides); the defaults are not changed
WHAT_IF = {
    "default drive (modal, validation)": {},
    "arm 0.8 mm instead of 0.5 mm": {"arm_thickness": 0.8e-3},
    "hinge 40 um instead of 30 um (stiffer suspension)": {"hinge_thickness": 40e-6},
    "load beam 51 um instead of 30 um (heavier suspension, the default until session 18)": {"loadbeam_thickness": 51e-6},
    "arm 0.8 mm + load beam 51 um": {"arm_thickness": 0.8e-3, "loadbeam_thickness": 51e-6},
}


def what_if(t, series, F0, half, n_modes=60):
    """Point-contact lift-off and never-separating demand of drive variants (full FE, modal)."""
    from fmus.structure.fe import build_drive
    out = {}
    for name, params in WHAT_IF.items():
        full = build_drive("aluminum", params=params)
        shock, Hb, Hr, freqs = modal_unit_responses(full, t, series["base.total_acceleration"], half, n_modes)
        gap, ub, ur, ts = point_contact_liftoff(shock, Hb, Hr, preload=F0, suction=10e-3)
        _, ub_inf, _, _ = point_contact_liftoff(shock, Hb, Hr, preload=F0, suction=np.inf)
        k = int(np.argmin(ub_inf))
        out[name] = dict(params=params, **_lift(t, gap, ts), max_ramp_force_N=float(ur.max()),
                         min_required_force_N=float(F0 + ub_inf[k]), time_of_min_required_s=float(t[k]),
                         lowest_frequencies_hz=freqs[:12].round(1).tolist())
        print(name, json.dumps({k_: v for k_, v in out[name].items() if k_ != "lowest_frequencies_hz"}))
    return out


def _lift(t, gap, t_sep):
    i = int(np.argmax(gap))
    return dict(max_gap_m=float(gap[i]), time_of_max_s=float(t[i]),
                separation_s=None if t_sep is None else float(t[t_sep]))


def counterfactuals(t, shock, Hb, Hr, F0, series):
    """Lift-off of the point-contact bearing: baseline against the run, then one change at a time."""
    out = {}
    gap, ub, ur, ts = point_contact_liftoff(shock, Hb, Hr, preload=F0, suction=10e-3)
    base = _lift(t, gap, ts)
    base["max_ramp_force_N"] = float(ur.max())
    base["run_max_flying_height_m"] = float(series["slider.flying_height"].max())
    base["run_max_gap_at_centre_m"] = float((series["slider.flying_height"] + 0.5 * 0.85e-3 * series["slider.pitch"]).max())
    base["run_max_ramp_force_N"] = float(series["ramp.top_force"].max())
    out["baseline (400 G, F0 24.5 mN, suction 10 mN, ramp)"] = base
    out["series_baseline_gap_m"] = gap[::10].tolist()
    for S in (0.0, 20e-3, 40e-3):
        out[f"suction {S * 1e3:g} mN"] = _lift(t, *point_contact_liftoff(shock, Hb, Hr, preload=F0, suction=S)[::3])
    out["no ramp"] = _lift(t, *point_contact_liftoff(shock, Hb, Hr, preload=F0, suction=10e-3, ramp=False)[::3])
    for f in (1.25, 1.5, 2.0, 2.5):
        out[f"preload x{f:g} ({F0 * f * 1e3:.1f} mN)"] = _lift(
            t, *point_contact_liftoff(shock, Hb, Hr, preload=F0 * f, suction=10e-3)[::3])
    _, ub_inf, _, _ = point_contact_liftoff(shock, Hb, Hr, preload=F0, suction=np.inf)
    _, ub_inf_nr, _, _ = point_contact_liftoff(shock, Hb, Hr, preload=F0, suction=np.inf, ramp=False)
    k_min, k_min_nr = int(np.argmin(ub_inf)), int(np.argmin(ub_inf_nr))
    out["required bearing force, never separating"] = dict(
        ramp_min_force_N=float(F0 + ub_inf[k_min]), ramp_time_s=float(t[k_min]),
        no_ramp_min_force_N=float(F0 + ub_inf_nr[k_min_nr]), no_ramp_time_s=float(t[k_min_nr]),
        series_ramp_N=(F0 + ub_inf[::10]).tolist(), series_no_ramp_N=(F0 + ub_inf_nr[::10]).tolist())
    out["suction sweep (400 G, F0 24.5 mN, ramp)"] = [
        dict(suction_N=S, **_lift(t, *point_contact_liftoff(shock, Hb, Hr, preload=F0, suction=S)[::3]))
        for S in np.arange(10e-3, 20.1e-3, 1e-3)]
    out["preload sweep (400 G, suction 10 mN, ramp)"] = [
        dict(preload_N=F0 * f, **_lift(t, *point_contact_liftoff(shock, Hb, Hr, preload=F0 * f, suction=10e-3)[::3]))
        for f in np.arange(1.25, 1.501, 0.025)]
    sweep = []
    for g in np.r_[np.arange(200.0, 287.5, 12.5), np.arange(287.5, 300.0, 1.25), np.arange(300.0, 401.0, 12.5)]:
        r = _lift(t, *point_contact_liftoff(shock, Hb, Hr, scale=g / 400.0, preload=F0, suction=10e-3)[::3])
        sweep.append(dict(shock_g=float(g), **r))
    out["shock sweep (F0 24.5 mN, suction 10 mN, ramp)"] = sweep
    out["summary"] = {k: v["max_gap_m"] for k, v in out.items() if isinstance(v, dict) and "max_gap_m" in v}
    out["summary"]["required force, never separating (ramp / no ramp), N"] = [
        out["required bearing force, never separating"]["ramp_min_force_N"],
        out["required bearing force, never separating"]["no_ramp_min_force_N"]]
    for key, field in (("suction sweep (400 G, F0 24.5 mN, ramp)", "suction_N"),
                       ("preload sweep (400 G, suction 10 mN, ramp)", "preload_N")):
        out["summary"][key] = {round(q[field], 6): q["max_gap_m"] for q in out[key]}
    out["summary"]["shock sweep max gap (g: m)"] = {s["shock_g"]: s["max_gap_m"] for s in sweep}
    return out


# ----------------------------------------------------------------------------- main
def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("checkpoint", type=Path)
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parent / "results")
    ap.add_argument("--no-full", action="store_true", help="skip the full FE replay (reduced model only)")
    ap.add_argument("--what-if", action="store_true",
                    help="also run the drive variants of WHAT_IF (full FE by modal superposition, ~2 min each)")
    ap.add_argument("--reuse-full", type=Path, default=None,
                    help="diagnose_liftoff_series.npz of an earlier run: take its full FE series instead of "
                         "replaying the full model again (~20 min)")
    a = ap.parse_args(argv)
    series, red, run = load_checkpoint(a.checkpoint)
    t, U = load_matrix(series, red.inputs)
    F0 = float(series["bearing.force"][0])
    res = dict(checkpoint=str(a.checkpoint), case=run.get("case", {}).get("name"), rho_inf=RHO_INF,
               t_end_s=float(t[-1]), steps=len(t) - 1, preload_N=F0,
               channels=[c[0] for c in CHANNELS])

    # ---- 1. reduced model replay
    Bc = np.stack([red.B[:, red.input_index(c[1])] for c in CHANNELS], axis=1)
    rows = [red.output_index(o) for o in ("slider.gap", "slider.pitch", "slider.roll", "slider.displacement",
                                          "disk.displacement", "base.displacement_pivot")]
    Cobs = red.Cq[rows]
    yr, wall_r = replay(red.M, red.C, red.K, Bc, U, t, lambda x: Cobs @ x, "reduced")
    ytot = yr.sum(axis=2)
    recorded = np.c_[series["slider.flying_height"] - series["slider.flying_height"][0],
                     series["slider.pitch"] - series["slider.pitch"][0],
                     series["slider.roll"] - series["slider.roll"][0],
                     series["slider.displacement"], series["disk.displacement"], series["base.displacement_pivot"]]
    names = ("gap", "pitch", "roll", "slider.displacement", "disk.displacement", "base.displacement_pivot")
    res["reduced_replay"] = dict(
        wall_s=wall_r,
        max_abs_error={n: float(np.abs(ytot[:, i] - recorded[:, i]).max()) for i, n in enumerate(names)},
        max_abs_recorded={n: float(np.abs(recorded[:, i]).max()) for i, n in enumerate(names)},
    )
    i_peak = int(np.argmax(series["bearing.min_clearance"]))
    res["at_max_min_clearance"] = dict(
        time_s=float(t[i_peak]), min_clearance_m=float(series["bearing.min_clearance"][i_peak]),
        flying_height_m=float(series["slider.flying_height"][i_peak]),
        pitch_rad=float(series["slider.pitch"][i_peak]),
        gap_by_channel_m=dict(zip(res["channels"], yr[i_peak, 0].tolist())),
        slider_by_channel_m=dict(zip(res["channels"], yr[i_peak, 3].tolist())),
        disk_by_channel_m=dict(zip(res["channels"], yr[i_peak, 4].tolist())))
    lift = np.flatnonzero(series["bearing.min_clearance"] > 1e-6)
    res["liftoff_time_s"] = float(t[lift[0]]) if len(lift) else None
    print(json.dumps(res["reduced_replay"], indent=1))
    print(json.dumps(res["at_max_min_clearance"], indent=1))
    res["modes"] = modal_checks(red)

    # ---- counterfactuals: the same structure on an idealised point-contact bearing
    half = 0.5 * float(run.get("case", {}).get("slider_length", 0.85e-3))
    shock, Hb, Hr = unit_responses(red, t, series["base.total_acceleration"], half)
    res["counterfactual"] = counterfactuals(t, shock, Hb, Hr, F0, series)
    res["demand_split"] = demand_split(t, yr, Hb, half, F0)
    print(json.dumps({k: v for k, v in res["demand_split"].items() if k != "series_N"}, indent=1))
    print(json.dumps(res["counterfactual"]["summary"], indent=1))

    # ---- 2./3. full model
    zf = None
    if not a.no_full:
        from fmus.structure.fe import build_drive
        full = build_drive("aluminum")
        R, nodes, coords = full_model_points(full)
        res["full_points"] = dict(nodes=nodes, coords_m=coords)
        res["static"] = static_checks(full, R, F0)
        print(json.dumps(res["static"], indent=1))
        live = [j for j in range(len(CHANNELS)) if np.abs(U[:, j]).max() > 0]  # skip loads that stay zero
        Bf = np.stack([full.B[:, INPUTS.index(CHANNELS[j][1])] for j in live], axis=1)
        if a.reuse_full is not None:
            with np.load(a.reuse_full) as old:
                if old["t"].shape != t.shape or not np.allclose(old["U"], U):
                    raise CheckpointError(f"{a.reuse_full}: its loads are not those of {a.checkpoint}")
                zf, wall_f = old["full_points"], None
        else:
            zl, wall_f = replay(full.M.tocsc(), full.C.tocsc(), full.K.tocsc(), Bf, U[:, live], t, lambda x: R @ x,
                                "full FE")
            zf = np.zeros(zl.shape[:2] + (len(CHANNELS),))
            zf[:, :, live] = zl
        gap_full = (zf[:, 4] - zf[:, 5]).sum(axis=1)
        parts = parts_of(np.moveaxis(zf, 2, 1))  # (nt, channels, parts)
        res["full_replay"] = dict(
            wall_s=wall_f,
            max_abs_gap_difference_vs_reduced_m=float(np.abs(gap_full - ytot[:, 0]).max()),
            at_max_min_clearance=dict(
                time_s=float(t[i_peak]),
                points_m=dict(zip(POINTS, zf[i_peak].sum(axis=1).tolist())),
                parts_m=dict(zip(PARTS, parts[i_peak].sum(axis=0).tolist())),
                parts_by_channel_m={c: dict(zip(PARTS, parts[i_peak, j].tolist())) for j, c in enumerate(res["channels"])},
            ),
            peaks_m={p_: float(np.abs(zf[:, i].sum(axis=1)).max()) for i, p_ in enumerate(POINTS)},
        )
        print(json.dumps(res["full_replay"], indent=1))

    if a.what_if:
        res["what_if"] = what_if(t, series, F0, half)

    a.out.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(a.out / "diagnose_liftoff_series.npz", t=t, U=U, reduced=yr,
                        **({} if zf is None else {"full_points": zf}))
    (a.out / "diagnose_liftoff.json").write_text(json.dumps(res, indent=1))
    plot(t, series, yr, zf, res, a.out / "diagnose_liftoff.png")
    print(f"wrote {a.out / 'diagnose_liftoff.json'} and {a.out / 'diagnose_liftoff.png'}")
    return 0


def _by_cause(axis, tm, y, channels, total_label: str, ylabel: str, title: str) -> None:
    """One output's response to each input channel alone (columns of ``y``, m) and their sum, in um."""
    for j, c in enumerate(channels):
        axis.plot(tm, y[:, j] * 1e6, label=c)
    axis.plot(tm, y.sum(axis=1) * 1e6, "k", lw=2, label=total_label)
    axis.set(xlabel="t (ms)", ylabel=ylabel, title=title)
    axis.legend(fontsize=7)


def plot(t, series, yr, zf, res, path):
    tm = t * 1e3
    ncol = 3 if zf is not None else 2
    fig, ax = plt.subplots(3, ncol, figsize=(5.2 * ncol, 11.5))
    a0 = ax[0, 0]
    a0.plot(tm, series["slider.flying_height"] * 1e6, "k", lw=2.5, label="recorded flying height")
    a0.plot(tm, (yr[:, 0].sum(axis=1) + series["slider.flying_height"][0]) * 1e6, "C1--", label="reduced replay")
    a0.plot(tm, series["bearing.min_clearance"] * 1e6, "C2", label="recorded min clearance")
    a0.plot(tm, series["disk.displacement"] * 1e6, "C0", label="disk under slider")
    a0.plot(tm, series["slider.displacement"] * 1e6, "C3", label="slider ref point")
    a0.set(ylabel="um", title="replay check (case %s)" % res.get("case"))
    a0.legend(fontsize=7)
    _by_cause(ax[1, 0], tm, yr[:, 0], res["channels"], "sum = gap", "gap change (um)", "gap by cause (reduced model)")
    a2 = ax[0, 1]
    a2.plot(tm, series["bearing.force"] * 1e3, "k", label="bearing force")
    a2.plot(tm, series["ramp.top_force"] * 1e2, "C3", label="ramp top force (N x 100)")
    a2.plot(tm, -series["base.total_acceleration"] / G0 / 10, "C0", label="shock (g / 10)")
    a2.set(ylabel="mN (bearing), N x 100 (ramp), g / 10 (shock)", title="prescribed loads (recorded)")
    a2.legend(fontsize=7)
    _by_cause(ax[1, 1], tm, yr[:, 3], res["channels"], "sum = slider ref z", "um",
              "slider displacement by cause (reduced)")
    if zf is not None:
        parts = parts_of(np.moveaxis(zf, 2, 1)).sum(axis=1)
        a4 = ax[0, 2]
        for i, p_ in enumerate(PARTS):
            a4.plot(tm, parts[:, i] * 1e6, label=p_)
        a4.plot(tm, parts.sum(axis=1) * 1e6, "k", lw=2, label="sum = gap")
        a4.set(ylabel="um", title="gap by component (full FE)")
        a4.legend(fontsize=7)
        a5 = ax[1, 2]
        for i, p_ in enumerate(POINTS):
            a5.plot(tm, zf[:, i].sum(axis=1) * 1e6, label=p_)
        a5.set(xlabel="t (ms)", ylabel="z (um)", title="vertical displacement along the load path (full FE)")
        a5.legend(fontsize=7)
    cf = res.get("counterfactual")
    if cf:
        b = ax[2, 0]
        tt = tm[::10]
        b.plot(tm, (series["slider.flying_height"] + 0.5 * 0.85e-3 * series["slider.pitch"]) * 1e6, "k", lw=2.5,
               label="run: gap at slider centre")
        b.plot(tt, np.array(cf["series_baseline_gap_m"]) * 1e6, "C1--", label="point-contact bearing, suction 10 mN")
        b.set(xlabel="t (ms)", ylabel="um", title="same structure, idealised bearing")
        b.legend(fontsize=7)
        c = ax[2, 1]
        req = cf["required bearing force, never separating"]
        c.plot(tt, np.array(req["series_ramp_N"]) * 1e3, "C3", label="with ramp")
        c.plot(tt, np.array(req["series_no_ramp_N"]) * 1e3, "C0", label="no ramp")
        c.axhline(-10, color="k", ls=":", label="suction capacity ~10 mN")
        c.set(xlabel="t (ms)", ylabel="mN", title="bearing force needed to never separate")
        c.legend(fontsize=7)
        if ncol > 2:
            d = ax[2, 2]
            sw = cf["shock sweep (F0 24.5 mN, suction 10 mN, ramp)"]
            d.plot([q["shock_g"] for q in sw], [q["max_gap_m"] * 1e6 for q in sw], "o-")
            d.axhline(6, color="C3", ls=":", label="paper: ~6 um at 400 G")
            d.set(xlabel="shock amplitude (g)", ylabel="max lift-off (um)", title="lift-off vs shock (point contact)")
            d.legend(fontsize=7)
    for x in ax.flat:
        x.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
