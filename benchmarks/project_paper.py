"""Error budget and wall time of the paper-scale sweep: the paper's own budget against a configuration.

    python benchmarks/project_paper.py [--config config/paper.yaml] [--derive] [--cores 2]

Reference ("paper"): 10 seeds x 1e7 steps of eem at dt = 1e-6 per g, one realisation each, plain
estimator, flat start.  The paper names no integrator and no burn-in: eem is the scheme our studies
measured at its dt, and for the burn-in the reference takes, shell by shell, the best of
t_burn = 0, 0.25, 0.5, 1, 2 out of the 10 time units (the reading most favourable to the paper).
Biases enter with their measured central values for both configurations; the line "with +2σ bias"
repeats the comparison with the configuration's bias raised by twice its measurement error.  For every shell n <= n_max/4 of K = 20 it prints the
relative statistical error and the time-step (+ burn-in) bias of S(0) (= those of Γ^stat) for the
reference and for ``--config``, from the studies' measured numbers (fvk/studies/budget.py says how):

* results/studies/control_variate.nc — variance constants v (plain and control variate) per shell;
  at K = 20 its blocks are short, so for shells whose block is under 4 correlation times the K = 10
  value at the same |n| is used, scaled by Γ_SCE(K=10)/Γ_SCE(K=20);
* results/studies/error_vs_runtime.nc — time-step bias per shell and integrator (g = 0.1);
* the start's deficit b0 per shell: 1 for a flat start; |S_SCE/S − 1| for the SCE-stationary start,
  with S from the control-variate study (results/studies/burnin.nc shows the relaxation itself).

The step costs (CPU s per realisation-step, with and without the shadow) are measured here, in
this process.  ``--derive`` searches integrators, time steps and burn-ins for the cheapest
configuration whose error is no larger than the reference's at every shell and prints it as YAML.
The last line is ``projected wall time on N cores: X h`` for ``--config``.
"""

import argparse
import math
import os
import sys

import numpy as np
import xarray as xr
import yaml

from fvk import RunConfig
from fvk.studies import budget
from fvk.run.engine import predicted_dt_max
from fvk.numerics.lattice import Lattice
from fvk.theory.sce import solve
from fvk.studies.common import step_cost

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
STUDIES = os.path.join(ROOT, "results", "studies")
K = 20
PAPER = {"integrator": "eem", "dt": 1e-6, "seeds": 10, "realisations": 1, "t_meas": 10.0, "t_burn": 0.0,
         "control_variate": "none", "init": "flat"}


def shell_gamma(K, g):
    lat = Lattice(K)
    return np.asarray(lat.shells()[0]), lat.shell_average_centred(solve(lat, g).gamma)


def variance_table(cv, g, n20, gam20):
    """Relative variance constants v/S0² (plain, cv) per K = 20 shell, and where each came from."""
    d20 = cv.sel(K=20, g=g)
    d10 = cv.sel(K=10, g=g)
    n10 = d10.n.values
    _, gam10 = shell_gamma(10, g)
    block20 = float(d20.block)
    out = {"plain": np.full(len(n20), np.nan), "cv": np.full(len(n20), np.nan), "opt": np.full(len(n20), np.nan),
           "b0": np.full(len(n20), np.nan), "source": []}
    for s, n in enumerate(n20):
        S0 = float(d20.S0.values[s])
        if block20 * 2 * gam20[s] >= 4:
            out["plain"][s] = float(d20.v_plain.values[s]) / S0**2
            out["cv"][s] = float(d20.v_cv.values[s]) / S0**2
            out["opt"][s] = out["plain"][s] / float(d20.f_opt.values[s])
            out["b0"][s] = abs(float(d20.exact_S0.values[s]) / float(d20.S0_cv.values[s]) - 1)
            out["source"].append("K=20")
        else:
            j = int(np.nanargmin(np.abs(n10 - n)))
            scale = gam10[j] / gam20[s]
            S10 = float(d10.S0.values[j])
            out["plain"][s] = float(d10.v_plain.values[j]) / S10**2 * scale
            out["cv"][s] = float(d10.v_cv.values[j]) / S10**2 * scale
            out["opt"][s] = out["plain"][s] / float(d10.f_opt.values[j])
            out["b0"][s] = abs(float(d10.exact_S0.values[j]) / float(d10.S0_cv.values[j]) - 1)
            out["source"].append("K=10")
    return out


def bias_table(err, integrator, dt, n20, conservative):
    d = err.sel(K=20, integrator=integrator)
    nn = d.n.values if "K" not in d.n.dims else err.n.sel(K=20).values
    S = int(np.sum(np.isfinite(nn)))
    val = np.abs(d.S0.values[:, :S])
    rel = d.S0_bias.values[:, :S] / val
    rel_err = d.S0_bias_err.values[:, :S] / val
    b = budget.bias_at(dt, d.dt.values, rel, rel_err, float(d.S0_order), conservative)
    return np.interp(n20, nn[:S], b)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--config", default=os.path.join(ROOT, "config", "paper.yaml"))
    ap.add_argument("--studies", default=STUDIES, help="folder with control_variate.nc, error_vs_runtime.nc, burnin.nc")
    ap.add_argument("--cores", type=int, default=2)
    ap.add_argument("--steps", type=int, default=256, help="steps per timing repeat")
    ap.add_argument("--derive", action="store_true", help="search for the cheapest configuration")
    ap.add_argument("--beta", choices=["1", "optimal"], default="1",
                    help="control-variate coefficient: 1 (per run, the run files' S) or optimal across seeds "
                         "(fvk fit's *_optbeta fields)")
    a = ap.parse_args()
    with open(a.config) as fh:
        p = yaml.safe_load(fh)
    try:
        cv = xr.open_dataset(os.path.join(a.studies, "control_variate.nc"))
        err = xr.open_dataset(os.path.join(a.studies, "error_vs_runtime.nc"))
    except OSError as e:
        sys.exit(f"project_paper: {e}; run `python -m fvk.studies cv|error --out {a.studies}/...` first")
    gs = [float(g) for g in cv.g.values]
    n_seeds = len(p["g"]) * (p["seeds"] if isinstance(p["seeds"], int) else len(p["seeds"]))
    runs = n_seeds
    lat = Lattice(K)
    n20_all = np.asarray(lat.shells()[0])
    win = n20_all <= lat.n_max / 4 * (1 + 1e-12)
    n20 = n20_all[win]

    # step costs, measured here
    costs = {}
    for integ in ("eem", "etd2", "eem-sce"):
        for cvk in ("none", "sce"):
            for prec in ("double", "single"):
                if prec == "single" and integ != "eem":
                    continue
                cfg = RunConfig(K=K, g=0.1, dt=1e-7, realisations=1, integrator=integ, control_variate=cvk,
                                precision=prec)
                costs[(integ, cvk, prec)] = step_cost(cfg, a.steps, 5)
    print(f"step cost at K = {K}, R = 1 (CPU us per realisation-step, median, this process):")
    for k, c in costs.items():
        print(f"  {k[0]:8s} control_variate={k[1]:4s} {k[2]:6s}: {c * 1e6:7.1f}")

    def b0_for(init, g, vt=None):
        """Relative deficit of S(0) at the start: 1 for a flat sheet; for the SCE-stationary start
        |S_SCE / S - 1| with S the control-variate estimate of the control-variate study (its
        best-measured stationary value; the burn-in study's 16 realisations show the relaxation but
        pin b0 down only to ~±20 %)."""
        if init == "flat":
            return np.ones(len(n20))
        return vt["b0"][win]

    cfg_over = {"integrator": p["integrator"], "dt": float(p["dt"]), "seeds": int(p["seeds"]),
                "realisations": int(p["realisations"]), "t_meas": float(p["t_total"]) - float(p["t_burn"]),
                "t_burn": float(p["t_burn"]), "control_variate": RunConfig(control_variate=p.get("control_variate", "auto")).shadow,
                "init": p.get("init", "flat"), "precision": p.get("precision", "double")}
    worst_ratio = worst2 = 0.0
    derived = []
    for g in gs:
        n_, gam_all = shell_gamma(K, g)
        gam = gam_all[win]
        vt = variance_table(cv, g, n20_all, gam_all)
        v_plain = vt["plain"][win]
        # beta = 1 (the run files' S), or the optimal beta across N seeds: (1 - rho^2) inflated by the
        # (N - 2)/(N - 3) of a regression coefficient estimated from N seeds
        v_cv = vt["cv"][win] if a.beta == "1" else vt["opt"][win] * (int(p["seeds"]) - 2) / (int(p["seeds"]) - 3)
        ref_b = bias_table(err, PAPER["integrator"], PAPER["dt"], n20, conservative=False)
        best = None
        for tb in (0.0, 0.25, 0.5, 1.0, 2.0):
            e3 = budget.errors(v_plain, 1.0, gam, ref_b, b0_for("flat", g), PAPER["seeds"], 1,
                               PAPER["t_meas"] - tb, tb)
            best = e3 if best is None else tuple(np.where(e3[2] < best[2], a, b) for a, b in zip(e3, best))
        st_p, bi_p, tot_p = best
        c = cfg_over
        v = v_cv if c["control_variate"] != "none" else v_plain
        bb = bias_table(err, c["integrator"], c["dt"], n20, conservative=False)
        st_c, bi_c, tot_c = budget.errors(v, 1.0, gam, bb, b0_for(c["init"], g, vt), c["seeds"], c["realisations"],
                                          c["t_meas"], c["t_burn"])
        bb2 = bias_table(err, c["integrator"], c["dt"], n20, conservative=True)
        tot_c2 = budget.errors(v, 1.0, gam, bb2, b0_for(c["init"], g, vt), c["seeds"], c["realisations"],
                               c["t_meas"], c["t_burn"])[2]
        worst2 = max(worst2, float(np.max(tot_c2 / tot_p)))
        print(f"\ng = {g:g}: relative error of S(0) = Γstat per shell n <= n_max/4, in % "
              f"(stat | bias incl. burn-in | total)")
        print(f"{'n':>6s} {'v from':>6s} | {'paper stat':>10s} {'bias':>6s} {'total':>6s} | "
              f"{'config stat':>11s} {'bias':>6s} {'total':>6s} | ratio")
        for s in range(len(n20)):
            r = tot_c[s] / tot_p[s]
            print(f"{n20[s]:6.3f} {vt['source'][np.nonzero(win)[0][s]]:>6s} | {100 * st_p[s]:10.3f} "
                  f"{100 * bi_p[s]:6.3f} {100 * tot_p[s]:6.3f} | {100 * st_c[s]:11.3f} {100 * bi_c[s]:6.3f} "
                  f"{100 * tot_c[s]:6.3f} | {r:5.2f}")
        worst_ratio = max(worst_ratio, float(np.max(tot_c / tot_p)))
        if a.derive:
            cands = []
            for integ in ("eem", "etd2", "eem-sce"):
                lim = min(predicted_dt_max(RunConfig(K=K, g=float(gg), integrator=integ)) for gg in p["g"])
                for frac in (0.2, 0.3, 0.4, 0.5, 0.6, 0.7):
                    dt = frac * lim
                    for prec in ("double", "single") if integ == "eem" else ("double",):
                        cands.append({"integrator": integ, "dt": dt, "precision": prec,
                                      "v": v_cv, "bias": bias_table(err, integ, dt, n20, conservative=False),
                                      "step_cost": costs[(integ, "sce", prec)]})
            _, evaluated = budget.cheapest(tot_p, cands, 1.0, gam, b0_for("sce", g, vt), int(p["seeds"]), 1,
                                           (0.1, 0.25, 0.5, 1.0), runs, a.cores)
            derived.append(evaluated)
    if a.derive:
        # one setting for every g: the measured time each candidate needs is the largest over g
        # (g = 0.01 is taken as g = 0: the studies ran g = 0, 0.1, 1)
        joint = {}
        for evaluated in derived:
            for e in evaluated:
                key = (e["integrator"], e["precision"], e["dt"], e["t_burn"])
                j = joint.setdefault(key, dict(e))
                j["t_meas"] = max(j["t_meas"], e["t_meas"])
        for j in joint.values():
            j["hours"] = runs * (j["t_meas"] + j["t_burn"]) / j["dt"] * j["step_cost"] / a.cores / 3600
        ok = sorted((j for j in joint.values() if math.isfinite(j["hours"])), key=lambda j: j["hours"])
        print("\ncheapest settings for every g (control_variate: sce, init: sce; 10 seeds x 1 realisation):")
        for j in ok[:6]:
            print(f"  {j['integrator']:8s} {j['precision']:6s} dt = {j['dt']:.3g}  t_burn = {j['t_burn']:<5g} "
                  f"t_meas = {j['t_meas']:.3g} per seed: {j['hours']:.2f} h on {a.cores} cores")
        if ok:
            b = ok[0]
            print("\nsuggested config:")
            print(yaml.safe_dump({"integrator": b["integrator"], "precision": b["precision"],
                                  "dt": float(f"{b['dt']:.3g}"), "t_burn": b["t_burn"],
                                  "t_total": float(f"{b['t_burn'] + b['t_meas']:.3g}"), "control_variate": "sce",
                                  "init": "sce"}, sort_keys=False))
    steps = (cfg_over["t_meas"] + cfg_over["t_burn"]) / cfg_over["dt"]
    cost = costs.get((cfg_over["integrator"], "sce" if cfg_over["control_variate"] != "none" else "none",
                      cfg_over["precision"]))
    if cost is None:
        cost = step_cost(RunConfig(K=K, g=0.1, dt=1e-7, realisations=1, integrator=cfg_over["integrator"],
                                   control_variate=cfg_over["control_variate"], precision=cfg_over["precision"]),
                         a.steps, 5)
    ref_hours = runs * PAPER["t_meas"] / PAPER["dt"] * costs[("eem", "none", "double")] / a.cores / 3600
    print(f"\nworst ratio of the config's error to the paper's over shells n <= n_max/4 and g: {worst_ratio:.2f} "
          f"(with +2σ bias: {worst2:.2f})")
    print(f"paper's budget: {runs} runs x {PAPER['t_meas'] / PAPER['dt']:.3g} steps: {ref_hours:.1f} h on {a.cores} cores")
    hours = runs * steps * cfg_over["realisations"] * cost / a.cores / 3600
    print(f"projected wall time on {a.cores} cores: {hours:.2f} h")


if __name__ == "__main__":
    main()
